//! The contact pass (`shaders/coupling/contact.wgsl`) and its CPU twin ([`contact_cpu`]).

use super::gpu_bodies::{BodyBuffers, BodyGpu, FIXED_SCALE, WaterShare};
use crate::error::{CascataError, Result};
use crate::fluid::GpuFluid;
use crate::fluid::frame::Frame;
use crate::heightmap::{HeightmapRaster, Layers};
use crate::params::FluidParams;
use crate::sph::pbf2013::clamp_to_walls;
use glam::Vec3;

/// Contact settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSettings {
    /// Restitution e in [0, 1] of water against solids (reflection c = 1 + e); 0 suits water.
    pub restitution: f32,
    /// Distance a reflected particle is put outside the surface (m).
    pub skin: f32,
    /// Bisection iterations after the linear march.
    pub bisection: u32,
    /// Most linear-march steps per particle and substep (a segment longer than this many
    /// texels is marched more coarsely).
    pub max_steps: u32,
    /// Distance particle centres keep from a moving body's top and bottom (m); `None`: under
    /// WCSPH half the fluid's spacing, the radius of the water a particle stands for (without
    /// it water touches a body with no gap, so a floating body sinks about s/2 deeper than
    /// Archimedes); under PBF 0, as at the domain walls: the bodies' virtual fluid
    /// ([`super::support::body_terms`]) keeps the water that far off by itself.
    pub radius: Option<f32>,
    /// Friction rate k of the water on moving bodies (1/s; [`super::friction::body_friction`]):
    /// within h of a body's face the water's velocity relative to the body, along the face,
    /// loses k c Phi(d) dt a substep, and the body the opposite. `None`: under PBF
    /// [`BODY_FRICTION`], under WCSPH 0 (its model as the paper has it; 12 /s did not quiet a
    /// floating WCSPH box). 0 lets bodies slide through the water on pressure alone.
    pub friction: Option<f32>,
}

/// Default friction rate of the water on moving bodies under PBF (1/s): with it a floating
/// box stopped drifting into the basin's wall and rocking (README, tests of the coupling).
pub const BODY_FRICTION: f32 = 12.0;

impl Default for ContactSettings {
    fn default() -> Self {
        Self {
            restitution: 0.0,
            skin: 1e-4,
            bisection: 12,
            max_steps: 64,
            radius: None,
            friction: None,
        }
    }
}

impl ContactSettings {
    /// Checks the values.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.restitution) {
            return Err(CascataError::OutOfRange {
                field: "restitution",
                value: self.restitution,
                min: 0.0,
                max: 1.0,
            });
        }
        if !(self.skin.is_finite() && self.skin >= 0.0 && self.skin < 0.1) {
            return Err(CascataError::OutOfRange {
                field: "skin",
                value: self.skin,
                min: 0.0,
                max: 0.1,
            });
        }
        if let Some(r) = self.radius
            && !(r.is_finite() && (0.0..0.1).contains(&r))
        {
            return Err(CascataError::OutOfRange {
                field: "radius",
                value: r,
                min: 0.0,
                max: 0.1,
            });
        }
        if let Some(k) = self.friction
            && !(k.is_finite() && (0.0..=1.0e4).contains(&k))
        {
            return Err(CascataError::OutOfRange {
                field: "friction",
                value: k,
                min: 0.0,
                max: 1.0e4,
            });
        }
        if self.max_steps == 0 || self.max_steps > 4096 || self.bisection > 64 {
            return Err(CascataError::OutOfRange {
                field: "max_steps / bisection",
                value: self.max_steps as f32,
                min: 1.0,
                max: 4096.0,
            });
        }
        Ok(())
    }
}

/// The GPU contact pass (`shaders/coupling/contact.wgsl`) over the fluid's read-write group,
/// the heightmap's group and the coupling's bodies.
pub struct ContactPass {
    kernel: super::BodyKernel,
    /// `contact_friction`: the contact, then the bodies' friction, in one pass.
    with_friction: super::BodyKernel,
}

impl ContactPass {
    /// Builds the pass for `fluid`, `raster`'s layers and `bodies`' group.
    pub fn new(fluid: &GpuFluid, raster: &HeightmapRaster, bodies: &BodyBuffers) -> Self {
        let src = include_str!("../../shaders/coupling/contact.wgsl");
        Self {
            kernel: super::BodyKernel::new(fluid, raster, bodies, src, "contact_pass"),
            with_friction: super::BodyKernel::new(fluid, raster, bodies, src, "contact_friction"),
        }
    }

    /// Stage, for bodies with friction: [`ContactPass::resolve_contacts`] and then the water's
    /// friction on the moving bodies ([`super::friction::FrictionPass::drag_bodies`]) in one
    /// pass, which gives what the two give, one dispatch a substep fewer.
    pub fn resolve_contacts_with_friction(
        &self,
        frame: &mut Frame,
        fluid: &GpuFluid,
        raster: &HeightmapRaster,
        bodies: &BodyBuffers,
    ) {
        self.with_friction
            .record(frame, "contact_friction", fluid, raster, bodies);
    }

    /// Stage: the contact search after integrate; moves particles out of solids and sums their
    /// impulses on the bodies.
    pub fn resolve_contacts(
        &self,
        frame: &mut Frame,
        fluid: &GpuFluid,
        raster: &HeightmapRaster,
        bodies: &BodyBuffers,
    ) {
        self.kernel.record(frame, "contact", fluid, raster, bodies);
    }
}

/// One particle's substep as the contact pass sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moved {
    /// Position before integrate, A (m).
    pub prev: Vec3,
    /// Position after integrate, B (m).
    pub pos: Vec3,
    /// Velocity after integrate (m/s).
    pub vel: Vec3,
    /// The substep (s).
    pub dt: f32,
}

/// Texels searched sideways for free water at a caught particle's height (contact.wgsl's
/// `SQUEEZE_TEXELS`).
pub const SQUEEZE_TEXELS: u32 = 32;

/// Where water caught under a body resting on the floor or the ground goes: the nearest free
/// point level with `b` inside the domain, along x, z and the diagonals, one texel further each
/// round, up to [`SQUEEZE_TEXELS`] texels. CPU twin of contact.wgsl's `squeezed_out`.
pub fn squeezed_out(l: &Layers, b: Vec3) -> Option<Vec3> {
    let e = std::f32::consts::FRAC_1_SQRT_2;
    let dirs = [
        (1.0, 0.0),
        (-1.0, 0.0),
        (0.0, 1.0),
        (0.0, -1.0),
        (e, e),
        (-e, e),
        (e, -e),
        (-e, -e),
    ];
    let step = l.spec.texel().x.min(l.spec.texel().y);
    let (lo, hi) = (l.spec.domain.min, l.spec.domain.max);
    (1..=SQUEEZE_TEXELS).find_map(|r| {
        dirs.iter().find_map(|&(x, z)| {
            let q = b + Vec3::new(x, 0.0, z) * (r as f32 * step);
            let inside = q.x > lo.x && q.x < hi.x && q.z > lo.z && q.z < hi.z;
            (inside && l.solid_at(q) == 0).then_some(q)
        })
    })
}

/// The reflection `r` of crossing `c` off a face of normal `n`, made free inside the closed
/// walls (`contact.wgsl`'s `freed`): r where free; else, off a top or a bottom, r moved
/// straight out through the surface at its column by at most a texel (a sloped face is drawn
/// in texel steps); else c moved out by the skin, or c. The flag: held at the crossing (the
/// particle does not go on).
fn freed(
    l: &Layers,
    s: &ContactSettings,
    p: &FluidParams,
    r: Vec3,
    n: Vec3,
    c: Vec3,
) -> (Vec3, bool) {
    let free = |q: Vec3| l.solid_at(clamp_to_walls(q, p)) == 0;
    if free(r) {
        return (r, false);
    }
    let kind = l.solid_at(r);
    if n.y != 0.0 && kind != 0 {
        let y = if kind == 1 {
            l.at(l.ground, l.texel_of(r)).height + s.skin
        } else {
            let m = l.moving_at(r);
            if n.y > 0.0 {
                m.top.height + s.skin
            } else {
                m.bottom.height - s.skin
            }
        };
        let q = Vec3::new(r.x, y, r.z);
        let t = l.spec.texel();
        if (y - r.y).abs() <= t.x.max(t.y) && free(q) {
            return (q, false);
        }
    }
    let out = c + s.skin * n;
    if free(out) { (out, true) } else { (c, true) }
}

/// CPU twin of `shaders/coupling/contact.wgsl` for one particle: returns the new (position,
/// velocity) and adds the body's impulse and angular impulse (N s, N m s) to
/// `impulses[owner - 1]`. The particle keeps `shares[owner - 1]` of the normal push an
/// immovable body would give ([`WaterShare`]; the ground's and fixed bodies' in full, as where
/// `shares` is empty) and the body gets what the water lost; the speed a held particle loses
/// along its path it loses in full, the body taking its share of it. A particle that met a
/// moving body also takes its share of the body's weight, s g dt (left out of the impulse).
pub fn contact_cpu(
    l: &Layers,
    s: &ContactSettings,
    p: &FluidParams,
    bodies: &[BodyGpu],
    shares: &[WaterShare],
    m: Moved,
    impulses: &mut [[f64; 6]],
) -> (Vec3, Vec3) {
    let (a, b, v0) = (m.prev, m.pos, m.vel);
    let kind_b = l.solid_at(b);
    if kind_b == 0 {
        return (b, v0);
    }
    let t = l.spec.texel();
    let big = t.x.max(t.y);
    let (mut n, cpt, owner, d);
    let mut held = false;
    if l.solid_at(a) == 0 {
        let seg = b - a;
        let steps = ((Vec3::new(seg.x, 0.0, seg.z).length() / t.x.min(t.y)).ceil() as u32 + 1)
            .clamp(1, s.max_steps);
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for k in 1..=steps {
            let tt = k as f32 / steps as f32;
            if l.solid_at(a + seg * tt) != 0 {
                t1 = tt;
                break;
            }
            t0 = tt;
        }
        for _ in 0..s.bisection {
            let m = 0.5 * (t0 + t1);
            if l.solid_at(a + seg * m) != 0 {
                t1 = m;
            } else {
                t0 = m;
            }
        }
        let c = a + seg * t0;
        let pin = a + seg * t1;
        let ti = l.texel_of(pin);
        let tc = l.texel_of(c);
        let side = Vec3::new((tc.0 - ti.0) as f32, 0.0, (tc.1 - ti.1) as f32);
        let tol = seg.length().min(big) + 1e-4;
        if l.solid_at(pin) == 1 {
            let g = l.at(l.ground, ti);
            n = g.normal;
            owner = g.owner;
            if tc != ti && g.height - l.at(l.ground, tc).height > big && c.y < g.height - tol {
                n = side.normalize();
            }
        } else {
            let m = l.moving_at(pin);
            let (top, bot) = (m.top, m.bottom);
            owner = top.owner;
            // Side faces of the body where it is now.
            let (mi, mc) = (l.texel_of(pin - m.offset), l.texel_of(c - m.offset));
            n = if c.y >= top.height - tol {
                top.normal
            } else if c.y <= bot.height + tol {
                bot.normal
            } else if mc != mi {
                Vec3::new((mc.0 - mi.0) as f32, 0.0, (mc.1 - mi.1) as f32).normalize()
            } else if top.height - c.y < c.y - bot.height {
                top.normal
            } else {
                bot.normal
            };
        }
        n = n.normalize();
        let r = b + (1.0 + s.restitution) * (c - b).dot(n) * n + s.skin * n;
        (d, held) = freed(l, s, p, r, n, c);
        cpt = c;
    } else {
        let tx = l.texel_of(b);
        if kind_b == 1 {
            let g = l.at(l.ground, tx);
            n = if g.normal.length_squared() > 0.0 {
                g.normal.normalize()
            } else {
                Vec3::Y
            };
            owner = g.owner;
            d = Vec3::new(b.x, g.height + s.skin, b.z);
        } else {
            let m = l.moving_at(b);
            let (top, bot) = (m.top, m.bottom);
            owner = top.owner;
            let down = Vec3::new(b.x, bot.height - s.skin, b.z);
            let down_free = down.y > l.spec.domain.min.y && l.solid_at(down) == 0;
            let top_exit = (
                top.normal.normalize(),
                Vec3::new(b.x, top.height + s.skin, b.z),
            );
            (n, d) = if top.height - b.y <= b.y - bot.height {
                top_exit
            } else if down_free {
                (bot.normal.normalize(), down)
            } else if let Some(q) = squeezed_out(l, b) {
                (Vec3::new(q.x - b.x, 0.0, q.z - b.z).normalize(), q)
            } else {
                top_exit
            };
        }
        cpt = d;
    }
    let (vb, com) = if owner != 0 {
        let body = &bodies[owner as usize - 1];
        (body.velocity_at(cpt), body.centre())
    } else {
        (Vec3::ZERO, cpt)
    };
    let share = match owner {
        0 => WaterShare::FULL,
        o => shares.get(o as usize - 1).copied().unwrap_or_default(),
    };
    let mut vr = v0 - vb;
    let vn = vr.dot(n);
    if vn < 0.0 {
        vr -= share.scale((1.0 + s.restitution) * vn * n);
    }
    let mut kept = Vec3::ZERO;
    if held {
        // Held at the crossing: no speed into the solid along the path it did not take.
        let u = (b - a).normalize();
        let dh = vr.dot(u).max(0.0) * u;
        vr -= dh;
        kept = (Vec3::ONE - Vec3::from_array(share.linear)) * dh;
    }
    let v1 = vb + vr;
    if owner != 0 {
        let j = -p.particle_mass() * (v1 - v0 + kept);
        let tq = (cpt - com).cross(j);
        let acc = &mut impulses[owner as usize - 1];
        for (k, x) in [j.x, j.y, j.z, tq.x, tq.y, tq.z].into_iter().enumerate() {
            acc[k] += (x * FIXED_SCALE).round() as f64 / FIXED_SCALE as f64;
        }
    }
    let carry = match owner {
        0 => Vec3::ZERO,
        o => share.scale(Vec3::from_slice(&bodies[o as usize - 1].gravity[..3])) * m.dt,
    };
    inside_walls(d, v1 + carry, p)
}

/// A contact result kept inside the closed walls: the position clamped to them and the
/// velocity into a wall it was clamped at dropped (the walls' own rule, which the contact pass
/// runs after; the body's impulse is what the body did, before this).
pub fn inside_walls(d: Vec3, v: Vec3, p: &FluidParams) -> (Vec3, Vec3) {
    let c = clamp_to_walls(d, p);
    let mut w = v;
    for a in 0..3 {
        if c[a] > d[a] {
            w[a] = w[a].max(0.0);
        } else if c[a] < d[a] {
            w[a] = w[a].min(0.0);
        }
    }
    (c, w)
}
