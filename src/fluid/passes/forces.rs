use super::{Rows, shader, source};
use crate::fluid::buffers::{FluidBuffers, SimParamsGpu, StateGpu};
use crate::gpu::{ComputeKernel, Gpu, Slot};

/// `fluid/forces.wgsl`: pressure + viscosity + gravity accelerations of particles `[cur]`.
pub(crate) struct ForcesPass {
    kernel: ComputeKernel,
    split: ComputeKernel,
    groups: [wgpu::BindGroup; 2],
}

impl ForcesPass {
    pub(crate) fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        let m = shader(gpu, "forces", source("forces"));
        let slots = [
            Slot::uniform::<SimParamsGpu>(),
            Slot::read_write::<StateGpu>(),
            Slot::read::<u32>(),
            Slot::read::<[f32; 4]>(),
            Slot::read::<[f32; 4]>(),
            Slot::read::<f32>(),
            Slot::read_write::<[f32; 4]>(),
        ];
        let kernel = ComputeKernel::new(gpu, &m, "forces_pass", &slots);
        let split = ComputeKernel::new(gpu, &m, "forces_split", &slots);
        let groups = [0, 1].map(|c| {
            kernel.bind(
                gpu,
                &[
                    b.params.raw(),
                    b.state.raw(),
                    b.cells.raw(),
                    b.pos[c].raw(),
                    b.vel[c].raw(),
                    b.density.raw(),
                    b.accel.raw(),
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
