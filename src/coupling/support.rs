//! Fixed colliders as a virtual fluid (`shaders/coupling/ground_support.wgsl`) and its CPU
//! twin.
//!
//! The closed domain walls already count the fluid they hide ([`crate::sph::walls`]); this
//! does the same for the heightmap's ground layer (terrain, fixed boxes, ramps), so water rests
//! on them as on the domain floor instead of clumping onto them. The ground under a particle
//! is taken as the plane through the texel's height with the texel's unit normal n, at
//! distance d = gap |n_y| (steeper texels than [`MIN_NY`] and ground lying on a closed domain
//! floor are left to the contact pass and the walls). With Phi and -dPhi/dd from
//! [`crate::sph::walls`]:
//! - density: rho += rho0 prod_walls (1 - Phi_w) Phi(d) (kg/m^3);
//! - force: a += (p rho0 / rho^2) (-dPhi/dd) n (m/s^2);
//! - under PBF, instead of the force, the density constraint's gradient
//!   d C / d x = prod_walls (1 - Phi_w) dPhi/dd n (1/m), so that lambda and the correction
//!   push particles off the ground as off a wall.
//!
//! Moving bodies get no such term: it turns the SPH density's small systematic errors
//! (~0.1 %) into pressures of k rho0 x 0.1 %, several hundred Pa, which is the whole buoyancy
//! of a light body; measured, a 500 kg/m^3 box floated at half its Archimedes draft and a
//! 2000 kg/m^3 plate stalled above the floor. Bodies meet the water through the contact pass,
//! with particles kept a particle radius away from them ([`super::contact::ContactSettings`]).

use crate::fluid::GpuFluid;
use crate::fluid::frame::Frame;
use crate::gpu::ComputeKernel;
use crate::heightmap::{HeightmapRaster, Layers, NO_SURFACE};
use crate::params::{FluidParams, Solver};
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

/// Gradient d C / d x the ground near `x` adds to a particle's PBF constraint terms (1/m).
pub fn support_gradient(l: &Layers, p: &FluidParams, x: Vec3) -> Vec3 {
    match ground_plane(l, p, x) {
        Some((n, d)) => {
            let walls_inside = 1.0 - wall_density(x, p) / p.rest_density;
            -walls_inside * density_fraction_slope(d, p.h) * n
        }
        None => Vec3::ZERO,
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

/// The GPU kernels, over the fluid's read-write group and the heightmap's group.
pub struct SupportPass {
    density: ComputeKernel,
    forces: ComputeKernel,
    constraint: ComputeKernel,
}

impl SupportPass {
    /// Builds the kernels for `fluid` and `raster`'s layers.
    pub fn new(fluid: &GpuFluid, raster: &HeightmapRaster) -> Self {
        let gpu = fluid.gpu();
        let m = super::shader(
            gpu,
            "ground_support",
            include_str!("../../shaders/coupling/ground_support.wgsl"),
        );
        let groups = [Some(fluid.groups().access_layout()), Some(raster.layout())];
        Self {
            density: ComputeKernel::with_groups(gpu, &m, "ground_density", &groups),
            forces: ComputeKernel::with_groups(gpu, &m, "ground_forces", &groups),
            constraint: ComputeKernel::with_groups(gpu, &m, "ground_constraint", &groups),
        }
    }

    /// Stage, after the density: the fixed solids' share of each particle's density; under
    /// PBF also of its constraint gradient.
    pub fn add_solid_density(&self, frame: &mut Frame, fluid: &GpuFluid, raster: &HeightmapRaster) {
        match fluid.params().solver {
            Solver::Wcsph => Self::run(&self.density, "ground_density", frame, fluid, raster),
            Solver::Pbf(_) => {
                Self::run(&self.constraint, "ground_constraint", frame, fluid, raster)
            }
        }
    }

    /// Stage, after the forces: the fixed solids' pressure force.
    pub fn add_solid_forces(&self, frame: &mut Frame, fluid: &GpuFluid, raster: &HeightmapRaster) {
        Self::run(&self.forces, "ground_forces", frame, fluid, raster);
    }

    fn run(
        k: &ComputeKernel,
        name: &'static str,
        frame: &mut Frame,
        fluid: &GpuFluid,
        raster: &HeightmapRaster,
    ) {
        frame.recorder().stage(name, |p| {
            k.dispatch_groups(
                p,
                &[Some(fluid.access_group()), Some(raster.group())],
                fluid.dispatch_bound(),
            )
        });
    }
}
