//! A heightmap drawn once from a rapier world, and its layers read back, for the tests that
//! compare the coupling passes with their CPU twins.

use cascata::Domain;
use cascata::coupling::bodies::{solids, visible_colliders};
use cascata::coupling::table::BodyTable;
use cascata::gpu::Gpu;
use cascata::heightmap::*;
use rapier3d::prelude::*;

/// The drawn heightmap, its spec and the body table (ids) it used.
pub struct Drawn {
    pub raster: HeightmapRaster,
    pub spec: HeightmapSpec,
    pub table: BodyTable,
}

/// Draws `colliders` over `domain` at `res` texels.
pub fn draw(
    gpu: &Gpu,
    bodies: &RigidBodySet,
    colliders: &ColliderSet,
    domain: Domain,
    res: [u32; 2],
) -> Drawn {
    let spec = HeightmapSpec {
        domain,
        resolution: res,
        y_margin: 1.0,
    };
    let mut table = BodyTable::default();
    let visible = visible_colliders(
        bodies,
        colliders,
        InteractionGroups::all(),
        &mut table,
        &mut Vec::new(),
    );
    let mut raster = HeightmapRaster::new(gpu, spec).unwrap();
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    raster.encode(&mut enc, &solids(colliders, &visible));
    gpu.submit([enc.finish()]);
    Drawn {
        raster,
        spec,
        table,
    }
}

/// The ground, moving top and moving bottom layers.
pub fn read(raster: &HeightmapRaster) -> [Vec<Texel>; 3] {
    [Layer::Ground, Layer::MovingTop, Layer::MovingBottom].map(|l| raster.read_layer(l).unwrap())
}
