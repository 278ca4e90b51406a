//! The collision heightmap: three layers rasterized on the GPU every frame from the solids the
//! water sees ([`raster`], its passes' draw calls and depth bands in [`passes`]), their CPU
//! reader and ray-cast twin ([`cpu`]), and the tessellation of parry shapes ([`shapes`]).
//!
//! - **ground**: top surface of fixed solids, one-sided;
//! - **moving top / moving bottom**: highest and lowest surface of dynamic and kinematic
//!   bodies, so water can sit under a floating body and push it up. There are
//!   [`MOVING_SLOTS`] pairs of them: bodies whose footprints overlap (one dropped onto
//!   another under a faucet) are drawn into different slots ([`moving_slots`]), so the water
//!   between them stays water.
//!
//! A point is inside the solid when it is below the ground, or between a moving body's bottom
//! and top at its texel in one of the slots. This cannot represent more than
//! [`MOVING_SLOTS`] bodies over one another in one column (the extra ones share a slot, whose
//! outermost interval is kept), hollow bodies, nor overhangs of fixed geometry (the space
//! under a fixed overhang counts as solid).
//!
//! The seam is plain data: a slice of [`Solid`] (shape, pose, owner, layer). The rapier glue
//! (`coupling::bodies`) and the bevy plugin build it from their own sets; nothing here knows
//! rapier's sets.

#[doc(hidden)]
pub mod clear;
pub mod cpu;
pub mod occupancy;
pub mod passes;
pub mod raster;
pub mod record;
pub mod shapes;

pub use cpu::{Layers, Moving, cpu_heightmap};
pub use occupancy::{GROUND_BIT, occupancy};
pub use raster::HeightmapRaster;
pub use record::FramePasses;
pub use shapes::{ShapeMesh, tessellate};

use crate::error::{CascataError, Result};
use crate::params::Domain;
use glam::Vec3;
use rapier3d::math::Pose;
use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::shape::Shape;

/// One solid the water sees this frame.
#[derive(Clone, Copy)]
pub struct Solid<'a> {
    /// Identifies the shape for the tessellation cache: equal keys must mean equal shapes
    /// (an `Arc`'s address, say). A new key is tessellated once and kept while it is drawn.
    pub key: u64,
    /// The shape, in its local frame.
    pub shape: &'a dyn Shape,
    /// World pose of the shape (m).
    pub pose: Pose,
    /// Body id + 1 written into the owner textures (0: none).
    pub owner: u32,
    /// Drawn into the moving layers (dynamic and kinematic bodies) instead of the ground.
    pub moving: bool,
    /// The shape's world bounding box at `pose` (m).
    pub aabb: Aabb,
}

impl<'a> Solid<'a> {
    /// A solid, its bounding box computed from `shape` at `pose`.
    pub fn new(key: u64, shape: &'a dyn Shape, pose: Pose, owner: u32, moving: bool) -> Self {
        Self {
            key,
            shape,
            pose,
            owner,
            moving,
            aabb: shape.compute_aabb(&pose),
        }
    }
}

impl std::fmt::Debug for Solid<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solid")
            .field("key", &self.key)
            .field("shape", &self.shape.shape_type())
            .field("pose", &self.pose)
            .field("owner", &self.owner)
            .field("moving", &self.moving)
            .finish()
    }
}

/// Pairs of moving layers (top, bottom): up to this many moving bodies can be over one
/// another in a column of the heightmap.
pub const MOVING_SLOTS: u32 = 4;

/// The moving slot each solid is drawn into (0 for fixed ones), and the number of slots in
/// use (at least 1). Greedy, in the solids' order: a moving solid takes the first slot where
/// no solid already placed has a footprint (its bounding box in x and z, widened by two
/// texels) overlapping its own; when every slot has one, the slot where the overlapping
/// footprints cover the least area.
pub fn moving_slots(spec: &HeightmapSpec, solids: &[Solid]) -> (Vec<u32>, u32) {
    let pad = 2.0 * spec.texel().max_element();
    let n = MOVING_SLOTS as usize;
    let mut placed: Vec<Footprints> = (0..n).map(|_| Footprints::new(solids.len())).collect();
    let mut slots = Vec::with_capacity(solids.len());
    let mut used = 1;
    for s in solids {
        if !s.moving {
            slots.push(0);
            continue;
        }
        let (lo, hi) = footprint(s, pad);
        let k = placed
            .iter()
            .position(|p| !p.meets(lo, hi))
            .unwrap_or_else(|| {
                // Every slot is taken there: the least covered, the areas summed in the order
                // the footprints were placed.
                let cost: [f32; MOVING_SLOTS as usize] =
                    std::array::from_fn(|k| placed[k].covered(lo, hi));
                (0..n)
                    .min_by(|&a, &b| cost[a].total_cmp(&cost[b]))
                    .unwrap_or(0)
            });
        placed[k].place(lo, hi);
        used = used.max(k as u32 + 1);
        slots.push(k as u32);
    }
    (slots, used)
}

/// A solid's footprint: its bounding box in x and z, widened by `pad` (m).
fn footprint(s: &Solid, pad: f32) -> (glam::Vec2, glam::Vec2) {
    let b = &s.aabb;
    let lo = glam::Vec2::new(b.mins.x, b.mins.z) - pad;
    let hi = glam::Vec2::new(b.maxs.x, b.maxs.z) + pad;
    (lo, hi)
}

/// The footprints placed in one moving slot: in the order placed, and their indices sorted by
/// low x with the widest one's width, so a footprint finds the ones it can meet by two
/// binary searches (a frame of n bodies costs n log n, not n^2).
struct Footprints {
    boxes: Vec<(glam::Vec2, glam::Vec2)>,
    by_x: Vec<u32>,
    /// The low x of each footprint in `by_x`'s order (searched without going through `boxes`).
    xs: Vec<f32>,
    widest: f32,
}

impl Footprints {
    fn new(capacity: usize) -> Self {
        Self {
            boxes: Vec::with_capacity(capacity),
            by_x: Vec::with_capacity(capacity),
            xs: Vec::with_capacity(capacity),
            widest: 0.0,
        }
    }

    /// The area of `lo..hi` that the box `l..h` covers (m^2).
    fn overlap(lo: glam::Vec2, hi: glam::Vec2, (l, h): (glam::Vec2, glam::Vec2)) -> f32 {
        let d = (hi.min(h) - lo.max(l)).max(glam::Vec2::ZERO);
        d.x * d.y
    }

    /// Whether a footprint placed here overlaps `lo..hi` (by an area above zero). Only those
    /// whose low x lies in (lo.x - widest, hi.x) can: any other ends before lo.x or starts
    /// at or after hi.x. The lower end is widened past rounding (a wider search only looks at
    /// more footprints), so the answer is the full scan's.
    fn meets(&self, lo: glam::Vec2, hi: glam::Vec2) -> bool {
        let reach = self.widest * 1.001 + 1e-4 * (1.0 + lo.x.abs());
        let from = self.xs.partition_point(|&x| x < lo.x - reach);
        let to = self.xs.partition_point(|&x| x < hi.x);
        self.by_x[from..to.max(from)]
            .iter()
            .any(|&i| Self::overlap(lo, hi, self.boxes[i as usize]) > 0.0)
    }

    /// The summed area of `lo..hi` the footprints here cover, in the order they were placed.
    fn covered(&self, lo: glam::Vec2, hi: glam::Vec2) -> f32 {
        self.boxes.iter().map(|&b| Self::overlap(lo, hi, b)).sum()
    }

    fn place(&mut self, lo: glam::Vec2, hi: glam::Vec2) {
        let at = self.xs.partition_point(|&x| x <= lo.x);
        self.by_x.insert(at, self.boxes.len() as u32);
        self.xs.insert(at, lo.x);
        self.boxes.push((lo, hi));
        self.widest = self.widest.max(hi.x - lo.x);
    }
}

/// Which layer a collider is drawn into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layer {
    /// Fixed geometry, top surface.
    Ground = 0,
    /// Dynamic / kinematic bodies, top surface.
    MovingTop = 1,
    /// Dynamic / kinematic bodies, bottom surface.
    MovingBottom = 2,
}

/// One heightmap texel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Texel {
    /// Surface normal (m): up for ground and tops, down for bottoms.
    pub normal: Vec3,
    /// Surface height (m); [`NO_SURFACE`] (ground, top) or [`NO_BOTTOM`] (bottom) if none.
    pub height: f32,
    /// Owner: body id + 1 (the ids the coupling gives its bodies); 0 if none.
    pub owner: u32,
}

/// Height of an empty ground or top texel.
pub const NO_SURFACE: f32 = -1.0e30;
/// Height of an empty bottom texel.
pub const NO_BOTTOM: f32 = 1.0e30;

/// Heightmap geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightmapSpec {
    /// Footprint: the domain's XZ extent; its y range (padded by `y_margin`) bounds the depth.
    pub domain: Domain,
    /// Texels along x and z.
    pub resolution: [u32; 2],
    /// Margin of the depth range above and below the domain (m).
    pub y_margin: f32,
}

impl HeightmapSpec {
    /// Texel size along x and z (m).
    pub fn texel(&self) -> glam::Vec2 {
        let e = self.domain.extent();
        glam::Vec2::new(
            e.x / self.resolution[0] as f32,
            e.z / self.resolution[1] as f32,
        )
    }
    /// World x, z of texel (i, k)'s centre.
    pub fn texel_centre(&self, i: u32, k: u32) -> glam::Vec2 {
        let t = self.texel();
        glam::Vec2::new(
            self.domain.min.x + (i as f32 + 0.5) * t.x,
            self.domain.min.z + (k as f32 + 0.5) * t.y,
        )
    }
    pub(crate) fn y_range(&self) -> (f32, f32) {
        (
            self.domain.min.y - self.y_margin,
            self.domain.max.y + self.y_margin,
        )
    }
    /// Checks the resolution (1..=8192 per axis).
    pub fn validate(&self) -> Result<()> {
        for r in self.resolution {
            if r == 0 || r > 8192 {
                return Err(CascataError::OutOfRange {
                    field: "heightmap resolution",
                    value: r as f32,
                    min: 1.0,
                    max: 8192.0,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;
    use rapier3d::parry::shape::{Ball, Cuboid};

    /// The slots by a scan of every footprint placed before (`moving_slots` as it read before
    /// its footprints were sorted): first slot with no overlap, else the least covered.
    fn slots_by_full_scan(spec: &HeightmapSpec, solids: &[Solid]) -> (Vec<u32>, u32) {
        let pad = 2.0 * spec.texel().max_element();
        let n = MOVING_SLOTS as usize;
        let mut placed: Vec<Vec<(glam::Vec2, glam::Vec2)>> = vec![Vec::new(); n];
        let (mut slots, mut used) = (Vec::new(), 1);
        for s in solids {
            if !s.moving {
                slots.push(0);
                continue;
            }
            let (lo, hi) = footprint(s, pad);
            let cost: Vec<f32> = (placed.iter())
                .map(|p| p.iter().map(|&f| Footprints::overlap(lo, hi, f)).sum())
                .collect();
            let k = cost
                .iter()
                .position(|&c| c == 0.0)
                .unwrap_or_else(|| (0..n).min_by(|&a, &b| cost[a].total_cmp(&cost[b])).unwrap());
            placed[k].push((lo, hi));
            used = used.max(k as u32 + 1);
            slots.push(k as u32);
        }
        (slots, used)
    }

    /// Random boxes and balls, fixed and moving, turned, from sparse to piled in a spot of
    /// a few body sizes (where every slot is taken and the least covered one decides): the
    /// sorted search gives the full scan's slots exactly.
    #[test]
    fn moving_slots_are_the_full_scans() {
        let mut r = rand::rng();
        let spec = HeightmapSpec {
            domain: Domain::new(Vec3::ZERO, Vec3::new(4.0, 2.0, 3.0)),
            resolution: [256, 192],
            y_margin: 1.0,
        };
        for _ in 0..200 {
            let count = r.random_range(1..300);
            let spread = r.random_range(0.05..4.0f32);
            let shapes: Vec<Box<dyn Shape>> = (0..count)
                .map(|_| -> Box<dyn Shape> {
                    let a = r.random_range(0.01..0.3f32);
                    if r.random_bool(0.5) {
                        Box::new(Ball::new(a))
                    } else {
                        let b = Vec3::new(a, r.random_range(0.01..0.3), r.random_range(0.01..0.6));
                        Box::new(Cuboid::new(b))
                    }
                })
                .collect();
            let solids: Vec<Solid> = (shapes.iter().enumerate())
                .map(|(k, shape)| {
                    let axis = Vec3::new(r.random(), r.random(), r.random()) - 0.5;
                    let turn = glam::Quat::from_axis_angle(
                        axis.normalize_or(Vec3::Y),
                        r.random_range(0.0..6.3),
                    );
                    let at = Vec3::new(r.random(), r.random(), r.random()) * spread;
                    Solid::new(
                        k as u64,
                        shape.as_ref(),
                        Pose::from_parts(at, turn),
                        k as u32 + 1,
                        r.random_bool(0.9),
                    )
                })
                .collect();
            assert_eq!(
                moving_slots(&spec, &solids),
                slots_by_full_scan(&spec, &solids),
                "{count} solids spread over {spread} m"
            );
        }
    }
}
