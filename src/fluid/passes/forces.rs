use crate::fluid::buffers::FluidBuffers;
use crate::gpu::{Binding, ComputeKernel, Gpu, shader_module};

/// `forces.wgsl`: pressure + viscosity + gravity accelerations of particles `[cur]`.
pub struct ForcesPass {
    kernel: ComputeKernel,
    split: ComputeKernel,
    groups: [wgpu::BindGroup; 2],
}

impl ForcesPass {
    pub fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        use Binding::*;
        let m = shader_module(gpu, "forces", include_str!("../../../shaders/forces.wgsl"));
        let kernel = ComputeKernel::new(
            gpu,
            &m,
            "forces_pass",
            &[
                Uniform, ReadWrite, ReadOnly, ReadOnly, ReadOnly, ReadOnly, ReadWrite,
            ],
        );
        let split = ComputeKernel::new(
            gpu,
            &m,
            "forces_split",
            &[
                Uniform, ReadWrite, ReadOnly, ReadOnly, ReadOnly, ReadOnly, ReadWrite,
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
                    &b.density.buffer,
                    &b.accel.buffer,
                ],
            )
        });
        Self {
            kernel,
            split,
            groups,
        }
    }

    /// One invocation per particle, or (`split`) nine per particle, one per neighbour row.
    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32, split: bool) {
        if split {
            let groups = upper.div_ceil(28);
            self.split
                .dispatch(pass, &self.groups[cur], groups * crate::gpu::WORKGROUP);
        } else {
            self.kernel.dispatch(pass, &self.groups[cur], upper);
        }
    }
}
