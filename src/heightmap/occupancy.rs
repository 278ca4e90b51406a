//! What each texel holds (`shaders/heightmap/occupancy.wgsl`), built after the layer passes of
//! every frame: bit k where moving slot k's top has an owner (k below the slots in use) and
//! [`GROUND_BIT`] where the ground has a surface. The passes that sample the layers read it
//! first (`sample.wgsl`'s `occupancy_of`) and skip the layers a texel has nothing in: most
//! particles stand where no solid is, and read one 4-byte texel instead of the ground's
//! 16-byte one and an owner texel a slot (at 1024^2 with four slots the sampled layers are
//! 164 MiB, the occupancy 4 MiB). CPU twin: [`occupancy`].

use super::record::ComputeJob;
use super::{MOVING_SLOTS, NO_SURFACE, Texel};
use crate::gpu::{ComputeKernel, Slot};

/// The occupancy's bit for a ground texel with a surface; bit k < [`MOVING_SLOTS`] is slot k's.
pub const GROUND_BIT: u32 = 1 << MOVING_SLOTS;

/// The occupancy's texture format (one `u32` a texel).
pub(super) const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;

/// `shaders/heightmap/grid.wgsl`: the grid and constants of every shader reading the layers.
pub(crate) const GRID: &str = include_str!("../../shaders/heightmap/grid.wgsl");

/// `shaders/heightmap/occupancy.wgsl`.
pub(crate) const SOURCE: &str = include_str!("../../shaders/heightmap/occupancy.wgsl");

const TILE: u32 = 16;

/// The occupancy pass: its pipeline and its group (the grid, the ground's surface, the moving
/// tops' owners, the occupancy written).
pub(super) struct OccupancyPass {
    pipeline: wgpu::ComputePipeline,
    group: wgpu::BindGroup,
    size: [u32; 2],
}

impl OccupancyPass {
    /// Over `ground` (the ground's surface view), `tops` (the moving tops' owner array view)
    /// into `occupied` (an [`FORMAT`] view with `STORAGE_BINDING`), with the grid uniform
    /// `grid` (`HeightmapGrid`).
    pub(super) fn new(
        gpu: &crate::gpu::Gpu,
        grid: wgpu::BindingResource<'_>,
        ground: &wgpu::TextureView,
        tops: &wgpu::TextureView,
        occupied: &wgpu::TextureView,
        size: [u32; 2],
    ) -> Self {
        let module = crate::gpu::shader_module(gpu, "heightmap occupancy", &[GRID, SOURCE]);
        let kernel = ComputeKernel::new(
            gpu,
            &module,
            "heightmap_occupancy",
            &[
                Slot::uniform::<super::raster::HeightmapGrid>(),
                Slot::FloatTexture,
                Slot::UintTextureArray,
                Slot::WriteTexture(FORMAT),
            ],
        );
        let tv = wgpu::BindingResource::TextureView;
        let group = kernel.bind_resources(gpu, vec![grid, tv(ground), tv(tops), tv(occupied)]);
        let pipeline = kernel.pipeline;
        Self {
            pipeline,
            group,
            size,
        }
    }

    /// The frame's dispatch, after its layer passes.
    pub(super) fn job(&self) -> ComputeJob {
        ComputeJob {
            pipeline: self.pipeline.clone(),
            group: self.group.clone(),
            workgroups: [self.size[0].div_ceil(TILE), self.size[1].div_ceil(TILE), 1],
        }
    }
}

/// The occupancy of every texel (row-major, as the layers): [`GROUND_BIT`] where `ground` has a
/// surface (height above [`NO_SURFACE`]), bit k where slot k of `top` (`slots` slots,
/// slot-major as [`super::HeightmapRaster::read_layer`] gives them) has an owner.
pub fn occupancy(ground: &[Texel], top: &[Texel], slots: u32) -> Vec<u32> {
    let n = ground.len();
    (0..n)
        .map(|t| {
            let g = if ground[t].height > 0.1 * NO_SURFACE {
                GROUND_BIT
            } else {
                0
            };
            (0..slots.min(MOVING_SLOTS) as usize)
                .filter(|&k| top.get(k * n + t).is_some_and(|x| x.owner != 0))
                .fold(g, |bits, k| bits | 1 << k)
        })
        .collect()
}
