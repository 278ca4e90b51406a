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
//! Moving bodies get the same terms under PBF only ([`body_terms`],
//! `shaders/coupling/body_support.wgsl`): their faces count as virtual fluid in the density
//! constraint, and the part of the position correction a body causes returns to it as an
//! impulse, J = -m dx_b / dt, so the water's pressure reaches a body every iteration as it
//! reaches a wall. A constraint turns a small bias of the virtual fluid into a small shift of
//! the particles, not into a force. Under WCSPH it would: p = k (rho - rho0) turns the SPH
//! density's small systematic errors (~0.1 %) into pressures of several hundred Pa, the whole
//! buoyancy of a light body (measured: a 500 kg/m^3 box floated at half its Archimedes draft
//! and a 2000 kg/m^3 plate stalled above the floor), so under WCSPH bodies meet the water
//! through the contact pass alone, with particles kept a particle radius away from them
//! ([`super::contact::ContactSettings`]).

use super::gpu_bodies::{BodyBuffers, WaterShare};
use crate::fluid::GpuFluid;
use crate::fluid::frame::Frame;
use crate::gpu::ComputeKernel;
use crate::heightmap::{HeightmapRaster, Layers, Moving, NO_SURFACE};
use crate::params::{FluidParams, Solver};
use crate::sph::muller2003::pressure;
use crate::sph::pbf2013::{self, ConstraintTerms};
use crate::sph::walls::{
    boundary_fraction, boundary_slope, density_fraction, density_fraction_slope, wall_density,
};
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
            p.rest_density * walls_inside * boundary_fraction(d, p)
        }
        None => 0.0,
    }
}

/// Gradient d C / d x the ground near `x` adds to a particle's PBF constraint terms (1/m).
pub fn support_gradient(l: &Layers, p: &FluidParams, x: Vec3) -> Vec3 {
    match ground_plane(l, p, x) {
        Some((n, d)) => {
            let walls_inside = 1.0 - wall_density(x, p) / p.rest_density;
            -walls_inside * boundary_slope(d, p) * n
        }
        None => Vec3::ZERO,
    }
}

/// Acceleration the ground near `x` adds for a particle of density `rho` (m/s^2).
pub fn support_acceleration(l: &Layers, p: &FluidParams, x: Vec3, rho: f32) -> Vec3 {
    match ground_plane(l, p, x) {
        Some((n, d)) => pressure(rho, p) * p.rest_density / (rho * rho) * boundary_slope(d, p) * n,
        None => Vec3::ZERO,
    }
}

/// What the moving bodies add to one particle's PBF constraint (`body_support.wgsl`).
#[derive(Debug, Clone, PartialEq)]
pub struct BodyTerms {
    /// The particle's constraint terms with the bodies' density and gradient added.
    pub terms: ConstraintTerms,
    /// Per body touched: (owner = body id + 1, impulse on it in N s, angular impulse about
    /// its centre of mass in N m s).
    pub impulses: Vec<(u32, Vec3, Vec3)>,
    /// How far the particle's substep start x_prev moves (m): per body touched,
    /// (1 - s) dx_b - s g dt^2 / iterations, so that the water keeps its share s of the push
    /// and takes s g dt of the body's weight.
    pub prev_shift: Vec3,
}

/// The share of `q` and the eight points h/2 from it (along x, z and the diagonals) whose
/// texels in slot `k` hold body `owner` (`footprint_cover` in `body_support.wgsl`): the plane of a body's face
/// counts near the rim of its footprint only by this much.
pub fn footprint_cover(l: &Layers, p: &FluidParams, q: Vec3, k: usize, owner: u32) -> f32 {
    let n = l.ground.len();
    let tops = &l.top[k * n..][..n];
    let r = 0.5 * p.h;
    let e = r * std::f32::consts::FRAC_1_SQRT_2;
    let around = [
        Vec3::ZERO,
        Vec3::new(r, 0.0, 0.0),
        Vec3::new(-r, 0.0, 0.0),
        Vec3::new(0.0, 0.0, r),
        Vec3::new(0.0, 0.0, -r),
        Vec3::new(e, 0.0, e),
        Vec3::new(-e, 0.0, e),
        Vec3::new(e, 0.0, -e),
        Vec3::new(-e, 0.0, -e),
    ];
    let hits = around
        .iter()
        .filter(|&&o| l.at(tops, l.texel_of(q + o)).owner == owner)
        .count();
    hits as f32 / around.len() as f32
}

/// The face of a body's layers `m` (from [`Layers::moving_in`]) that `x` sees as a virtual
/// fluid (`body_face` in `shaders/coupling/prelude.wgsl`): above its top or below its bottom
/// in `x`'s column, its unit normal into the water not steeper than [`MIN_NY`], at distance
/// d = gap |n_y| < h from the face (the contact pass's radius is not part of the body).
/// Returns (n, d), or `None` when no face counts.
pub fn body_face(l: &Layers, p: &FluidParams, x: Vec3, m: &Moving) -> Option<(Vec3, f32)> {
    if m.top.owner == 0 {
        return None;
    }
    let (top, bottom) = (m.top.height - l.radius, m.bottom.height + l.radius);
    let (normal, gap) = if x.y >= top {
        (m.top.normal, x.y - top)
    } else if x.y <= bottom {
        (m.bottom.normal, bottom - x.y)
    } else {
        return None;
    };
    let len = normal.length();
    if len == 0.0 || normal.y.abs() < MIN_NY * len {
        return None;
    }
    let n = normal / len;
    let d = gap * n.y.abs();
    (d < p.h).then_some((n, d))
}

/// CPU twin of `body_constraint`: the moving bodies' faces within h of `x` (above a top or
/// below a bottom, in `x`'s column, slot by slot) as virtual fluid begun
/// [`FluidParams::body_shift`] behind the face, weighted by their [`footprint_cover`],
/// added to the particle's `terms` (density and ground already in); each body's impulse
/// J = -m dx_b / dt, dx_b = omega lambda grad_b, at the face point, lambda from the completed
/// terms; and the shift of the particle's x_prev that leaves the water its share s of the push
/// (`shares[owner - 1]`, [`WaterShare`]; FULL where missing) and s g dt of the body's weight.
/// `mass` is the particle mass (kg), `dt` the substep (s).
pub fn body_terms(
    l: &Layers,
    p: &FluidParams,
    shares: &[WaterShare],
    (mass, dt): (f32, f32),
    x: Vec3,
    terms: ConstraintTerms,
) -> BodyTerms {
    let Solver::Pbf(s) = &p.solver else {
        return BodyTerms {
            terms,
            impulses: Vec::new(),
            prev_shift: Vec3::ZERO,
        };
    };
    let shift = p.body_shift();
    let mut share = 1.0 - wall_density(x, p) / p.rest_density;
    if let Some((_, d)) = ground_plane(l, p, x) {
        share *= 1.0 - boundary_fraction(d, p);
    }
    let mut t = terms;
    let mut near = Vec::new();
    let slots = l.top.len() / l.ground.len().max(1);
    for k in 0..slots {
        let m = l.moving_in(x, k);
        let Some((n, d)) = body_face(l, p, x, &m) else {
            continue;
        };
        let cover = footprint_cover(l, p, x - m.offset, k, m.top.owner);
        let phi = cover * density_fraction(d + shift, p.h);
        let gb = -share * cover * density_fraction_slope(d + shift, p.h) * n;
        t.rho += p.rest_density * share * phi;
        t.grad += gb;
        share *= 1.0 - phi;
        near.push((m.top.owner, gb, x - d * n));
    }
    let lambda = t.lambda(p.rest_density, pbf2013::epsilon(p, s));
    let mut impulses = Vec::new();
    let mut prev_shift = Vec3::ZERO;
    let support_share = p.support_share();
    if lambda != 0.0 {
        for (owner, gb, at) in near {
            let dxb = s.over_relaxation * lambda * gb;
            let j = -mass * dxb / dt;
            if !j.is_finite() {
                continue;
            }
            let body = &l.bodies[owner as usize - 1];
            impulses.push((owner, j, (at - body.centre()).cross(j)));
            let share = shares.get(owner as usize - 1).copied().unwrap_or_default();
            let weight = share.scale(Vec3::from_slice(&body.gravity[..3]));
            prev_shift += (Vec3::ONE - Vec3::from_array(share.linear)) * dxb
                - weight * (dt * dt * support_share);
        }
    }
    BodyTerms {
        terms: t,
        impulses,
        prev_shift,
    }
}

/// The GPU kernels, over the fluid's read-write group and the heightmap's group.
pub struct SupportPass {
    density: ComputeKernel,
    forces: ComputeKernel,
    constraint: ComputeKernel,
    /// `body_support.wgsl`, also over the coupling's bodies.
    bodies: super::BodyKernel,
    /// `body_support.wgsl`'s `solids_constraint`: the ground's terms, then the bodies'.
    solids: super::BodyKernel,
}

impl SupportPass {
    /// Builds the kernels for `fluid`, `raster`'s layers and `bodies`' group.
    pub fn new(fluid: &GpuFluid, raster: &HeightmapRaster, bodies: &BodyBuffers) -> Self {
        let gpu = fluid.gpu();
        let m = super::shader(
            gpu,
            "ground_support",
            include_str!("../../shaders/coupling/ground_support.wgsl"),
        );
        let groups = [Some(fluid.groups().access_layout()), Some(raster.layout())];
        let b = include_str!("../../shaders/coupling/body_support.wgsl");
        Self {
            density: ComputeKernel::with_groups(gpu, &m, "ground_density", &groups),
            forces: ComputeKernel::with_groups(gpu, &m, "ground_forces", &groups),
            constraint: ComputeKernel::with_groups(gpu, &m, "ground_constraint", &groups),
            bodies: super::BodyKernel::new(fluid, raster, bodies, b, "body_constraint"),
            solids: super::BodyKernel::new(fluid, raster, bodies, b, "solids_constraint"),
        }
    }

    /// Stage (PBF), after each iteration's density, last before the correction: the fixed
    /// solids' share of each particle's density and constraint gradient where `ground`, the
    /// moving bodies' (and their impulses) where `moving`, in one pass when both (what
    /// [`SupportPass::add_solid_density`] then [`SupportPass::add_body_constraint`] give).
    /// Under WCSPH: the fixed solids' density only.
    pub fn add_solid_constraints(
        &self,
        frame: &mut Frame,
        fluid: &GpuFluid,
        raster: &HeightmapRaster,
        bodies: &BodyBuffers,
        ground: bool,
        moving: bool,
    ) {
        match (fluid.params().solver, ground, moving) {
            (Solver::Pbf(_), true, true) => {
                self.solids
                    .record(frame, "solids_constraint", fluid, raster, bodies)
            }
            (_, true, _) => self.add_solid_density(frame, fluid, raster),
            (_, false, _) => self.add_body_constraint(frame, fluid, raster, bodies),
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

    /// Stage (PBF; nothing under WCSPH), after the density and the fixed solids' share, last
    /// before the correction: the moving bodies' share of each particle's density and
    /// constraint gradient, and their impulses ([`body_terms`]).
    pub fn add_body_constraint(
        &self,
        frame: &mut Frame,
        fluid: &GpuFluid,
        raster: &HeightmapRaster,
        bodies: &BodyBuffers,
    ) {
        if let Solver::Pbf(_) = fluid.params().solver {
            self.bodies
                .record(frame, "body_constraint", fluid, raster, bodies);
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
