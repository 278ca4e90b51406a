use crate::fluid::buffers::FluidBuffers;
use crate::gpu::{Binding, ComputeKernel, Gpu, shader_module};

/// `integrate.wgsl`: symplectic Euler and the domain walls, in place on particles `[cur]`.
pub struct IntegratePass {
    kernel: ComputeKernel,
    groups: [wgpu::BindGroup; 2],
}

impl IntegratePass {
    pub fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        use Binding::*;
        let m = shader_module(
            gpu,
            "integrate",
            include_str!("../../../shaders/integrate.wgsl"),
        );
        let kernel = ComputeKernel::new(
            gpu,
            &m,
            "integrate_pass",
            &[
                Uniform, ReadWrite, ReadOnly, ReadWrite, ReadWrite, ReadOnly, ReadWrite,
            ],
        );
        let groups = [0, 1].map(|c| {
            kernel.bind(
                gpu,
                &[
                    &b.params.buffer,
                    &b.state.buffer,
                    &b.cells.buffer,
                    &b.pos[c].buffer,
                    &b.vel[c].buffer,
                    &b.accel.buffer,
                    &b.prev.buffer,
                ],
            )
        });
        Self { kernel, groups }
    }

    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32) {
        self.kernel.dispatch(pass, &self.groups[cur], upper);
    }
}
