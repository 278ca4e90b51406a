use super::{Rows, shader, source};
use crate::gpu::{ComputeKernel, Gpu, Slot};

/// A neighbour-sum pass (density, forces): its kernel of one invocation per particle
/// (`NAME_pass`) and of nine, one per neighbour row (`NAME_split`), with bind groups for both
/// parities.
pub(crate) struct RowPass {
    kernel: ComputeKernel,
    split: ComputeKernel,
    groups: [wgpu::BindGroup; 2],
}

/// Invocations a particle of a split kernel, one per neighbour row (WGSL `ROWS`).
pub(crate) const ROWS: u32 = 9;
/// Particles one workgroup of a split kernel covers (WGSL `PER_ROW_GROUP`).
pub(crate) const PER_ROW_GROUP: u32 = crate::gpu::WORKGROUP / ROWS;

impl RowPass {
    /// Builds `fluid/NAME.wgsl` with `slots`, bound to `buffers(c)` for parities 0 and 1.
    pub(crate) fn new<'b>(
        gpu: &Gpu,
        name: &'static str,
        entries: [&'static str; 2],
        slots: &[Slot],
        buffers: impl Fn(usize) -> Vec<&'b wgpu::Buffer>,
    ) -> Self {
        let m = shader(gpu, name, source(name));
        let kernel = ComputeKernel::new(gpu, &m, entries[0], slots);
        let split = ComputeKernel::new(gpu, &m, entries[1], slots);
        let groups = [0, 1].map(|c| kernel.bind(gpu, &buffers(c)));
        Self {
            kernel,
            split,
            groups,
        }
    }

    /// Records the pass over particles `[cur]`, `upper` at most.
    pub(crate) fn encode(
        &self,
        pass: &mut crate::gpu::PassCommands,
        cur: usize,
        upper: u32,
        rows: Rows,
    ) {
        match rows {
            Rows::Split => {
                let groups = upper.div_ceil(PER_ROW_GROUP);
                self.split
                    .dispatch(pass, &self.groups[cur], groups * crate::gpu::WORKGROUP)
            }
            Rows::Whole => self.kernel.dispatch(pass, &self.groups[cur], upper),
        }
    }
}
