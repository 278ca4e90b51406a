//! The rapier glue, in one place: which colliders the water sees ([`visible_colliders`]), the
//! plain data handed to the GPU side (heightmap [`Solid`]s, [`BodyGpu`] per body), bodies the
//! water cannot trust (non-finite poses, velocities or mass properties: quarantined, never
//! uploaded), and the water's impulses applied back ([`ImpulseApplier`]).

use super::gpu_bodies::BodyGpu;
use super::table::BodyTable;
use crate::heightmap::Solid;
use foldhash::HashSet;
use glam::Vec3;
use rapier3d::prelude::{
    Collider, ColliderHandle, ColliderSet, InteractionGroups, RigidBody, RigidBodyHandle,
    RigidBodySet,
};

/// A collider the water sees this frame: its layer, owner and world pose.
#[derive(Debug, Clone, Copy)]
pub struct Visible {
    /// The collider.
    pub handle: ColliderHandle,
    /// Drawn into the moving layers (its body is dynamic or kinematic).
    pub moving: bool,
    /// Body id + 1 (0: no body).
    pub owner: u32,
    /// World pose, from the parent body's (current even when the body was moved by hand since
    /// rapier's last step; the collider's own pose is updated only by the next step).
    pub pose: rapier3d::math::Pose,
}

/// True when everything the water reads of `rb` is finite: pose, velocities, mass properties.
pub fn body_is_sound(rb: &RigidBody) -> bool {
    let mp = rb.mass_properties();
    let ii = mp.effective_world_inv_inertia;
    let v = [
        rb.translation(),
        rb.linvel(),
        rb.angvel(),
        rb.center_of_mass(),
        mp.effective_inv_mass,
    ];
    v.iter().all(|x| x.is_finite())
        && rb.rotation().is_finite()
        && [ii.m11, ii.m12, ii.m13, ii.m22, ii.m23, ii.m33]
            .iter()
            .all(|x| x.is_finite())
}

/// The colliders the water sees (not sensors, enabled, collision groups passing `groups`,
/// with a finite pose), with body ids assigned in `table` (fixed bodies get ids too, for
/// owners). Colliders of bodies that are not [`body_is_sound`] are left out and their bodies
/// added to `quarantined`.
pub fn visible_colliders(
    bodies: &RigidBodySet,
    colliders: &ColliderSet,
    groups: InteractionGroups,
    table: &mut BodyTable,
    quarantined: &mut Vec<RigidBodyHandle>,
) -> Vec<Visible> {
    let mut out = Vec::with_capacity(colliders.len());
    for (h, c) in colliders.iter() {
        if c.is_sensor() || !c.is_enabled() || !c.collision_groups().test(groups) {
            continue;
        }
        let (moving, owner, pose) = match (c.parent(), c.parent().and_then(|b| bodies.get(b))) {
            (Some(b), Some(rb)) => {
                if !body_is_sound(rb) {
                    if !quarantined.contains(&b) {
                        quarantined.push(b);
                    }
                    continue;
                }
                let local = c.position_wrt_parent().copied().unwrap_or_default();
                (!rb.is_fixed(), table.id(b) + 1, *rb.position() * local)
            }
            // A collider whose body is gone: no body to take impulses, no id.
            (Some(_), None) => (false, 0, *c.position()),
            (None, _) => (false, 0, *c.position()),
        };
        if !(pose.translation.is_finite() && pose.rotation.is_finite()) {
            continue;
        }
        out.push(Visible {
            handle: h,
            moving,
            owner,
            pose,
        });
    }
    out
}

/// Key of a collider's shape for the heightmap's tessellation cache and the submerged
/// fraction's lattices ([`crate::coupling::WaterWorld::body_water`]). A ball, cuboid,
/// capsule, cylinder or cone (round or not) is keyed by its kind and dimensions, so the
/// identical props of a game (a hundred crates) share one mesh and one lattice: a 63-bit hash
/// of them with the top bit set. Any other shape is keyed by its shared shape's address (a
/// shape replaced by `set_shape` gets a new key), which never has the top bit set.
pub fn shape_key(c: &Collider) -> u64 {
    primitive_key(c.shape())
        .unwrap_or_else(|| std::sync::Arc::as_ptr(&c.shared_shape().0) as *const () as usize as u64)
}

/// The key of a primitive shape from its kind and dimensions ([`shape_key`]); `None` for
/// other shapes.
pub fn primitive_key(s: &dyn rapier3d::parry::shape::Shape) -> Option<u64> {
    use std::hash::{BuildHasher, Hasher};
    let v = |x: Vec3| [x.x, x.y, x.z];
    // Half height, radius and border of a shape about an axis.
    let axial = |hh: f32, r: f32, border: f32| [hh, r, border, 0.0, 0.0, 0.0, 0.0];
    use rapier3d::parry::shape::ShapeType as T;
    // The kind first (one call), then one downcast: this runs for every collider every frame.
    let kind = s.shape_type();
    let p: [f32; 7] = match kind {
        T::Ball => [s.as_ball()?.radius, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        T::Cuboid => {
            let [x, y, z] = v(s.as_cuboid()?.half_extents);
            [x, y, z, 0.0, 0.0, 0.0, 0.0]
        }
        T::RoundCuboid => {
            let c = s.as_round_cuboid()?;
            let [x, y, z] = v(c.inner_shape.half_extents);
            [x, y, z, c.border_radius, 0.0, 0.0, 0.0]
        }
        T::Capsule => {
            let c = s.as_capsule()?;
            let ([ax, ay, az], [bx, by, bz]) = (v(c.segment.a), v(c.segment.b));
            [ax, ay, az, bx, by, bz, c.radius]
        }
        T::Cylinder => s
            .as_cylinder()
            .map(|c| axial(c.half_height, c.radius, 0.0))?,
        T::Cone => s.as_cone().map(|c| axial(c.half_height, c.radius, 0.0))?,
        T::RoundCylinder => s.as_round_cylinder().map(|c| {
            let i = &c.inner_shape;
            axial(i.half_height, i.radius, c.border_radius)
        })?,
        T::RoundCone => s.as_round_cone().map(|c| {
            let i = &c.inner_shape;
            axial(i.half_height, i.radius, c.border_radius)
        })?,
        _ => return None,
    };
    let mut h = foldhash::fast::FixedState::with_seed(0x0063_6173_6361_7461).build_hasher();
    h.write_u32(kind as u32);
    for x in p {
        h.write_u32(x.to_bits());
    }
    let h = h.finish();
    Some(h | 1 << 63)
}

/// The heightmap's plain-data view of the visible colliders.
pub fn solids<'a>(colliders: &'a ColliderSet, visible: &[Visible]) -> Vec<Solid<'a>> {
    visible
        .iter()
        .map(|v| {
            let c = &colliders[v.handle];
            Solid::new(shape_key(c), c.shape(), v.pose, v.owner, v.moving)
        })
        .collect()
}

/// The GPU state of body `h` for this frame: velocities, centre of mass, inverse mass and
/// inertia (world frame) and gravity for dynamic bodies; velocities and centre of mass for
/// kinematic ones; the centre of mass for fixed ones; zero for removed or quarantined ones.
pub fn pack_body(bodies: &RigidBodySet, h: RigidBodyHandle, gravity: Vec3) -> BodyGpu {
    let v4 = |v: Vec3| v.extend(0.0).into();
    match bodies.get(h) {
        Some(rb) if !body_is_sound(rb) => BodyGpu::default(),
        Some(rb) if !rb.is_fixed() => {
            let mp = rb.mass_properties();
            let (im, ii) = if rb.is_dynamic() {
                (mp.effective_inv_mass, mp.effective_world_inv_inertia)
            } else {
                (Vec3::ZERO, Default::default())
            };
            BodyGpu {
                linvel: v4(rb.linvel()),
                angvel: v4(rb.angvel()),
                com: v4(rb.center_of_mass()),
                inv_mass: v4(im),
                inv_inertia_a: [ii.m11, ii.m12, ii.m13, ii.m22],
                inv_inertia_b: [ii.m23, ii.m33, 0.0, 0.0],
                gravity: if rb.is_dynamic() {
                    v4(gravity * rb.gravity_scale())
                } else {
                    [0.0; 4]
                },
                offset: [0.0; 4],
            }
        }
        Some(rb) => BodyGpu {
            com: v4(rb.center_of_mass()),
            ..Default::default()
        },
        None => BodyGpu::default(),
    }
}

/// An impulse and angular impulse (N s, N m s): J then T.
pub type Impulse = [f32; 6];

/// What a read-back batch of impulse sums covers: the frame it was summed in, the body of
/// each id then, and the impulse already applied to each body for that frame by prediction.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// Frame the sums were taken in.
    pub frame: u64,
    /// Body of each id.
    pub handles: Vec<RigidBodyHandle>,
    /// Impulse applied ahead for that frame, per id (empty: none).
    pub predicted: Vec<Impulse>,
}

/// Applies the water's impulses to the rapier bodies.
///
/// The prediction is applied as a force over rapier's step (`add_force(P / dt)`, kept for that
/// one step: the difference from the last frame's is added, so the game's own forces stay), as
/// gravity is: rapier integrates both over its substeps, so a body the water holds up reads at
/// rest after the step. (An impulse at the start of the step against gravity spread over
/// rapier's four substeps leaves it reading -3/8 g dt, as `Readback::Sync`, which applies the
/// true sums as impulses, does: measured -0.06 m/s.)
///
/// The sums of frame k reach the CPU a frame late (in `Readback::Async`), after rapier already
/// stepped frame k without them. Two things keep the bodies right anyway:
/// - **prediction**: before rapier steps frame k, each body gets P, the mean of the upward
///   part of what it received in the last four frames that came back, at most twice what
///   holds it against gravity for a frame ([`ImpulseApplier::prediction`]), so a body at rest
///   on the water reads at rest (`linvel` about 0) instead of falling by g dt every frame, and
///   a transient (a box slamming into the water) is not predicted again;
/// - **correction**: when the true sums J of frame k come back, the body gets D = J - P, and is
///   also moved by what D would have done over the time it was late (x += late D / m, a
///   rotation by late I^-1 T_D about the centre of mass), so a late impulse does not let a
///   body overrun the water (a box slamming into water would otherwise sink a frame's travel
///   too deep and be thrown out).
#[derive(Debug, Default)]
pub struct ImpulseApplier {
    /// What is kept of each body, by its [`BodyTable`] id, read in id order as the batches
    /// list the bodies; a record names its body, and starts over when its id is another's.
    kept: Vec<Kept>,
    /// Batches applied so far.
    pub applied: u64,
}

/// What [`ImpulseApplier`] keeps of one body.
#[derive(Debug, Clone, Copy)]
struct Kept {
    /// The body the record is of (an id handed to another body starts a new record).
    owner: RigidBodyHandle,
    /// The last four impulses that came back (newest first); all zero until one came.
    latest: [Impulse; 4],
    /// Whether an impulse came back for it.
    touched: bool,
    /// The force and torque (N, N m) kept on it for rapier's next step.
    force: (Vec3, Vec3),
}

impl ImpulseApplier {
    /// Applies a batch of true sums (`impulses[id]`) that is `late` seconds late.
    pub fn correct(
        &mut self,
        bodies: &mut RigidBodySet,
        batch: &Batch,
        impulses: &[[f64; 6]],
        late: f32,
    ) {
        for (id, imp) in impulses.iter().enumerate() {
            let Some(&h) = batch.handles.get(id) else {
                break;
            };
            let j: Impulse = imp.map(|x| x as f32);
            if !j.iter().all(|x| x.is_finite()) {
                continue;
            }
            if h == RigidBodyHandle::invalid() {
                continue;
            }
            let k = self.kept_mut(id, h);
            k.latest = [j, k.latest[0], k.latest[1], k.latest[2]];
            k.touched = true;
            let Some(rb) = bodies.get_mut(h) else {
                continue;
            };
            if !rb.is_dynamic() || !body_is_sound(rb) {
                continue;
            }
            let p = batch.predicted.get(id).copied().unwrap_or_default();
            let d: Impulse = std::array::from_fn(|k| j[k] - p[k]);
            if d.iter().any(|&x| x != 0.0) {
                let (dj, dt) = (Vec3::new(d[0], d[1], d[2]), Vec3::new(d[3], d[4], d[5]));
                rb.apply_impulse(dj, true);
                rb.apply_torque_impulse(dt, true);
                if late > 0.0 {
                    catch_up(rb, dj, dt, late);
                }
            }
        }
        self.applied += 1;
    }

    /// Makes the force (and torque) this applier keeps on `rb` be `j / dt` for rapier's next
    /// step, changing the body's user force by the difference from what it kept before, so
    /// the game's own forces on the body stay as they are.
    fn set_force(
        &mut self,
        rb: &mut RigidBody,
        (id, h): (usize, RigidBodyHandle),
        j: Impulse,
        dt: f32,
    ) {
        let f = Vec3::new(j[0], j[1], j[2]) / dt;
        let t = Vec3::new(j[3], j[4], j[5]) / dt;
        let (of, ot) = std::mem::replace(&mut self.kept_mut(id, h).force, (f, t));
        if f != of || t != ot {
            rb.add_force(f - of, true);
            rb.add_torque(t - ot, true);
        }
    }

    /// The impulse each id of `handles` is predicted to receive this frame: the mean of its
    /// last four along `up` (against gravity), clamped to [0, 2 m |g| dt] (m |g| dt holds a
    /// body of mass m up against gravity `g` for a frame `dt`; zero for bodies the water has
    /// not touched). A steady float, noisy and bursty as SPH impulses are, is predicted
    /// without bias; a transient (a box slamming into the water) is predicted to at most twice
    /// the hold, a velocity error of g dt for a frame.
    pub fn prediction(
        &self,
        bodies: &RigidBodySet,
        handles: &[RigidBodyHandle],
        gravity: Vec3,
        dt: f32,
    ) -> Vec<Impulse> {
        let up = (-gravity).normalize_or_zero();
        handles
            .iter()
            .enumerate()
            .map(|(id, h)| {
                let last = match self.kept.get(id) {
                    Some(k) if k.touched && k.owner == *h => &k.latest,
                    _ => return Impulse::default(),
                };
                let Some(rb) = bodies.get(*h) else {
                    return Impulse::default();
                };
                let hold = rb.mass() * (gravity * rb.gravity_scale()).length() * dt;
                let along: f32 = last
                    .iter()
                    .map(|j| Vec3::new(j[0], j[1], j[2]).dot(up))
                    .sum::<f32>()
                    / last.len() as f32;
                let j = up * along.clamp(0.0, 2.0 * hold);
                [j.x, j.y, j.z, 0.0, 0.0, 0.0]
            })
            .collect()
    }

    /// Applies a prediction (from [`ImpulseApplier::prediction`]) as a force over rapier's
    /// coming step of `dt` (replacing the last frame's).
    pub fn predict(
        &mut self,
        bodies: &mut RigidBodySet,
        handles: &[RigidBodyHandle],
        p: &[Impulse],
        dt: f32,
    ) {
        for (id, (&h, imp)) in handles.iter().zip(p).enumerate() {
            if let Some(rb) = bodies.get_mut(h)
                && rb.is_dynamic()
                && body_is_sound(rb)
            {
                self.set_force(rb, (id, h), *imp, dt);
            }
        }
    }

    /// The record of id `id`, begun (zeroed) if new or another body's.
    fn kept_mut(&mut self, id: usize, owner: RigidBodyHandle) -> &mut Kept {
        let fresh = Kept {
            owner,
            latest: [Impulse::default(); 4],
            touched: false,
            force: (Vec3::ZERO, Vec3::ZERO),
        };
        if id >= self.kept.len() {
            self.kept.resize(id + 1, fresh);
        }
        let k = &mut self.kept[id];
        if k.owner != owner {
            *k = fresh;
        }
        k
    }
}

/// Moves `rb` by what impulse `j` and angular impulse `t` would have done over `time` seconds:
/// x += time J / m, and a rotation by time I^-1 T about the centre of mass.
fn catch_up(rb: &mut RigidBody, j: Vec3, t: Vec3, time: f32) {
    let mp = rb.mass_properties();
    let ii = mp.effective_world_inv_inertia;
    let dw = Vec3::new(
        ii.m11 * t.x + ii.m12 * t.y + ii.m13 * t.z,
        ii.m12 * t.x + ii.m22 * t.y + ii.m23 * t.z,
        ii.m13 * t.x + ii.m23 * t.y + ii.m33 * t.z,
    );
    let dv = j * mp.effective_inv_mass;
    let turn = glam::Quat::from_scaled_axis(dw * time);
    let com = rb.center_of_mass();
    let x = com + turn * (rb.translation() - com) + dv * time;
    let rot = (turn * rb.rotation()).normalize();
    rb.set_translation(x, true);
    rb.set_rotation(rot, true);
}

/// Bodies reported as quarantined, warned about once each.
#[derive(Debug, Default)]
pub struct Quarantine {
    now: Vec<RigidBodyHandle>,
    warned: HashSet<RigidBodyHandle>,
}

impl Quarantine {
    /// Starts a frame's list.
    pub fn begin(&mut self) -> &mut Vec<RigidBodyHandle> {
        self.now.clear();
        &mut self.now
    }

    /// Logs the bodies quarantined for the first time.
    pub fn report(&mut self) {
        for h in &self.now {
            if self.warned.insert(*h) {
                log::warn!(
                    "cascata: body {h:?} has a non-finite pose, velocity or mass; the water \
                     ignores it until it is finite again"
                );
            }
        }
        self.warned.retain(|h| self.now.contains(h));
    }

    /// This frame's quarantined bodies.
    pub fn bodies(&self) -> &[RigidBodyHandle] {
        &self.now
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;
    use rapier3d::prelude::SharedShape;

    /// Shapes of one kind and size share a key (made apart, so their `Arc`s differ); any other
    /// size, or another kind of the same dimensions, gets another; a shape that is no
    /// primitive is keyed by its address, which never has the top bit of a primitive's key.
    #[test]
    fn primitive_shapes_of_one_size_share_a_key() {
        let mut r = rand::rng();
        for _ in 0..200 {
            let (a, b, c) = (
                r.random_range(0.01..1.0f32),
                r.random_range(0.01..1.0f32),
                r.random_range(0.001..0.01f32),
            );
            let make = |k: u32, a: f32, b: f32| match k {
                0 => SharedShape::ball(a),
                1 => SharedShape::cuboid(a, b, a),
                2 => SharedShape::round_cuboid(a, b, a, c),
                3 => SharedShape::capsule_y(a, b),
                4 => SharedShape::cylinder(a, b),
                5 => SharedShape::round_cylinder(a, b, c),
                6 => SharedShape::cone(a, b),
                _ => SharedShape::round_cone(a, b, c),
            };
            let key = |s: &SharedShape| primitive_key(s.as_ref()).expect("a primitive");
            let k = r.random_range(0..8u32);
            let (one, two) = (make(k, a, b), make(k, a, b));
            assert_eq!(key(&one), key(&two), "kind {k}, {a} x {b}");
            assert_ne!(
                key(&one),
                key(&make(k, a * 1.01, b)),
                "kind {k}, another size"
            );
            assert_ne!(
                key(&one),
                key(&make((k + 1) % 8, a, b)),
                "kind {k} and the next"
            );
            assert!(key(&one) >> 63 == 1);
        }
        let hull = SharedShape::convex_hull(&[Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z]).unwrap();
        assert!(primitive_key(hull.as_ref()).is_none());
        let c = rapier3d::prelude::ColliderBuilder::new(hull).build();
        assert!(shape_key(&c) >> 63 == 0, "an address keys a convex hull");
    }
}
