use crate::fluid::buffers::FluidBuffers;
use crate::gpu::{Binding, ComputeKernel, Gpu, shader_module};

/// `density.wgsl`: poly6 density and neighbour counts of particles `[cur]` (sorted).
pub struct DensityPass {
    kernel: ComputeKernel,
    split: ComputeKernel,
    groups: [wgpu::BindGroup; 2],
}

impl DensityPass {
    pub fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        use Binding::*;
        let m = shader_module(
            gpu,
            "density",
            include_str!("../../../shaders/density.wgsl"),
        );
        let kernel = ComputeKernel::new(
            gpu,
            &m,
            "density_pass",
            &[Uniform, ReadOnly, ReadOnly, ReadWrite, ReadWrite],
        );
        let split = ComputeKernel::new(
            gpu,
            &m,
            "density_split",
            &[Uniform, ReadOnly, ReadOnly, ReadWrite, ReadWrite],
        );
        let groups = [0, 1].map(|c| {
            kernel.bind(
                gpu,
                &[
                    &b.params.buffer,
                    &b.cells.buffer,
                    &b.pos[c].buffer,
                    &b.density.buffer,
                    &b.neighbours.buffer,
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
