//! The contact pass (`shaders/contact.wgsl`) and its CPU twin.

use super::heightmap::{HeightmapRaster, HeightmapSpec, Texel};
use super::support::SupportPass;
use crate::error::{CascataError, Result};
use crate::fluid::{GpuFluid, SubstepHook};
use crate::gpu::{Binding, ComputeKernel, GpuArray, shader_module};
use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use std::sync::atomic::{AtomicBool, Ordering};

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
    /// Distance particle centres keep from a moving body's top and bottom (m); `None`: half
    /// the fluid's spacing, the radius of the water a particle stands for. Without it water
    /// touches a body with no gap, so a floating body sinks about s/2 deeper than Archimedes.
    pub radius: Option<f32>,
}

impl Default for ContactSettings {
    fn default() -> Self {
        Self {
            restitution: 0.0,
            skin: 1e-4,
            bisection: 12,
            max_steps: 64,
            radius: None,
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

/// Fixed-point units per N s (and N m s) of the impulse sums: 2^20, so one contact carries
/// up to 2^31 / 2^20 = 2048 N s and a frame's sum up to 2^63 / 2^20, about 8.8e12 N s.
pub const FIXED_SCALE: f32 = (1u32 << 20) as f32;

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct ContactUniform {
    min_xz: [f32; 2],
    texel: [f32; 2],
    res: [u32; 2],
    restitution: f32,
    skin: f32,
    mass: f32,
    scale: f32,
    bisect: u32,
    max_steps: u32,
    radius: f32,
    _pad: [f32; 3],
}

/// Per body (id = owner - 1): velocities and centre of mass, world frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default, PartialEq)]
pub struct BodyGpu {
    /// Linear velocity (m/s), w unused.
    pub linvel: [f32; 4],
    /// Angular velocity (rad/s), w unused.
    pub angvel: [f32; 4],
    /// Centre of mass (m), w unused.
    pub com: [f32; 4],
    /// Inverse mass per axis (1/kg); 0 for fixed and kinematic bodies.
    pub inv_mass: [f32; 4],
    /// World inverse inertia (1/(kg m^2)): m11 m12 m13 m22.
    pub inv_inertia_a: [f32; 4],
    /// m23 m33 (then unused).
    pub inv_inertia_b: [f32; 4],
    /// Acceleration besides the water's (m/s^2): gravity times the body's gravity scale for
    /// dynamic bodies, 0 otherwise; w unused.
    pub gravity: [f32; 4],
    /// Displacement since the frame's heightmap (m), advanced on the GPU every substep; upload
    /// 0. w unused.
    pub offset: [f32; 4],
}

impl BodyGpu {
    /// CPU twin of `body_update.wgsl` over a substep `dt` (s): v += J / m + g dt,
    /// offset += v dt, w += I^-1 T for an impulse `j` (N s) and angular impulse `t` (N m s).
    pub fn apply(&mut self, j: Vec3, t: Vec3, dt: f32) {
        let (a, b) = (self.inv_inertia_a, self.inv_inertia_b);
        let w = Vec3::new(
            a[0] * t.x + a[1] * t.y + a[2] * t.z,
            a[1] * t.x + a[3] * t.y + b[0] * t.z,
            a[2] * t.x + b[0] * t.y + b[1] * t.z,
        );
        for k in 0..3 {
            self.linvel[k] += j[k] * self.inv_mass[k] + self.gravity[k] * dt;
            self.angvel[k] += w[k];
            self.offset[k] += self.linvel[k] * dt;
        }
    }

    /// Velocity of the body at world point `p` (m/s).
    pub fn velocity_at(&self, p: Vec3) -> Vec3 {
        Vec3::from_slice(&self.linvel[..3])
            + Vec3::from_slice(&self.angvel[..3]).cross(p - Vec3::from_slice(&self.com[..3]))
    }
}

/// The GPU contact pass; also the fluid's [`SubstepHook`].
pub struct ContactPass {
    kernel: ComputeKernel,
    groups: [wgpu::BindGroup; 2],
    support: SupportPass,
    /// Whether the ground layer holds any collider (else the support passes are skipped).
    ground: AtomicBool,
    radius: f32,
    update: ComputeKernel,
    update_group: wgpu::BindGroup,
    /// The impulse sums as of the last body update (12 u32 per body).
    pub seen: GpuArray<u32>,
    /// Body velocities, [`BodyGpu`] per id.
    pub bodies: GpuArray<BodyGpu>,
    /// Impulse sums: 12 u32 per body (6 components, 64-bit lo/hi each).
    pub accum: GpuArray<u32>,
    _uniform: GpuArray<ContactUniform>,
}

impl ContactPass {
    /// Builds the pass over `fluid`'s particles and `raster`'s layers for up to
    /// `max_bodies` bodies.
    pub fn new(
        fluid: &GpuFluid,
        raster: &HeightmapRaster,
        s: &ContactSettings,
        max_bodies: u32,
    ) -> Result<Self> {
        s.validate()?;
        let gpu = fluid.gpu();
        let spec = raster.spec();
        let u = ContactUniform {
            min_xz: [spec.domain.min.x, spec.domain.min.z],
            texel: spec.texel().into(),
            res: spec.resolution,
            restitution: s.restitution,
            skin: s.skin,
            mass: fluid.params().particle_mass(),
            scale: FIXED_SCALE,
            bisect: s.bisection,
            max_steps: s.max_steps,
            radius: s.radius.unwrap_or(0.5 * fluid.params().spacing),
            _pad: [0.0; 3],
        };
        let uniform =
            GpuArray::from_slice(gpu, "contact params", &[u], wgpu::BufferUsages::UNIFORM);
        let none = wgpu::BufferUsages::empty();
        let bodies = GpuArray::new(gpu, "contact bodies", max_bodies.max(1) as u64, none);
        let accum = GpuArray::new(gpu, "contact impulses", max_bodies.max(1) as u64 * 12, none);
        use Binding::*;
        let m = shader_module(
            gpu,
            "contact",
            concat!(
                include_str!("../../shaders/coupling_common.wgsl"),
                include_str!("../../shaders/heightmap_sample.wgsl"),
                include_str!("../../shaders/contact.wgsl")
            ),
        );
        let kernel = ComputeKernel::new(
            gpu,
            &m,
            "contact_pass",
            &[
                Uniform,
                Uniform,
                ReadOnly,
                ReadWrite,
                ReadWrite,
                ReadOnly,
                ReadOnly,
                ReadWrite,
                FloatTexture,
                FloatTexture,
                FloatTexture,
                UintTexture,
                UintTexture,
            ],
        );
        let views: Vec<wgpu::TextureView> = [
            &raster.surface[0],
            &raster.surface[1],
            &raster.surface[2],
            &raster.owner[0],
            &raster.owner[1],
        ]
        .iter()
        .map(|t| t.create_view(&Default::default()))
        .collect();
        let m = shader_module(
            gpu,
            "body_update",
            concat!(
                include_str!("../../shaders/coupling_common.wgsl"),
                include_str!("../../shaders/body_update.wgsl")
            ),
        );
        let update = ComputeKernel::new(
            gpu,
            &m,
            "body_update",
            &[Uniform, ReadWrite, ReadOnly, ReadWrite, ReadWrite],
        );
        let seen = GpuArray::new(
            gpu,
            "contact impulses seen",
            max_bodies.max(1) as u64 * 12,
            none,
        );
        let b = fluid.buffers();
        let update_group = update.bind(
            gpu,
            &[
                &uniform.buffer,
                &bodies.buffer,
                &accum.buffer,
                &seen.buffer,
                &b.state.buffer,
            ],
        );
        let groups = [0, 1].map(|c| {
            let mut r = vec![
                b.params.buffer.as_entire_binding(),
                uniform.buffer.as_entire_binding(),
                b.cells.buffer.as_entire_binding(),
                b.pos[c].buffer.as_entire_binding(),
                b.vel[c].buffer.as_entire_binding(),
                b.prev.buffer.as_entire_binding(),
                bodies.buffer.as_entire_binding(),
                accum.buffer.as_entire_binding(),
            ];
            r.extend(views.iter().map(wgpu::BindingResource::TextureView));
            kernel.bind_resources(gpu, r)
        });
        let mut shared = vec![
            uniform.buffer.as_entire_binding(),
            bodies.buffer.as_entire_binding(),
            accum.buffer.as_entire_binding(),
        ];
        shared.extend(views.iter().map(wgpu::BindingResource::TextureView));
        let support = SupportPass::new(gpu, b, &shared);
        drop(shared);
        Ok(Self {
            kernel,
            groups,
            support,
            ground: AtomicBool::new(true),
            radius: u.radius,
            update,
            update_group,
            seen,
            bodies,
            accum,
            _uniform: uniform,
        })
    }

    /// Tells the pass whether the heightmap's ground layer holds any collider this frame; the
    /// ground support passes are skipped when it holds none (they would add nothing).
    pub fn set_ground(&self, any: bool) {
        self.ground.store(any, Ordering::Relaxed);
    }

    /// The particle radius kept off moving bodies (m).
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// Bodies the buffers hold.
    pub fn max_bodies(&self) -> u32 {
        self.bodies.len() as u32
    }
}

impl SubstepHook for ContactPass {
    fn encode_density(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32) {
        if self.ground.load(Ordering::Relaxed) {
            self.support.encode_density(pass, cur, upper);
        }
    }
    fn encode_forces(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32) {
        if self.ground.load(Ordering::Relaxed) {
            self.support.encode_forces(pass, cur, upper);
        }
    }
    fn encode_contact(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32) {
        self.kernel.dispatch(pass, &self.groups[cur], upper);
        self.update
            .dispatch(pass, &self.update_group, self.max_bodies());
    }
}

/// The heightmap layers as the CPU twin reads them.
pub struct Layers<'a> {
    pub spec: &'a HeightmapSpec,
    pub ground: &'a [Texel],
    pub top: &'a [Texel],
    pub bottom: &'a [Texel],
    /// The bodies as the passes see them (their `offset` moves their layers); may be empty
    /// when every offset is zero.
    pub bodies: &'a [BodyGpu],
    /// The contact pass's particle radius ([`ContactPass::radius`]): moving bodies' tops and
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
    pub(crate) fn texel_of(&self, p: Vec3) -> (i32, i32) {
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
    pub(crate) fn at<'b>(&self, l: &'b [Texel], t: (i32, i32)) -> &'b Texel {
        &l[(t.1 as u32 * self.spec.resolution[0] + t.0 as u32) as usize]
    }
    /// The moving layers at `p` now: read at p - offset and raised by offset.y, offset being the
    /// displacement of the body found at `p` since the heightmap was drawn, top and bottom moved
    /// out by the particle radius (as `heightmap_sample.wgsl`). `top.owner` 0: no body.
    pub fn moving_at(&self, p: Vec3) -> Moving {
        let first = self.at(self.top, self.texel_of(p)).owner;
        let off = match self.bodies.get((first as usize).wrapping_sub(1)) {
            Some(b) if first != 0 => Vec3::from_slice(&b.offset[..3]),
            _ => Vec3::ZERO,
        };
        let t = self.texel_of(p - off);
        let (mut top, mut bottom) = (*self.at(self.top, t), *self.at(self.bottom, t));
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
    /// 0 free, 1 below the ground, 2 inside a moving body.
    pub fn solid_at(&self, p: Vec3) -> u32 {
        if p.y < self.at(self.ground, self.texel_of(p)).height {
            return 1;
        }
        let m = self.moving_at(p);
        if m.top.owner != 0 && p.y <= m.top.height && p.y >= m.bottom.height {
            return 2;
        }
        0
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
}

/// CPU twin of `contact.wgsl` for one particle: returns the new (position, velocity) and adds
/// the body's impulse and angular impulse (N s, N m s) to `impulses[owner - 1]`.
pub fn contact_cpu(
    l: &Layers,
    s: &ContactSettings,
    mass: f32,
    bodies: &[BodyGpu],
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
        let tol = seg.length() + 1e-4;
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
        let mut dd = b + (1.0 + s.restitution) * (c - b).dot(n) * n + s.skin * n;
        if l.solid_at(dd) != 0 {
            dd = c + s.skin * n;
        }
        d = dd;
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
            if top.height - b.y <= b.y - bot.height {
                n = top.normal.normalize();
                d = Vec3::new(b.x, top.height + s.skin, b.z);
            } else {
                n = bot.normal.normalize();
                d = Vec3::new(b.x, bot.height - s.skin, b.z);
            }
        }
        cpt = d;
    }
    let (vb, com) = if owner != 0 {
        let body = &bodies[owner as usize - 1];
        (body.velocity_at(cpt), Vec3::from_slice(&body.com[..3]))
    } else {
        (Vec3::ZERO, cpt)
    };
    let mut vr = v0 - vb;
    let vn = vr.dot(n);
    if vn < 0.0 {
        vr -= (1.0 + s.restitution) * vn * n;
    }
    let v1 = vb + vr;
    if owner != 0 {
        let j = -mass * (v1 - v0);
        let tq = (cpt - com).cross(j);
        let acc = &mut impulses[owner as usize - 1];
        for (k, x) in [j.x, j.y, j.z, tq.x, tq.y, tq.z].into_iter().enumerate() {
            acc[k] += (x * FIXED_SCALE).round() as f64 / FIXED_SCALE as f64;
        }
    }
    (d, v1)
}

/// Decodes the GPU impulse sums (12 u32 per body) into (impulse, angular impulse) per body.
pub fn decode_impulses(words: &[u32]) -> Vec<[f64; 6]> {
    words
        .chunks_exact(12)
        .map(|w| {
            let mut out = [0.0; 6];
            for (k, o) in out.iter_mut().enumerate() {
                let v = ((w[2 * k + 1] as u64) << 32 | w[2 * k] as u64) as i64;
                *o = v as f64 / FIXED_SCALE as f64;
            }
            out
        })
        .collect()
}
