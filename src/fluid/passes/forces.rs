use super::RowPass;
use crate::fluid::buffers::{FluidBuffers, SimParamsGpu, StateGpu};
use crate::gpu::{Gpu, Slot};

/// `fluid/forces.wgsl`: pressure + viscosity + gravity accelerations of particles `[cur]`.
pub(crate) fn forces_pass(gpu: &Gpu, b: &FluidBuffers) -> RowPass {
    RowPass::new(
        gpu,
        "forces",
        ["forces_pass", "forces_split"],
        &[
            Slot::uniform::<SimParamsGpu>(),
            Slot::read_write::<StateGpu>(),
            Slot::read::<u32>(),
            Slot::read::<[f32; 4]>(),
            Slot::read::<[f32; 4]>(),
            Slot::read::<f32>(),
            Slot::read_write::<[f32; 4]>(),
        ],
        |c| {
            vec![
                b.params.raw(),
                b.state.raw(),
                b.cells.raw(),
                b.pos[c].raw(),
                b.vel[c].raw(),
                b.density.raw(),
                b.accel.raw(),
            ]
        },
    )
}
