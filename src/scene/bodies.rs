//! What a scene's bodies and basin are in rapier terms: the collider of a [`BodySpec`], its
//! rotation, a kinematic path's position at a time, the fixed slabs around the domain and the
//! blocks' particle counts. Shared by [`super::SceneRun`] and the bevy viewer.

use super::{BodyKind, BodySpec, Positive, Scene, ShapeSpec, Waypoint};
use crate::error::{CascataError, Result};
use crate::params::FluidParams;
use glam::{EulerRot, Quat, Vec3};
use rapier3d::parry::utils::Array2;
use rapier3d::prelude::ColliderBuilder;

impl BodySpec {
    /// Its rotation (Euler XYZ from degrees).
    pub fn rotation_quat(&self) -> Quat {
        let [x, y, z] = self.rotation.0.map(f32::to_radians);
        Quat::from_euler(EulerRot::XYZ, x, y, z)
    }

    /// Its collider (shape only: density, pose and parent are the caller's), or why it cannot
    /// be built.
    pub fn collider(&self) -> Result<ColliderBuilder> {
        let bad = |what: &'static str| CascataError::Unsupported {
            what,
            by: "scene bodies",
        };
        let c = match &self.shape {
            ShapeSpec::Cuboid { half } => {
                let h = Vec3::from(*half);
                if h.min_element() <= 0.0 {
                    return Err(bad("a cuboid with a half extent <= 0"));
                }
                ColliderBuilder::cuboid(h.x, h.y, h.z)
            }
            ShapeSpec::Ball { radius } => ColliderBuilder::ball(radius.0),
            ShapeSpec::Capsule {
                half_height,
                radius,
            } => ColliderBuilder::capsule_y(half_height.0, radius.0),
            ShapeSpec::Cylinder {
                half_height,
                radius,
            } => ColliderBuilder::cylinder(half_height.0, radius.0),
            ShapeSpec::ConvexHull { points } => {
                let pts: Vec<Vec3> = points.iter().map(|&p| p.into()).collect();
                ColliderBuilder::convex_hull(&pts)
                    .ok_or(bad("a convex hull of flat or < 4 points"))?
            }
            ShapeSpec::Heightfield { heights, size } => {
                let rows = heights.len();
                let cols = heights.first().map_or(0, Vec::len);
                if rows < 2 || cols < 2 || heights.iter().any(|r| r.len() != cols) {
                    return Err(bad("a heightfield that is not a grid of at least 2 x 2"));
                }
                if heights.iter().flatten().any(|h| !h.is_finite()) {
                    return Err(bad("a heightfield with a non-finite height"));
                }
                // Column-major: row i (along z) varies fastest.
                let data: Vec<f32> = (0..cols)
                    .flat_map(|j| heights.iter().map(move |r| r[j]))
                    .collect();
                ColliderBuilder::heightfield(Array2::new(rows, cols, data), Vec3::from(*size))
            }
        };
        if let BodyKind::Kinematic { path, .. } = &self.kind
            && (path.is_empty() || path.windows(2).any(|w| w[1].t <= w[0].t))
        {
            return Err(bad(
                "a kinematic path that is empty or not increasing in time",
            ));
        }
        Ok(c)
    }

    /// Its default colour: wood-brown when lighter than water, slate when not (linear RGBA).
    pub fn display_color(&self) -> [f32; 4] {
        self.color.unwrap_or(if self.density.0 < 1000.0 {
            [0.75, 0.55, 0.3, 1.0]
        } else {
            [0.35, 0.35, 0.4, 1.0]
        })
    }
}

impl BodyKind {
    /// A kinematic body's position at time `t` (s): linear between waypoints, held past the
    /// ends or looped when `repeat`. `None` for other kinds.
    pub fn position_at(&self, t: f32) -> Option<Vec3> {
        match self {
            BodyKind::Kinematic { path, repeat } => along(path, *repeat, t),
            _ => None,
        }
    }
}

fn along(path: &[Waypoint], repeat: bool, t: f32) -> Option<Vec3> {
    let (first, last) = (path.first()?, path.last()?);
    let span = last.t - first.t;
    let t = if repeat && span > 0.0 {
        first.t + (t - first.t).rem_euclid(span)
    } else {
        t.clamp(first.t, last.t)
    };
    let k = path.iter().position(|w| w.t >= t).unwrap_or(path.len() - 1);
    if k == 0 {
        return Some(first.position.into());
    }
    let (a, b) = (path[k - 1], path[k]);
    let f = (t - a.t) / (b.t - a.t);
    Some(Vec3::from(a.position).lerp(b.position.into(), f))
}

/// A fixed slab of the basin: centre and half extents (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slab {
    pub centre: Vec3,
    pub half: Vec3,
}

impl Scene {
    /// Fixed slabs on the domain's closed faces except the top (a floor under it, walls around
    /// it), just outside the domain and 2 h (at least 5 cm) thick, so that rapier's bodies stay
    /// over the water.
    pub fn basin(p: &FluidParams) -> Vec<Slab> {
        let (lo, hi) = (p.domain.min, p.domain.max);
        let (c, e) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
        let t = 0.05f32.max(2.0 * p.h);
        let o = p.open;
        [
            (
                !o.neg_y,
                Vec3::new(c.x, lo.y - t, c.z),
                Vec3::new(e.x + 2.0 * t, t, e.z + 2.0 * t),
            ),
            (
                !o.neg_x,
                Vec3::new(lo.x - t, c.y, c.z),
                Vec3::new(t, e.y, e.z + 2.0 * t),
            ),
            (
                !o.pos_x,
                Vec3::new(hi.x + t, c.y, c.z),
                Vec3::new(t, e.y, e.z + 2.0 * t),
            ),
            (
                !o.neg_z,
                Vec3::new(c.x, c.y, lo.z - t),
                Vec3::new(e.x, e.y, t),
            ),
            (
                !o.pos_z,
                Vec3::new(c.x, c.y, hi.z + t),
                Vec3::new(e.x, e.y, t),
            ),
        ]
        .into_iter()
        .filter(|w| w.0)
        .map(|(_, centre, half)| Slab { centre, half })
        .collect()
    }

    /// Where a body dropped under the first faucet appears ([`drop_point`] straight down from
    /// its nozzle; from over the domain's centre without a faucet).
    pub fn drop_under_faucet(&self, p: &FluidParams) -> Option<Vec3> {
        let d = p.domain;
        let from = self.faucets.first().map_or(
            Vec3::new(
                0.5 * (d.min.x + d.max.x),
                d.max.y,
                0.5 * (d.min.z + d.max.z),
            ),
            |f| Vec3::from(f.position),
        );
        drop_point(from, Vec3::NEG_Y, p)
    }

    /// The blocks as (corner, particle counts) at the fluid's spacing.
    pub fn block_counts(&self, p: &FluidParams) -> Vec<(Vec3, [u32; 3])> {
        self.blocks
            .iter()
            .map(|b| {
                let (lo, hi) = (Vec3::from(b.min), Vec3::from(b.max));
                let counts = ((hi - lo) / p.spacing).floor().max(Vec3::ZERO).as_uvec3();
                (lo, counts.to_array())
            })
            .collect()
    }
}

impl BodySpec {
    /// The `n`-th body a viewer drops at `at` (a key press, a click): the shapes cycle through
    /// a box, a ball, a capsule, a cylinder and a convex wedge, 3 to 6 spacings across, lighter
    /// and heavier than water in turn (500, 1800, 700, 400, 2400 kg/m^3), each turned a little
    /// differently.
    pub fn dropped(n: u32, at: Vec3, spacing: f32) -> Self {
        let s = spacing;
        let (shape, density) = match n % 5 {
            0 => (
                ShapeSpec::Cuboid {
                    half: Vec3::new(3.0 * s, 1.5 * s, 2.5 * s).into(),
                },
                500.0,
            ),
            1 => (
                ShapeSpec::Ball {
                    radius: Positive(2.5 * s),
                },
                1800.0,
            ),
            2 => (
                ShapeSpec::Capsule {
                    half_height: Positive(2.0 * s),
                    radius: Positive(1.5 * s),
                },
                700.0,
            ),
            3 => (
                ShapeSpec::Cylinder {
                    half_height: Positive(1.5 * s),
                    radius: Positive(2.5 * s),
                },
                400.0,
            ),
            _ => (
                ShapeSpec::ConvexHull {
                    points: [
                        [-3.0, -1.5, -2.0],
                        [3.0, -1.5, -2.0],
                        [-3.0, -1.5, 2.0],
                        [3.0, -1.5, 2.0],
                        [-3.0, 1.5, 0.0],
                        [3.0, 1.5, 0.0],
                    ]
                    .map(|p| (Vec3::from(p) * s).into())
                    .to_vec(),
                },
                2400.0,
            ),
        };
        let turn = (n as f32 * 37.0) % 360.0;
        BodySpec {
            shape,
            position: at.into(),
            rotation: Vec3::new(turn * 0.25, turn, 0.0).into(),
            kind: BodyKind::Dynamic,
            density: Positive(density),
            velocity: Vec3::ZERO.into(),
            at: 0.0,
            color: None,
        }
    }
}

/// Where a body dropped along a ray (from `origin` along `dir`, a cursor's or a faucet's)
/// appears: the ray's crossing of the plane at 80 % of the domain's height, moved in to at
/// least 4 spacings from the side walls. `None` when the ray runs parallel to that plane or
/// away from it.
pub fn drop_point(origin: Vec3, dir: Vec3, p: &FluidParams) -> Option<Vec3> {
    let d = p.domain;
    let top = d.min.y + 0.8 * (d.max.y - d.min.y);
    if !(origin.is_finite() && dir.is_finite()) || dir.y.abs() < 1e-6 {
        return None;
    }
    let t = (top - origin.y) / dir.y;
    if t < 0.0 {
        return None;
    }
    let x = origin + t * dir;
    let m = (4.0 * p.spacing).min(0.5 * (d.max.x - d.min.x).min(d.max.z - d.min.z));
    Some(Vec3::new(
        x.x.clamp(d.min.x + m, d.max.x - m),
        top,
        x.z.clamp(d.min.z + m, d.max.z - m),
    ))
}
