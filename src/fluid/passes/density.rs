use super::{Rows, shader, source};
use crate::fluid::buffers::{FluidBuffers, SimParamsGpu};
use crate::gpu::{ComputeKernel, Gpu, Slot};

/// `fluid/density.wgsl`: poly6 density and neighbour counts of particles `[cur]` (sorted).
pub(crate) struct DensityPass {
    kernel: ComputeKernel,
    split: ComputeKernel,
    groups: [wgpu::BindGroup; 2],
}

impl DensityPass {
    pub(crate) fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        let m = shader(gpu, "density", source("density"));
        let slots = [
            Slot::uniform::<SimParamsGpu>(),
            Slot::read::<u32>(),
            Slot::read::<[f32; 4]>(),
            Slot::read_write::<f32>(),
            Slot::read_write::<u32>(),
        ];
        let kernel = ComputeKernel::new(gpu, &m, "density_pass", &slots);
        let split = ComputeKernel::new(gpu, &m, "density_split", &slots);
        let groups = [0, 1].map(|c| {
            kernel.bind(
                gpu,
                &[
                    b.params.raw(),
                    b.cells.raw(),
                    b.pos[c].raw(),
                    b.density.raw(),
                    b.neighbours.raw(),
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
    pub(crate) fn encode(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        cur: usize,
        upper: u32,
        rows: Rows,
    ) {
        if rows == Rows::Split {
            let groups = upper.div_ceil(28);
            self.split
                .dispatch(pass, &self.groups[cur], groups * crate::gpu::WORKGROUP);
        } else {
            self.kernel.dispatch(pass, &self.groups[cur], upper);
        }
    }
}
