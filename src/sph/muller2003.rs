//! Müller, Charypar, Gross 2003, "Particle-based fluid simulation for interactive
//! applications": the CPU twins of the GPU `density`, `forces` and `integrate` passes.
//! All arrays are in grid-sorted order (see [`NeighbourGrid`]).

use super::grid::NeighbourGrid;
use super::kernels::SmoothingKernels;
use super::walls;
use crate::params::FluidParams;
use glam::Vec3;

/// Below this distance (as a fraction of h) two particles are treated as coincident: r_hat is
/// undefined, so the pressure force acts along [`COINCIDENT_DIR`], + for the later particle in
/// sorted order and - for the earlier (still antisymmetric). Without it coincident pairs (two
/// particles reflected into the same corner) never separate and their pressure pumps energy
/// into their neighbours.
pub const COINCIDENT: f32 = 1e-5;

/// Unit direction used for coincident pairs.
pub const COINCIDENT_DIR: Vec3 = Vec3::new(0.48, 0.6, 0.64);

/// Particle flag values stored in `position.w` on the GPU.
pub mod flag {
    /// Alive.
    pub const ALIVE: f32 = 0.0;
    /// Left through an open side; removed at the next grid build.
    pub const ESCAPED: f32 = 1.0;
    /// Position or velocity became non-finite; removed at the next grid build.
    pub const NON_FINITE: f32 = 2.0;
    /// Inside a sink ([`crate::sources::Sink`]); removed at the next grid build.
    pub const DRAINED: f32 = 3.0;
}

/// rho_i = sum_j m W_poly6(|x_i - x_j|, h) over j with r < h (j = i included), plus the
/// closed walls' share rho0 Phi(d) ([`walls`]), kg/m^3. Also returns each particle's
/// neighbour count (self included).
pub fn density(grid: &NeighbourGrid, pos: &[Vec3], p: &FluidParams) -> (Vec<f32>, Vec<u32>) {
    let k = SmoothingKernels::new(p.h);
    let m = p.particle_mass();
    let h2 = p.h * p.h;
    pos.iter()
        .map(|&xi| {
            let mut rho = 0.0f32;
            let mut n = 0u32;
            grid.for_each_neighbour(pos, xi, h2, |_, _, r2| {
                rho += k.poly6(r2);
                n += 1;
            });
            (m * rho + walls::wall_density(xi, p), n)
        })
        .unzip()
}

/// Pressure p = k (rho - rho0) (Pa), negative values scaled by
/// [`FluidParams::negative_pressure_scale`].
pub fn pressure(rho: f32, p: &FluidParams) -> f32 {
    let q = p.stiffness * (rho - p.rest_density);
    if q < 0.0 {
        q * p.negative_pressure_scale
    } else {
        q
    }
}

/// Accelerations a_i = g + (f_pressure + f_viscosity) / rho_i + a_wall (m/s^2) with
/// f_pressure = -sum_j m (p_i + p_j) / (2 rho_j) grad W_spiky(x_i - x_j) and
/// f_viscosity = mu sum_j m (v_j - v_i) / rho_j lap W_visc(|x_i - x_j|) and a_wall the closed
/// walls' mirrored pressure ([`walls::wall_acceleration`]).
/// Also returns, per particle, sum_j |a_ij| (the scale force errors are measured against).
pub fn accelerations(
    grid: &NeighbourGrid,
    pos: &[Vec3],
    vel: &[Vec3],
    rho: &[f32],
    p: &FluidParams,
) -> (Vec<Vec3>, Vec<f32>) {
    let k = SmoothingKernels::new(p.h);
    let m = p.particle_mass();
    let h2 = p.h * p.h;
    let eps = COINCIDENT * p.h;
    (0..pos.len())
        .map(|i| {
            let pi = pressure(rho[i], p);
            let mut f = Vec3::ZERO;
            let mut scale = 0.0f32;
            grid.for_each_neighbour(pos, pos[i], h2, |j, d, r2| {
                if j == i {
                    return;
                }
                let r = r2.sqrt();
                let pj = pressure(rho[j], p);
                // -grad W_spiky = spiky_grad (h - r)^2 r_hat
                let r_hat = if r > eps {
                    d / r
                } else if i > j {
                    COINCIDENT_DIR
                } else {
                    -COINCIDENT_DIR
                };
                let g = k.spiky_grad * (p.h - r) * (p.h - r);
                let mut fij = (m * (pi + pj) / (2.0 * rho[j]) * g) * r_hat;
                fij += (p.viscosity * m / rho[j] * k.visc_lap * (p.h - r)) * (vel[j] - vel[i]);
                scale += fij.length() / rho[i];
                f += fij;
            });
            let aw = walls::wall_acceleration(pos[i], pi, rho[i], p);
            (p.gravity + f / rho[i] + aw, scale + aw.length())
        })
        .unzip()
}

/// What [`integrate`] saw this substep.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct IntegrateReport {
    /// Largest |v| after the update (m/s).
    pub v_max: f32,
    /// Deepest penetration past a closed wall before the wall response (m).
    pub max_penetration: f32,
    /// Particles that crossed an open side.
    pub escaped: u32,
    /// Particles whose state became non-finite.
    pub non_finite: u32,
}

/// Symplectic Euler v += a dt, x += v dt, then the walls: a closed face reflects with
/// D = B + c ((C - B) . n) n, c = 1 + e (position), and v_n -> -e v_n when v points into the
/// wall; an open face flags the particle [`flag::ESCAPED`]. Non-finite state is flagged
/// [`flag::NON_FINITE`]. `flags` holds one flag per particle and is updated in place.
pub fn integrate(
    pos: &mut [Vec3],
    vel: &mut [Vec3],
    flags: &mut [f32],
    acc: &[Vec3],
    dt: f32,
    p: &FluidParams,
) -> IntegrateReport {
    let mut rep = IntegrateReport::default();
    let open = p.open.mask();
    let e = p.wall_restitution;
    for i in 0..pos.len() {
        if flags[i] != flag::ALIVE {
            continue;
        }
        let mut v = vel[i] + acc[i] * dt;
        let mut x = pos[i] + v * dt;
        let mut escaped = false;
        for a in 0..3 {
            let lo = p.domain.min[a];
            let hi = p.domain.max[a];
            if x[a] < lo {
                if open & (1 << (2 * a)) != 0 {
                    escaped = true;
                } else {
                    let pen = lo - x[a];
                    rep.max_penetration = rep.max_penetration.max(pen);
                    x[a] = (x[a] + (1.0 + e) * pen).min(hi);
                    if v[a] < 0.0 {
                        v[a] *= -e;
                    }
                }
            } else if x[a] > hi {
                if open & (1 << (2 * a + 1)) != 0 {
                    escaped = true;
                } else {
                    let pen = x[a] - hi;
                    rep.max_penetration = rep.max_penetration.max(pen);
                    x[a] = (x[a] - (1.0 + e) * pen).max(lo);
                    if v[a] > 0.0 {
                        v[a] *= -e;
                    }
                }
            }
        }
        if !(x.is_finite() && v.is_finite()) {
            flags[i] = flag::NON_FINITE;
            rep.non_finite += 1;
        } else if escaped {
            flags[i] = flag::ESCAPED;
            rep.escaped += 1;
        } else {
            rep.v_max = rep.v_max.max(v.length());
        }
        pos[i] = x;
        vel[i] = v;
    }
    rep
}
