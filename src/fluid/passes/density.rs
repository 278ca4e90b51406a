use super::RowPass;
use crate::fluid::buffers::{FluidBuffers, SimParamsGpu};
use crate::gpu::{Gpu, Slot};

/// `fluid/density.wgsl`: poly6 density and neighbour counts of particles `[cur]` (sorted).
pub(crate) fn density_pass(gpu: &Gpu, b: &FluidBuffers) -> RowPass {
    RowPass::new(
        gpu,
        "density",
        ["density_pass", "density_split"],
        &[
            Slot::uniform::<SimParamsGpu>(),
            Slot::read::<u32>(),
            Slot::read::<[f32; 4]>(),
            Slot::read_write::<f32>(),
            Slot::read_write::<u32>(),
        ],
        |c| {
            vec![
                b.params.raw(),
                b.cells.raw(),
                b.pos[c].raw(),
                b.density.raw(),
                b.neighbours.raw(),
            ]
        },
    )
}
