//! Friction of the water on moving bodies (`shaders/coupling/body_friction.wgsl`) and its CPU
//! twin ([`body_friction`]): the bodies' virtual fluid drags the water along their faces as
//! the closed walls do ([`crate::sph::walls::wall_friction`]), and the water drags them back.

use super::gpu_bodies::BodyBuffers;
use super::support::{body_face, footprint_cover};
use crate::fluid::GpuFluid;
use crate::fluid::frame::Frame;
use crate::heightmap::{HeightmapRaster, Layers};
use crate::params::FluidParams;
use crate::sph::walls::density_fraction;
use glam::Vec3;

/// The GPU pass over the fluid's read-write group, the heightmap's group and the coupling's
/// bodies.
pub struct FrictionPass {
    kernel: super::BodyKernel,
}

impl FrictionPass {
    /// Builds the pass for `fluid`, `raster`'s layers and `bodies`' group.
    pub fn new(fluid: &GpuFluid, raster: &HeightmapRaster, bodies: &BodyBuffers) -> Self {
        let src = include_str!("../../shaders/coupling/body_friction.wgsl");
        Self {
            kernel: super::BodyKernel::new(fluid, raster, bodies, src, "body_friction"),
        }
    }

    /// Stage, after the contact pass: the water's friction on the moving bodies ([`body_friction`]).
    pub fn drag_bodies(
        &self,
        frame: &mut Frame,
        fluid: &GpuFluid,
        raster: &HeightmapRaster,
        bodies: &BodyBuffers,
    ) {
        self.kernel
            .record(frame, "body_friction", fluid, raster, bodies);
    }
}

/// One particle's friction on the bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct Friction {
    /// The particle's velocity after it (m/s).
    pub vel: Vec3,
    /// Per body face within reach: (owner = body id + 1, impulse on the body in N s, angular
    /// impulse about its centre of mass in N m s).
    pub impulses: Vec<(u32, Vec3, Vec3)>,
}

/// CPU twin of `body_friction.wgsl` for the particle at `x` with velocity `v` (m/s): slot by
/// slot, for each body face `x` sees as virtual fluid ([`body_face`]: normal n, distance d;
/// cover c, [`footprint_cover`]), the velocity relative to the body at the face point
/// x - d n, along the face, v_t, changes by dv = -v_t min(1, k c Phi(d) dt), and the body
/// receives J = -m dv there. `rate` is k (1/s), `mass` the particle mass (kg), `dt` the
/// substep (s); the bodies' velocities and centres of mass come from `l.bodies`.
pub fn body_friction(
    l: &Layers,
    p: &FluidParams,
    rate: f32,
    mass: f32,
    dt: f32,
    x: Vec3,
    v: Vec3,
) -> Friction {
    let mut out = Friction {
        vel: v,
        impulses: Vec::new(),
    };
    let slots = l.top.len() / l.ground.len().max(1);
    let v3 = |a: &[f32; 4]| Vec3::new(a[0], a[1], a[2]);
    for k in 0..slots {
        let m = l.moving_in(x, k);
        let Some((n, d)) = body_face(l, p, x, &m) else {
            continue;
        };
        let owner = m.top.owner;
        let body = &l.bodies[owner as usize - 1];
        let (com, at) = (body.centre(), x - d * n);
        let vr = out.vel - v3(&body.linvel) - v3(&body.angvel).cross(at - com);
        let vt = vr - vr.dot(n) * n;
        let c = footprint_cover(l, p, x - m.offset, k, owner);
        let keep = (1.0 - rate * c * density_fraction(d, p.h) * dt).max(0.0);
        let dv = (keep - 1.0) * vt;
        let j = -mass * dv;
        if !j.is_finite() {
            continue;
        }
        out.vel += dv;
        out.impulses.push((owner, j, (at - com).cross(j)));
    }
    out
}
