//! A compute pass's commands kept as owned data: a stage records its pipelines, bind groups
//! and dispatches here (each a handle clone and a push), and they go into a real
//! `wgpu::ComputePass` later, on the submit thread for a frame handed over
//! ([`super::Gpu::submit_later`]). Recording straight into a `wgpu::ComputePass` costs the
//! caller's thread wgpu's lookup of every pipeline and bind group (about 0.1-0.2 us a command:
//! a coupled PBF frame records about 200).

/// One recorded command.
enum Command {
    Pipeline(wgpu::ComputePipeline),
    BindGroup(u32, wgpu::BindGroup),
    Dispatch([u32; 3]),
    Indirect(wgpu::Buffer, u64),
}

/// Compute commands in the order recorded, replayed into a pass by
/// [`PassCommands::replay`]. Bind groups are set without dynamic offsets (this crate's
/// layouts have none).
#[derive(Default)]
pub struct PassCommands {
    commands: Vec<Command>,
}

impl PassCommands {
    /// Room for `n` commands (a frame's: it is recorded anew each frame).
    pub fn with_capacity(n: usize) -> Self {
        Self {
            commands: Vec::with_capacity(n),
        }
    }

    /// Sets the pipeline of the dispatches that follow.
    pub fn set_pipeline(&mut self, pipeline: &wgpu::ComputePipeline) {
        self.commands.push(Command::Pipeline(pipeline.clone()));
    }

    /// Sets bind group `index` of the dispatches that follow.
    pub fn set_bind_group(&mut self, index: u32, group: &wgpu::BindGroup) {
        self.commands.push(Command::BindGroup(index, group.clone()));
    }

    /// A dispatch of `x` x `y` x `z` workgroups.
    pub fn dispatch_workgroups(&mut self, x: u32, y: u32, z: u32) {
        self.commands.push(Command::Dispatch([x, y, z]));
    }

    /// A dispatch whose workgroup counts are the three u32 at byte `offset` of `args`.
    pub fn dispatch_workgroups_indirect(&mut self, args: &wgpu::Buffer, offset: u64) {
        self.commands.push(Command::Indirect(args.clone(), offset));
    }

    /// Records every command into `pass`, in order, and forgets them.
    pub fn replay(&mut self, pass: &mut wgpu::ComputePass<'_>) {
        for c in self.commands.drain(..) {
            match c {
                Command::Pipeline(p) => pass.set_pipeline(&p),
                Command::BindGroup(i, g) => pass.set_bind_group(i, &g, &[]),
                Command::Dispatch([x, y, z]) => pass.dispatch_workgroups(x, y, z),
                Command::Indirect(b, o) => pass.dispatch_workgroups_indirect(&b, o),
            }
        }
    }

    /// The commands replayed into a new compute pass of `enc` labelled `label`, timed by
    /// `profiler` when one is given.
    pub fn record(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        profiler: Option<&mut super::Profiler>,
        label: &'static str,
    ) {
        let mut pass = super::compute_pass(enc, profiler, label);
        self.replay(&mut pass);
    }
}
