//! One compute pipeline and the bind-group layouts it reads, declared once at creation.

use super::{Gpu, GroupLayout, Slot, WORKGROUP};

/// A compute pipeline over bind groups `0..n`. A kernel made by [`ComputeKernel::new`] owns
/// its one group (group 0); one made by [`ComputeKernel::with_groups`] reads groups owned by
/// other modules (the fluid's view, the heightmap, the coupling's bodies), one per owner.
#[derive(Debug)]
pub struct ComputeKernel {
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
    /// Its own group's layout (kernels made by [`ComputeKernel::new`] or
    /// [`ComputeKernel::with_own`]).
    own: Option<GroupLayout>,
    /// Entry-point name, used as the pass label.
    pub label: &'static str,
}

impl ComputeKernel {
    /// Builds `entry` of `module` with one group of its own (group 0) holding `slots`.
    pub fn new(
        gpu: &Gpu,
        module: &wgpu::ShaderModule,
        entry: &'static str,
        slots: &[Slot],
    ) -> Self {
        Self::with_own(gpu, module, entry, &[], slots)
    }

    /// Builds `entry` of `module` over other modules' groups `0..shared.len()` (`None`: a
    /// group it skips) and a group of its own after them, holding `slots`.
    pub fn with_own(
        gpu: &Gpu,
        module: &wgpu::ShaderModule,
        entry: &'static str,
        shared: &[Option<&GroupLayout>],
        slots: &[Slot],
    ) -> Self {
        Self::own_group(gpu, module, entry, shared, slots, &[])
    }

    /// [`ComputeKernel::new`] with values for the module's pipeline-overridable constants
    /// (`override NAME: T;` in WGSL), fixed for the pipeline's life (the driver compiles them
    /// in: loop counts unroll).
    pub fn with_constants(
        gpu: &Gpu,
        module: &wgpu::ShaderModule,
        entry: &'static str,
        slots: &[Slot],
        constants: &[(&str, f64)],
    ) -> Self {
        Self::own_group(gpu, module, entry, &[], slots, constants)
    }

    /// `shared` groups, then a group of its own holding `slots`, with `constants`.
    fn own_group(
        gpu: &Gpu,
        module: &wgpu::ShaderModule,
        entry: &'static str,
        shared: &[Option<&GroupLayout>],
        slots: &[Slot],
        constants: &[(&str, f64)],
    ) -> Self {
        let own = GroupLayout::new(gpu, entry, slots);
        let mut groups = shared.to_vec();
        groups.push(Some(&own));
        let mut k = Self::build(gpu, module, entry, &groups, constants);
        k.own = Some(own);
        k
    }

    /// Builds `entry` of `module` over the given groups (`None`: a group index it skips).
    pub fn with_groups(
        gpu: &Gpu,
        module: &wgpu::ShaderModule,
        entry: &'static str,
        groups: &[Option<&GroupLayout>],
    ) -> Self {
        Self::build(gpu, module, entry, groups, &[])
    }

    fn build(
        gpu: &Gpu,
        module: &wgpu::ShaderModule,
        entry: &'static str,
        groups: &[Option<&GroupLayout>],
        constants: &[(&str, f64)],
    ) -> Self {
        let layouts: Vec<Option<&wgpu::BindGroupLayout>> =
            groups.iter().map(|g| g.map(GroupLayout::raw)).collect();
        let pl = gpu
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(entry),
                bind_group_layouts: &layouts,
                immediate_size: 0,
            });
        let pipeline = gpu
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&pl),
                module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants,
                    ..Default::default()
                },
                cache: None,
            });
        Self {
            pipeline,
            own: None,
            label: entry,
        }
    }

    fn own(&self) -> &GroupLayout {
        self.own
            .as_ref()
            .expect("a kernel over shared groups binds them with their owners' layouts")
    }

    /// A bind group of its own group over whole buffers, in binding order.
    pub fn bind(&self, gpu: &Gpu, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        self.own().bind_buffers(gpu, buffers)
    }

    /// A bind group of its own group over arbitrary resources, in binding order.
    pub fn bind_resources(
        &self,
        gpu: &Gpu,
        resources: Vec<wgpu::BindingResource<'_>>,
    ) -> wgpu::BindGroup {
        self.own().bind(gpu, resources)
    }

    /// Records one dispatch of `threads` invocations (1-D, [`WORKGROUP`] per group, spread over
    /// a 2-D grid when more than 65535 groups are needed) with `group` as group 0.
    pub fn dispatch(
        &self,
        pass: &mut crate::gpu::PassCommands,
        group: &wgpu::BindGroup,
        threads: u32,
    ) {
        self.dispatch_groups(pass, &[Some(group)], threads);
    }

    /// [`ComputeKernel::dispatch`] with groups `0..n` (`None`: not set).
    pub fn dispatch_groups(
        &self,
        pass: &mut crate::gpu::PassCommands,
        groups: &[Option<&wgpu::BindGroup>],
        threads: u32,
    ) {
        let (x, y) = dispatch_grid(threads.div_ceil(WORKGROUP));
        if x == 0 {
            return;
        }
        self.set(pass, groups);
        pass.dispatch_workgroups(x, y, 1);
    }

    /// Records a single workgroup of the kernel with `group` as group 0.
    pub fn dispatch_one(&self, pass: &mut crate::gpu::PassCommands, group: &wgpu::BindGroup) {
        self.dispatch_groups_one(pass, &[Some(group)]);
    }

    /// Records a single workgroup of the kernel with groups `0..n`.
    pub fn dispatch_groups_one(
        &self,
        pass: &mut crate::gpu::PassCommands,
        groups: &[Option<&wgpu::BindGroup>],
    ) {
        self.set(pass, groups);
        pass.dispatch_workgroups(1, 1, 1);
    }

    /// Records an indirect dispatch (arguments at `offset` of `args`) with groups `0..n`.
    pub fn dispatch_indirect(
        &self,
        pass: &mut crate::gpu::PassCommands,
        groups: &[Option<&wgpu::BindGroup>],
        args: &wgpu::Buffer,
        offset: u64,
    ) {
        self.set(pass, groups);
        pass.dispatch_workgroups_indirect(args, offset);
    }

    fn set(&self, pass: &mut crate::gpu::PassCommands, groups: &[Option<&wgpu::BindGroup>]) {
        pass.set_pipeline(&self.pipeline);
        for (i, g) in groups.iter().enumerate() {
            if let Some(g) = g {
                pass.set_bind_group(i as u32, g);
            }
        }
    }
}

/// Splits `groups` workgroups into an (x, y) grid with x <= 65535. Shaders recover the linear
/// index as `(wid.y * nwg.x + wid.x) * WORKGROUP + lid` and skip indices past their count.
pub fn dispatch_grid(groups: u32) -> (u32, u32) {
    const MAX: u32 = 65535;
    if groups <= MAX {
        (groups, 1)
    } else {
        let y = groups.div_ceil(MAX);
        (groups.div_ceil(y), y)
    }
}

/// The WGSL every compute shader starts with: the workgroup size and the linear invocation
/// index of [`dispatch_grid`]'s 2-D grids (`shaders/gpu/prelude.wgsl`). Nothing else: each
/// module adds its own prelude.
pub const PRELUDE: &str = include_str!("../../shaders/gpu/prelude.wgsl");

/// Compiles [`PRELUDE`] followed by `parts` (a module's prelude, then the pass) into one module.
pub fn shader_module(gpu: &Gpu, label: &str, parts: &[&str]) -> wgpu::ShaderModule {
    gpu.device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(shader_source(parts).into()),
        })
}

/// The full WGSL text [`shader_module`] compiles (shader contract tests parse it with naga).
pub fn shader_source(parts: &[&str]) -> String {
    let mut s = String::from(PRELUDE);
    for p in parts {
        s.push('\n');
        s.push_str(p);
    }
    s
}
