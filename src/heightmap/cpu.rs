//! The heightmap on the CPU: [`Layers`], the reader every CPU twin of a pass that samples the
//! layers uses (as `shaders/coupling/prelude.wgsl` does on the GPU), and [`cpu_heightmap`],
//! the rasterizer's twin by parry ray casts.

use super::{HeightmapSpec, Layer, NO_BOTTOM, NO_SURFACE, Solid, Texel, moving_slots};
use crate::coupling::BodyGpu;
use glam::Vec3;

/// The heightmap layers as the CPU twin reads them.
pub struct Layers<'a> {
    pub spec: &'a HeightmapSpec,
    pub ground: &'a [Texel],
    /// The moving tops of every slot in use, slot-major (as `HeightmapRaster::read_layer`
    /// and [`cpu_heightmap`] give them).
    pub top: &'a [Texel],
    /// The moving bottoms, likewise.
    pub bottom: &'a [Texel],
    /// The bodies as the passes see them (their `offset` moves their layers); may be empty
    /// when every offset is zero.
    pub bodies: &'a [BodyGpu],
    /// The contact pass's particle radius (`ContactPass::radius`): moving bodies' tops and
    /// bottoms are moved out by it.
    pub radius: f32,
}

/// The moving layers at a point as they are now (see [`Layers::moving_at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moving {
    /// Top surface (normal, height moved by the body's offset).
    pub top: Texel,
    /// Bottom surface.
    pub bottom: Texel,
    /// The body's offset: the layers were read at texel_of(p - offset).
    pub offset: Vec3,
}

impl Layers<'_> {
    /// Texel (x, z) of `p`, clamped into the map.
    pub fn texel_of(&self, p: Vec3) -> (i32, i32) {
        let t = self.spec.texel();
        let [nx, nz] = self.spec.resolution;
        let x = ((p.x - self.spec.domain.min.x) / t.x)
            .floor()
            .clamp(0.0, (nx - 1) as f32) as i32;
        let z = ((p.z - self.spec.domain.min.z) / t.y)
            .floor()
            .clamp(0.0, (nz - 1) as f32) as i32;
        (x, z)
    }
    /// Texel `t` of layer `l`.
    pub fn at<'b>(&self, l: &'b [Texel], t: (i32, i32)) -> &'b Texel {
        &l[(t.1 as u32 * self.spec.resolution[0] + t.0 as u32) as usize]
    }
    /// Slot `k`'s moving layers at `p` now: read at p - offset and raised by offset.y, offset
    /// being the displacement of the body found at `p` since the heightmap was drawn, top and
    /// bottom moved out by the particle radius. `top.owner` 0: no body.
    pub fn moving_in(&self, p: Vec3, k: usize) -> Moving {
        let n = self.ground.len();
        let (tops, bottoms) = (&self.top[k * n..][..n], &self.bottom[k * n..][..n]);
        let first = self.at(tops, self.texel_of(p)).owner;
        let off = match self.bodies.get((first as usize).wrapping_sub(1)) {
            Some(b) if first != 0 => Vec3::from_slice(&b.offset[..3]),
            _ => Vec3::ZERO,
        };
        let t = self.texel_of(p - off);
        let (mut top, mut bottom) = (*self.at(tops, t), *self.at(bottoms, t));
        if first == 0 {
            top.owner = 0;
        }
        top.height += off.y + self.radius;
        bottom.height += off.y - self.radius;
        Moving {
            top,
            bottom,
            offset: off,
        }
    }
    /// The moving layers of the first slot whose body holds `p` (as
    /// `shaders/coupling/prelude.wgsl`); `top.owner` 0: no body holds it.
    pub fn moving_at(&self, p: Vec3) -> Moving {
        let slots = self.top.len() / self.ground.len().max(1);
        for k in 0..slots {
            let m = self.moving_in(p, k);
            if m.top.owner != 0 && p.y <= m.top.height && p.y >= m.bottom.height {
                return m;
            }
        }
        let none = Texel {
            normal: Vec3::ZERO,
            height: 0.0,
            owner: 0,
        };
        Moving {
            top: none,
            bottom: none,
            offset: Vec3::ZERO,
        }
    }
    /// 0 free, 1 below the ground, 2 inside a moving body.
    pub fn solid_at(&self, p: Vec3) -> u32 {
        if p.y < self.at(self.ground, self.texel_of(p)).height {
            return 1;
        }
        if self.moving_at(p).top.owner != 0 {
            return 2;
        }
        0
    }
}

/// CPU twin of the rasterizer: per texel centre, parry ray casts straight down (ground,
/// moving tops) and up (moving bottoms); the moving layers for every slot in use, slot-major
/// ([`moving_slots`]).
pub fn cpu_heightmap(spec: &HeightmapSpec, solids: &[Solid], layer: Layer) -> Vec<Texel> {
    if layer == Layer::Ground {
        return slot_heightmap(spec, solids, layer, &|_| true);
    }
    let (slot_of, used) = moving_slots(spec, solids);
    let mut out = Vec::new();
    for slot in 0..used {
        let in_slot = |k: usize| slot_of[k] == slot;
        out.extend(slot_heightmap(spec, solids, layer, &in_slot));
    }
    out
}

/// One layer from the solids `keep` admits (by index).
fn slot_heightmap(
    spec: &HeightmapSpec,
    solids: &[Solid],
    layer: Layer,
    keep: &dyn Fn(usize) -> bool,
) -> Vec<Texel> {
    use rapier3d::parry::query::Ray;
    let (lo, hi) = spec.y_range();
    let [nx, nz] = spec.resolution;
    let mut out = Vec::with_capacity((nx * nz) as usize);
    for k in 0..nz {
        for i in 0..nx {
            let c = spec.texel_centre(i, k);
            let (origin, dir) = match layer {
                Layer::MovingBottom => (Vec3::new(c.x, lo, c.y), Vec3::Y),
                _ => (Vec3::new(c.x, hi, c.y), Vec3::NEG_Y),
            };
            let ray = Ray::new(origin, dir);
            let mut best = Texel {
                normal: Vec3::ZERO,
                height: if layer == Layer::MovingBottom {
                    NO_BOTTOM
                } else {
                    NO_SURFACE
                },
                owner: 0,
            };
            let mut best_t = f32::MAX;
            for v in solids
                .iter()
                .enumerate()
                .filter(|(j, v)| v.moving == (layer != Layer::Ground) && keep(*j))
                .map(|(_, v)| v)
            {
                if let Some(hit) = v
                    .shape
                    .cast_ray_and_get_normal(&v.pose, &ray, hi - lo, true)
                    && hit.time_of_impact < best_t
                {
                    let (toi, mut n) = refine_hit(v, &ray, hit.time_of_impact, hit.normal);
                    best_t = toi;
                    if (layer == Layer::MovingBottom) != (n.y < 0.0) {
                        n = -n;
                    }
                    best = Texel {
                        normal: n,
                        height: ray.point_at(toi).y,
                        owner: v.owner,
                    };
                }
            }
            out.push(best);
        }
    }
    out
}

type Inside = Box<dyn Fn(Vec3) -> bool>;
type NormalAt = Box<dyn Fn(Vec3) -> Vec3>;

/// parry's ray casts on capsules and round shapes stop within a few millimetres of the
/// surface (iterative GJK tolerance). For those, bisect the entry point on exact containment
/// (within the radius of the inner shape, whose point projection is exact) and take the
/// normal from the inner shape's projection. Returns (time of impact, world normal).
fn refine_hit(
    solid: &Solid,
    ray: &rapier3d::parry::query::Ray,
    t: f32,
    normal: Vec3,
) -> (f32, Vec3) {
    use rapier3d::parry::query::PointQuery;
    use rapier3d::parry::shape::TypedShape;
    let pose = &solid.pose;
    let rounded: Option<(&dyn PointQuery, f32)> = match solid.shape.as_typed_shape() {
        TypedShape::Capsule(c) => Some((&c.segment, c.radius)),
        TypedShape::RoundCuboid(r) => Some((&r.inner_shape, r.border_radius)),
        TypedShape::RoundCylinder(r) => Some((&r.inner_shape, r.border_radius)),
        TypedShape::RoundCone(r) => Some((&r.inner_shape, r.border_radius)),
        TypedShape::RoundTriangle(r) => Some((&r.inner_shape, r.border_radius)),
        TypedShape::RoundConvexPolyhedron(r) => Some((&r.inner_shape, r.border_radius)),
        _ => None,
    };
    let local = |s: f32| pose.inverse_transform_point(ray.point_at(s));
    // Cylinders and cones: exact containment and normals (parry's ray casts on them are
    // iterative too).
    let analytic: Option<(Inside, NormalAt)> = match solid.shape.as_typed_shape() {
        TypedShape::Cylinder(c) => {
            let (hh, r) = (c.half_height, c.radius);
            Some((
                Box::new(move |p: Vec3| p.y.abs() <= hh && (p.x * p.x + p.z * p.z).sqrt() <= r),
                Box::new(move |p: Vec3| {
                    let radial = (p.x * p.x + p.z * p.z).sqrt();
                    if hh - p.y.abs() < r - radial {
                        Vec3::new(0.0, p.y.signum(), 0.0)
                    } else {
                        Vec3::new(p.x, 0.0, p.z).normalize_or_zero()
                    }
                }),
            ))
        }
        TypedShape::Cone(c) => {
            let (hh, r) = (c.half_height, c.radius);
            Some((
                Box::new(move |p: Vec3| {
                    p.y.abs() <= hh && (p.x * p.x + p.z * p.z).sqrt() <= r * (hh - p.y) / (2.0 * hh)
                }),
                Box::new(move |p: Vec3| {
                    let radial = (p.x * p.x + p.z * p.z).sqrt();
                    let side = Vec3::new(
                        p.x / radial.max(1e-12) * 2.0 * hh,
                        r,
                        p.z / radial.max(1e-12) * 2.0 * hh,
                    )
                    .normalize();
                    // Distance to the base plane vs to the lateral surface.
                    let to_base = p.y + hh;
                    let to_side = (r * (hh - p.y) / (2.0 * hh) - radial) * side.x.hypot(side.z);
                    if to_base < to_side { Vec3::NEG_Y } else { side }
                }),
            ))
        }
        _ => None,
    };
    if let Some((inside, normal_at)) = analytic {
        let (mut a, mut b) = ((t - 0.02).max(0.0), t + 0.02);
        if inside(local(a)) || !inside(local(b)) {
            return (t, normal);
        }
        for _ in 0..40 {
            let m = 0.5 * (a + b);
            if inside(local(m)) {
                b = m;
            } else {
                a = m;
            }
        }
        return (b, pose.transform_vector(normal_at(local(b))));
    }
    let Some((inner, radius)) = rounded else {
        return (t, normal);
    };
    let inside = |s: f32| inner.distance_to_local_point(local(s), true) <= radius;
    let (mut a, mut b) = ((t - 0.02).max(0.0), t + 0.02);
    if inside(a) || !inside(b) {
        return (t, normal);
    }
    for _ in 0..40 {
        let m = 0.5 * (a + b);
        if inside(m) {
            b = m;
        } else {
            a = m;
        }
    }
    let p = local(b);
    let n = (p - inner.project_local_point(p, true).point).normalize_or_zero();
    (b, pose.transform_vector(n))
}
