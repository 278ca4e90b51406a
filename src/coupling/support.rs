//! Fixed colliders as a virtual fluid (`shaders/ground_support.wgsl`) and its CPU twin.
//!
//! The closed domain walls already count the fluid they hide ([`crate::sph::walls`]); this
//! does the same for the heightmap's ground layer (terrain, fixed boxes, ramps), so water rests
//! on them as on the domain floor instead of clumping onto them. The ground under a particle
//! is taken as the plane through the texel's height with the texel's unit normal n, at
//! distance d = gap |n_y| (steeper texels than [`MIN_NY`] and ground lying on a closed domain
//! floor are left to the contact pass and the walls). With Phi and -dPhi/dd from
//! [`crate::sph::walls`]:
//! - density: rho += rho0 prod_walls (1 - Phi_w) Phi(d) (kg/m^3);
//! - force: a += (p rho0 / rho^2) (-dPhi/dd) n (m/s^2).
//!
//! Moving bodies get no such term: it turns the SPH density's small systematic errors
//! (~0.1 %) into pressures of k rho0 x 0.1 %, several hundred Pa, which is the whole buoyancy
//! of a light body; measured, a 500 kg/m^3 box floated at half its Archimedes draft and a
//! 2000 kg/m^3 plate stalled above the floor. Bodies meet the water through the contact pass,
//! with particles kept a particle radius away from them ([`super::contact::ContactSettings`]).

use super::contact::Layers;
use super::heightmap::NO_SURFACE;
use crate::fluid::buffers::FluidBuffers;
use crate::gpu::{Binding, ComputeKernel, Gpu};
use crate::params::FluidParams;
use crate::sph::muller2003::pressure;
use crate::sph::walls::{density_fraction, density_fraction_slope, wall_density};
use glam::Vec3;

/// Texels whose normal has |n_y| below this (steeper than about 72 degrees) get no term.
pub const MIN_NY: f32 = 0.3;

/// The ground plane below `x` as the GPU pass sees it: (unit normal into the water,
/// distance in m), `None` when no ground counts or it is h or farther.
pub fn ground_plane(l: &Layers, p: &FluidParams, x: Vec3) -> Option<(Vec3, f32)> {
    let g = l.at(l.ground, l.texel_of(x));
    let floor_closed = p.open.mask() & 4 == 0;
    if g.height < 0.1 * NO_SURFACE
        || x.y < g.height
        || (floor_closed && g.height <= p.domain.min.y + 1e-3 * p.h)
    {
        return None;
    }
    let len = g.normal.length();
    if len == 0.0 || g.normal.y.abs() < MIN_NY * len {
        return None;
    }
    let n = g.normal / len;
    let d = (x.y - g.height) * n.y.abs();
    (d < p.h).then_some((n, d))
}

/// Density the ground near `x` adds to the density pass's value (kg/m^3).
pub fn support_density(l: &Layers, p: &FluidParams, x: Vec3) -> f32 {
    match ground_plane(l, p, x) {
        Some((_, d)) => {
            let walls_inside = 1.0 - wall_density(x, p) / p.rest_density;
            p.rest_density * walls_inside * density_fraction(d, p.h)
        }
        None => 0.0,
    }
}

/// Acceleration the ground near `x` adds for a particle of density `rho` (m/s^2).
pub fn support_acceleration(l: &Layers, p: &FluidParams, x: Vec3, rho: f32) -> Vec3 {
    match ground_plane(l, p, x) {
        Some((n, d)) => {
            pressure(rho, p) * p.rest_density / (rho * rho) * density_fraction_slope(d, p.h) * n
        }
        None => Vec3::ZERO,
    }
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
            "ground_support",
            concat!(
                include_str!("../../shaders/coupling_common.wgsl"),
                include_str!("../../shaders/heightmap_sample.wgsl"),
                include_str!("../../shaders/ground_support.wgsl")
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
        let density = ComputeKernel::new(gpu, &m, "ground_density", &layout);
        let forces = ComputeKernel::new(gpu, &m, "ground_forces", &layout);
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
