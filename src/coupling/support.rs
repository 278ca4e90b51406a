//! The solids as a virtual fluid (`shaders/body_support.wgsl`) and its CPU twin.
//!
//! The closed domain walls already count the fluid they hide ([`crate::sph::walls`]); this
//! does the same for what the heightmap holds. Per particle, the heightmap column under it gives
//! at most two surfaces: the ground below, and a moving body's top below or bottom above. Each
//! is taken as the plane through the texel's height with the texel's unit normal n, at
//! distance d = gap |n_y| (steeper texels than [`MIN_NY`] and ground lying on a closed domain
//! floor are left to the contact pass and the walls). With Phi and -dPhi/dd from
//! [`crate::sph::walls`]:
//! - density: rho += rho0 prod_walls (1 - Phi_w) (1 - prod_surfaces (1 - Phi(d))) (kg/m^3);
//! - force: a += (p rho0 / rho^2) (-dPhi/dd) n per surface (m/s^2), and the body owning the
//!   surface receives -m a dt (N s) at the surface point x - d n.
//!
//! This is what makes a body float on the water's pressure (buoyancy) rather than on particle
//! reflections. Side faces of bodies get no such term (the contact pass handles them).

use super::contact::{BodyGpu, FIXED_SCALE, Layers};
use super::heightmap::NO_SURFACE;
use crate::fluid::buffers::FluidBuffers;
use crate::gpu::{Binding, ComputeKernel, Gpu};
use crate::params::FluidParams;
use crate::sph::muller2003::pressure;
use crate::sph::walls::{density_fraction, density_fraction_slope, wall_density};
use glam::Vec3;

/// Texels whose normal has |n_y| below this (steeper than about 72 degrees) get no term.
pub const MIN_NY: f32 = 0.3;

/// A supporting surface near a particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// Unit normal pointing into the water.
    pub n: Vec3,
    /// Distance from the particle to the surface plane (m).
    pub d: f32,
    /// Owner id (body table id + 1); 0 for the ground, which receives no reaction.
    pub owner: u32,
}

fn plane(gap: f32, n: Vec3, owner: u32) -> Option<Surface> {
    let l = n.length();
    (l > 0.0 && n.y.abs() >= MIN_NY * l).then(|| {
        let n = n / l;
        Surface {
            n,
            d: gap * n.y.abs(),
            owner,
        }
    })
}

/// The ground below `x` and the moving body's top below or bottom above `x` (none inside a
/// body), as the GPU pass sees them.
pub fn surfaces(l: &Layers, p: &FluidParams, x: Vec3) -> [Option<Surface>; 2] {
    let t = l.texel_of(x);
    let g = l.at(l.ground, t);
    let floor_closed = p.open.mask() & 4 == 0;
    let ground = if g.height < 0.1 * NO_SURFACE
        || x.y < g.height
        || (floor_closed && g.height <= p.domain.min.y + 1e-3 * p.h)
    {
        None
    } else {
        plane(x.y - g.height, g.normal, 0)
    };
    let m = l.moving_at(x);
    let (top, bot) = (m.top, m.bottom);
    let body = if top.owner == 0 {
        None
    } else if x.y > top.height {
        plane(x.y - top.height, top.normal, top.owner)
    } else if x.y < bot.height {
        plane(bot.height - x.y, bot.normal, top.owner)
    } else {
        None
    };
    [ground, body].map(|s| s.filter(|s| s.d < p.h))
}

/// Density the surfaces near `x` add to the density pass's value (kg/m^3).
pub fn support_density(l: &Layers, p: &FluidParams, x: Vec3) -> f32 {
    let s = surfaces(l, p, x);
    if s.iter().all(Option::is_none) {
        return 0.0;
    }
    let inside: f32 = s
        .iter()
        .flatten()
        .map(|s| 1.0 - density_fraction(s.d, p.h))
        .product();
    let walls_inside = 1.0 - wall_density(x, p) / p.rest_density;
    p.rest_density * walls_inside * (1.0 - inside)
}

/// Acceleration the surfaces near `x` add for a particle of density `rho` (m/s^2); adds the
/// reaction over a substep `dt` to `impulses[owner - 1]` (impulse, angular impulse about the
/// body's centre of mass) as the GPU's fixed-point sums round it.
pub fn support_acceleration(
    l: &Layers,
    p: &FluidParams,
    x: Vec3,
    rho: f32,
    dt: f32,
    bodies: &[BodyGpu],
    impulses: &mut [[f64; 6]],
) -> Vec3 {
    let scale = pressure(rho, p) * p.rest_density / (rho * rho);
    let mut acc = Vec3::ZERO;
    for s in surfaces(l, p, x).into_iter().flatten() {
        let a = scale * density_fraction_slope(s.d, p.h) * s.n;
        acc += a;
        if s.owner != 0 {
            let j = -p.particle_mass() * dt * a;
            let com = Vec3::from_slice(&bodies[s.owner as usize - 1].com[..3]);
            let tq = (x - s.d * s.n - com).cross(j);
            let sum = &mut impulses[s.owner as usize - 1];
            for (k, v) in [j.x, j.y, j.z, tq.x, tq.y, tq.z].into_iter().enumerate() {
                sum[k] += (v * FIXED_SCALE).round() as f64 / FIXED_SCALE as f64;
            }
        }
    }
    acc
}

/// The two GPU kernels, bound to the fluid's buffers (both particle arrays).
pub(crate) struct SupportPass {
    density: ComputeKernel,
    forces: ComputeKernel,
    density_groups: [wgpu::BindGroup; 2],
    forces_groups: [wgpu::BindGroup; 2],
}

impl SupportPass {
    /// `shared` are the contact pass's bindings 1 and 6..=12 (contact uniform, bodies, sums,
    /// the five layer views), in that order.
    pub(crate) fn new(gpu: &Gpu, b: &FluidBuffers, shared: &[wgpu::BindingResource<'_>]) -> Self {
        use Binding::*;
        let m = crate::gpu::shader_module(
            gpu,
            "body_support",
            concat!(
                include_str!("../../shaders/coupling_common.wgsl"),
                include_str!("../../shaders/heightmap_sample.wgsl"),
                include_str!("../../shaders/body_support.wgsl")
            ),
        );
        let layout = [
            Uniform,
            Uniform,
            ReadOnly,
            ReadOnly,
            ReadWrite,
            ReadWrite,
            ReadOnly,
            ReadWrite,
            FloatTexture,
            FloatTexture,
            FloatTexture,
            UintTexture,
            UintTexture,
            ReadWrite,
        ];
        let density = ComputeKernel::new(gpu, &m, "body_density", &layout);
        let forces = ComputeKernel::new(gpu, &m, "body_forces", &layout);
        let entries = |c: usize| {
            let mut r = vec![
                b.params.buffer.as_entire_binding(),
                shared[0].clone(),
                b.cells.buffer.as_entire_binding(),
                b.pos[c].buffer.as_entire_binding(),
                b.density.buffer.as_entire_binding(),
                b.accel.buffer.as_entire_binding(),
            ];
            r.extend(shared[1..].iter().cloned());
            r.push(b.state.buffer.as_entire_binding());
            r
        };
        let density_groups = [0, 1].map(|c| density.bind_resources(gpu, entries(c)));
        let forces_groups = [0, 1].map(|c| forces.bind_resources(gpu, entries(c)));
        Self {
            density,
            forces,
            density_groups,
            forces_groups,
        }
    }

    pub(crate) fn encode_density(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, n: u32) {
        self.density.dispatch(pass, &self.density_groups[cur], n);
    }

    pub(crate) fn encode_forces(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, n: u32) {
        self.forces.dispatch(pass, &self.forces_groups[cur], n);
    }
}
