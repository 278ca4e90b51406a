use super::{shader, source};
use crate::fluid::buffers::{FluidBuffers, FrameGpu, SimParamsGpu, StateGpu};
use crate::gpu::{ComputeKernel, Gpu, Slot};

/// `fluid/plan.wgsl`: picks the substep dt on the GPU (one invocation).
pub(crate) struct PlanPass {
    kernel: ComputeKernel,
    group: wgpu::BindGroup,
}

impl PlanPass {
    pub(crate) fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        let m = shader(gpu, "plan", source("plan"));
        let kernel = ComputeKernel::new(
            gpu,
            &m,
            "plan",
            &[
                Slot::uniform::<SimParamsGpu>(),
                Slot::uniform::<FrameGpu>(),
                Slot::read_write::<StateGpu>(),
            ],
        );
        let group = kernel.bind(gpu, &[b.params.raw(), b.frame.raw(), b.state.raw()]);
        Self { kernel, group }
    }

    pub(crate) fn encode(&self, pass: &mut crate::gpu::PassCommands) {
        self.kernel.dispatch_one(pass, &self.group);
    }
}
