use crate::fluid::buffers::FluidBuffers;
use crate::gpu::{Binding, ComputeKernel, Gpu, shader_module};

/// `plan.wgsl`: picks the substep dt on the GPU (one invocation).
pub struct PlanPass {
    kernel: ComputeKernel,
    group: wgpu::BindGroup,
}

impl PlanPass {
    pub fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        let m = shader_module(gpu, "plan", include_str!("../../../shaders/plan.wgsl"));
        let kernel = ComputeKernel::new(
            gpu,
            &m,
            "plan",
            &[Binding::Uniform, Binding::Uniform, Binding::ReadWrite],
        );
        let group = kernel.bind(gpu, &[&b.params.buffer, &b.frame.buffer, &b.state.buffer]);
        Self { kernel, group }
    }

    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>) {
        pass.set_pipeline(&self.kernel.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
    }
}
