//! What the water does to each body, for gameplay: the force and torque of its impulses, its
//! submerged volume fraction, and events when it enters or leaves the water. All from data
//! that comes back a frame late; nothing here waits for the GPU.
//!
//! The submerged fraction: four column queries ([`WaterQuery::Column`]) probe the water just
//! outside the corners of the body's box (h beyond it in x and z); the water level beside the
//! body is the median of the wet probes' surfaces; the fraction is the share of the body's
//! volume below that level, from a lattice of 6 x 6 x 6 cells over the local box of each of
//! its colliders the water sees (the cells whose centres are inside the shape, each counted by
//! the share of its vertical extent below the level: exact for an upright box). A stream
//! falling onto a probe counts as water up to the stream's top.

use super::bodies::Visible;
use super::table::BodyTable;
use crate::heightmap::Solid;
use crate::queries::{WaterAnswer, WaterQuery};
use foldhash::HashMap;
use glam::Vec3;
use rapier3d::prelude::{ColliderHandle, RigidBodyHandle, RigidBodySet};
use std::collections::VecDeque;

/// The water's effect on one body.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyWater {
    /// Share of the body's volume under the water level beside it (0..=1).
    pub submerged: f32,
    /// The water level beside the body (m), if any probe is wet.
    pub level: Option<f32>,
    /// Mean force of the water over the last frame whose impulses came back (N).
    pub force: Vec3,
    /// Mean torque about the centre of mass over that frame (N m).
    pub torque: Vec3,
}

/// A body entering or leaving the water (submerged fraction becoming > 0, or 0 again).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaterEvent {
    Entered(RigidBodyHandle),
    Left(RigidBodyHandle),
}

/// Whose interior lattice: a primitive shape's kind and size
/// ([`super::bodies::primitive_key`]: every collider of it shares one), or one collider's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum LatticeOf {
    Shape(u64),
    Collider(ColliderHandle),
}

/// The solids of each body id (owner - 1), as lists through the frame's solids, in their
/// order.
pub(crate) struct ByOwner {
    first: Vec<u32>,
    next: Vec<u32>,
}

impl ByOwner {
    const END: u32 = u32::MAX;

    /// The lists of `solids` for `ids` body ids (owners 0, no body, and past `ids` left out).
    pub(crate) fn new(solids: &[Solid], ids: usize) -> Self {
        let mut first = vec![Self::END; ids];
        let mut next = vec![Self::END; solids.len()];
        for (k, s) in solids.iter().enumerate().rev() {
            if let Some(f) = (s.owner as usize)
                .checked_sub(1)
                .and_then(|i| first.get_mut(i))
            {
                next[k] = *f;
                *f = k as u32;
            }
        }
        Self { first, next }
    }

    /// The indices of body id `id`'s solids.
    pub(crate) fn of(&self, id: usize) -> impl Iterator<Item = usize> + '_ {
        let mut k = self.first.get(id).copied().unwrap_or(Self::END);
        std::iter::from_fn(move || {
            (k != Self::END).then(|| {
                let at = k as usize;
                k = self.next[at];
                at
            })
        })
    }
}

/// Probes per body.
pub const PROBES: usize = 4;
const LATTICE: u32 = 6;

#[derive(Default)]
pub(crate) struct WaterData {
    bodies: HashMap<RigidBodyHandle, BodyWater>,
    events: Vec<WaterEvent>,
    /// Interior sample points (local frame, m) and the cell size (m) of each primitive
    /// shape's kind and size, and of each other collider.
    lattices: HashMap<LatticeOf, (Vec<Vec3>, Vec3)>,
    /// Bodies probed by each frame still in flight, by fluid frame serial.
    layouts: VecDeque<(u32, Vec<RigidBodyHandle>)>,
    /// The user's own queries (they come first in the fluid's list).
    pub(crate) user: Vec<WaterQuery>,
}

impl WaterData {
    pub(crate) fn get(&self, h: RigidBodyHandle) -> Option<BodyWater> {
        self.bodies.get(&h).copied()
    }

    pub(crate) fn take_events(&mut self) -> Vec<WaterEvent> {
        std::mem::take(&mut self.events)
    }

    /// Records the mean force and torque of one frame's impulses (N s and N m s over `dt`).
    pub(crate) fn set_impulses(
        &mut self,
        handles: &[RigidBodyHandle],
        impulses: &[[f64; 6]],
        dt: f32,
    ) {
        let gone = RigidBodyHandle::invalid();
        for (h, j) in handles.iter().zip(impulses).filter(|(h, _)| **h != gone) {
            let e = self.bodies.entry(*h).or_default();
            e.force = Vec3::new(j[0] as f32, j[1] as f32, j[2] as f32) / dt;
            e.torque = Vec3::new(j[3] as f32, j[4] as f32, j[5] as f32) / dt;
        }
    }

    /// The query list for the frame `serial`: the user's, then four probes per moving body
    /// the water sees (each body id's solids this frame; `handles` by id).
    pub(crate) fn queries(
        &mut self,
        serial: u32,
        (solids, owners): (&[Solid], &ByOwner),
        handles: &[RigidBodyHandle],
        h: f32,
        probe: bool,
    ) -> Vec<WaterQuery> {
        // Sized once: the list is rebuilt every frame.
        let most = (self.user.len() + PROBES * handles.len()).min(crate::queries::MAX_QUERIES);
        let mut list = Vec::with_capacity(most.max(self.user.len()));
        list.extend_from_slice(&self.user);
        let mut probed = Vec::with_capacity(handles.len());
        for (id, &bh) in handles.iter().enumerate() {
            if !probe || list.len() + PROBES > crate::queries::MAX_QUERIES {
                break;
            }
            let mut lo = Vec3::splat(f32::MAX);
            let mut hi = Vec3::splat(f32::MIN);
            for s in owners.of(id).map(|k| &solids[k]).filter(|s| s.moving) {
                lo = lo.min(s.aabb.mins);
                hi = hi.max(s.aabb.maxs);
            }
            if !(lo.is_finite() && hi.is_finite()) {
                continue;
            }
            for (x, z) in [(lo.x, lo.z), (hi.x, lo.z), (lo.x, hi.z), (hi.x, hi.z)] {
                let dx = if x == lo.x { -h } else { h };
                let dz = if z == lo.z { -h } else { h };
                list.push(WaterQuery::Column {
                    x: x + dx,
                    z: z + dz,
                });
            }
            probed.push(bh);
        }
        self.layouts.push_back((serial, probed));
        while self.layouts.len() > 8 {
            self.layouts.pop_front();
        }
        list
    }

    /// Takes the answers of frame `serial` (from the fluid's ring): levels and fractions (of
    /// the volume of each body's solids this frame, `visible` beside them), and the events of
    /// bodies whose wetness changed.
    pub(crate) fn take_answers(
        &mut self,
        (serial, answers): (u32, &[WaterAnswer]),
        (solids, visible, owners): (&[Solid], &[Visible], &ByOwner),
        table: &BodyTable,
        bodies: &RigidBodySet,
    ) {
        let Some(k) = self.layouts.iter().position(|(s, _)| *s == serial) else {
            return;
        };
        let probed = self
            .layouts
            .drain(..=k)
            .next_back()
            .map(|(_, p)| p)
            .unwrap_or_default();
        let probes = answers.get(self.user.len()..).unwrap_or(&[]);
        for (i, bh) in probed.iter().enumerate() {
            let Some(id) = table.get(*bh) else {
                continue;
            };
            // The wet probes' surface heights, in a fixed array (this runs for every body,
            // every frame).
            let mut heights = [0.0f32; PROBES];
            let mut n = 0;
            let mine = probes.get(i * PROBES..(i + 1) * PROBES).unwrap_or(&[]);
            for s in mine.iter().filter_map(WaterAnswer::surface) {
                heights[n] = s;
                n += 1;
            }
            let wet = &mut heights[..n];
            wet.sort_by(f32::total_cmp);
            let level = (!wet.is_empty()).then(|| {
                let n = wet.len();
                if n % 2 == 1 {
                    wet[n / 2]
                } else {
                    0.5 * (wet[n / 2 - 1] + wet[n / 2])
                }
            });
            let submerged = match level {
                Some(l) => {
                    let mine = owners.of(id as usize).map(|k| (&solids[k], &visible[k]));
                    self.fraction_below(mine, l)
                }
                None => 0.0,
            };
            let e = self.bodies.entry(*bh).or_default();
            let was = e.submerged > 0.0;
            e.level = level;
            e.submerged = submerged;
            match (was, submerged > 0.0) {
                (false, true) => self.events.push(WaterEvent::Entered(*bh)),
                (true, false) => self.events.push(WaterEvent::Left(*bh)),
                _ => {}
            }
        }
        self.bodies.retain(|h, _| bodies.get(*h).is_some());
        // Lattices of shapes and colliders gone are made again when needed.
        if self.lattices.len() > 2 * solids.len() + 64 {
            self.lattices.clear();
        }
    }

    /// Share of the volume of a body's solids below height `level`.
    fn fraction_below<'s>(
        &mut self,
        solids: impl Iterator<Item = (&'s Solid<'s>, &'s Visible)>,
        level: f32,
    ) -> f32 {
        let (mut below, mut all) = (0.0f64, 0.0f64);
        for (s, v) in solids {
            // Primitives' keys have the top bit set (`bodies::shape_key`).
            let of = match s.key >> 63 {
                1 => LatticeOf::Shape(s.key),
                _ => LatticeOf::Collider(v.handle),
            };
            let (pts, step) = self
                .lattices
                .entry(of)
                .or_insert_with(|| interior_lattice(s.shape));
            let pose = s.pose;
            // Each cell counts by the share of its vertical extent below the level.
            // Only heights matter: y = (R p).y + t.y, the rotation's second row dotted with p.
            let r = glam::Mat3::from_quat(pose.rotation);
            let row = Vec3::new(r.x_axis.y, r.y_axis.y, r.z_axis.y);
            let dy = row.abs().dot(*step).max(1e-9);
            let inv_dy = 1.0 / dy;
            let cell = (step.x * step.y * step.z) as f64;
            let ty = pose.translation.y;
            // Every cell centre lies in the shape's box: a level half a cell clear of it
            // leaves each share at 0 or 1 (what the sum gives, to rounding, without the loop).
            let b = &s.aabb;
            let share = if level - b.maxs.y >= 0.5 * dy {
                pts.len() as f32
            } else if b.mins.y - level >= 0.5 * dy {
                0.0
            } else {
                share_below(pts, row, ty, inv_dy, level)
            };
            all += cell * pts.len() as f64;
            below += cell * share as f64;
        }
        if all > 0.0 { (below / all) as f32 } else { 0.0 }
    }
}

/// Sum over the cells (local centres `pts`) of the share of each one's vertical extent
/// 1 / `inv_dy` below `level`, for heights y = row . p + ty.
fn share_below(pts: &[Vec3], row: Vec3, ty: f32, inv_dy: f32, level: f32) -> f32 {
    pts.iter()
        .map(|p| ((level - (row.dot(*p) + ty)) * inv_dy + 0.5).clamp(0.0, 1.0))
        .sum()
}

/// Centres of the cells of a 6 x 6 x 6 lattice over the shape's local box that lie inside
/// it, and the cell size (m). Shapes without volume give none.
fn interior_lattice(shape: &dyn rapier3d::parry::shape::Shape) -> (Vec<Vec3>, Vec3) {
    let b = shape.compute_local_aabb();
    let size = b.maxs - b.mins;
    if !size.is_finite() || size.min_element() <= 0.0 || size.max_element() > 1e3 {
        return (Vec::new(), Vec3::ZERO);
    }
    let step = size / LATTICE as f32;
    let mut pts = Vec::new();
    for i in 0..LATTICE {
        for j in 0..LATTICE {
            for k in 0..LATTICE {
                let p = b.mins + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * step;
                if shape.contains_local_point(p) {
                    pts.push(p);
                }
            }
        }
    }
    (pts, step)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;
    use rapier3d::parry::shape::{Ball, Capsule, Cuboid, Shape};

    /// Each body id lists exactly its solids, in the solids' order; solids of no body (owner
    /// 0) and owners past the ids are in no list. Random owners.
    #[test]
    fn each_id_lists_its_solids() {
        let mut r = rand::rng();
        let ball = Ball::new(0.1);
        for _ in 0..50 {
            let ids = r.random_range(0..20usize);
            let owners: Vec<u32> = (0..r.random_range(0..60))
                .map(|_| r.random_range(0..ids as u32 + 3))
                .collect();
            let solids: Vec<Solid> = owners
                .iter()
                .map(|&o| Solid::new(0, &ball, Default::default(), o, true))
                .collect();
            let by = ByOwner::new(&solids, ids);
            for id in 0..ids + 3 {
                let want: Vec<usize> = (0..owners.len())
                    .filter(|&k| id < ids && owners[k] as usize == id + 1)
                    .collect();
                assert_eq!(by.of(id).collect::<Vec<_>>(), want, "id {id} of {owners:?}");
            }
        }
    }

    /// A level half a cell above a collider's box (or below it) gives every cell its whole
    /// share (or none), as the loop `fraction_below` skips there would: random shapes, sizes,
    /// turns and heights, 1e-5 of the cells for rounding.
    #[test]
    fn a_level_clear_of_the_box_gives_whole_shares() {
        let mut r = rand::rng();
        for _ in 0..200 {
            let a = r.random_range(0.02..0.5f32);
            let shape: Box<dyn Shape> = match r.random_range(0..3) {
                0 => Box::new(Cuboid::new(Vec3::new(
                    a,
                    r.random_range(0.02..0.5),
                    a * 0.7,
                ))),
                1 => Box::new(Ball::new(a)),
                _ => Box::new(Capsule::new_y(a, a * 0.5)),
            };
            let (pts, step) = interior_lattice(shape.as_ref());
            assert!(!pts.is_empty());
            let axis = Vec3::new(r.random(), r.random(), r.random()) - 0.5;
            let rot =
                glam::Quat::from_axis_angle(axis.normalize_or(Vec3::Y), r.random_range(0.0..6.3));
            let pose = rapier3d::math::Pose::from_parts(
                Vec3::new(r.random_range(-5.0..5.0), r.random_range(-5.0..5.0), 0.3),
                rot,
            );
            let m = glam::Mat3::from_quat(pose.rotation);
            let row = Vec3::new(m.x_axis.y, m.y_axis.y, m.z_axis.y);
            let dy = row.abs().dot(step).max(1e-9);
            let b = shape.compute_aabb(&pose);
            let (ty, n) = (pose.translation.y, pts.len() as f32);
            let above = b.maxs.y + 0.5 * dy + r.random_range(0.0..0.1);
            let below = b.mins.y - 0.5 * dy - r.random_range(0.0..0.1);
            let full = share_below(&pts, row, ty, 1.0 / dy, above);
            let none = share_below(&pts, row, ty, 1.0 / dy, below);
            assert!((full - n).abs() <= 1e-5 * n, "above: {full} of {n}");
            assert!(none.abs() <= 1e-5 * n, "below: {none} of {n}");
        }
    }
}
