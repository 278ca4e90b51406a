use super::{shader, source};
use crate::fluid::buffers::{FluidBuffers, SimParamsGpu, StateGpu};
use crate::gpu::{ComputeKernel, Gpu, Slot};

/// `fluid/integrate.wgsl`: symplectic Euler and the domain walls, in place on particles `[cur]`.
pub(crate) struct IntegratePass {
    kernel: ComputeKernel,
    groups: [wgpu::BindGroup; 2],
}

impl IntegratePass {
    pub(crate) fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        let m = shader(gpu, "integrate", source("integrate"));
        let v4 = Slot::read_write::<[f32; 4]>();
        let kernel = ComputeKernel::new(
            gpu,
            &m,
            "integrate_pass",
            &[
                Slot::uniform::<SimParamsGpu>(),
                Slot::read_write::<StateGpu>(),
                Slot::read::<u32>(),
                v4,
                v4,
                Slot::read::<[f32; 4]>(),
                v4,
            ],
        );
        let groups = [0, 1].map(|c| {
            kernel.bind(
                gpu,
                &[
                    b.params.raw(),
                    b.state.raw(),
                    b.cells.raw(),
                    b.pos[c].raw(),
                    b.vel[c].raw(),
                    b.accel.raw(),
                    b.prev.raw(),
                ],
            )
        });
        Self { kernel, groups }
    }

    pub(crate) fn encode(&self, pass: &mut crate::gpu::PassCommands, cur: usize, upper: u32) {
        self.kernel.dispatch(pass, &self.groups[cur], upper);
    }
}
