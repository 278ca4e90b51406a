//! Macklin and Müller 2013, "Position Based Fluids": the CPU reference of the position-based
//! incompressible solver (the GPU passes are to follow it stage by stage). All arrays are in
//! grid-sorted order (see [`NeighbourGrid`]); positions are the predicted x* of the substep.
//!
//! Per substep of dt:
//! - predict: v* = v + dt a_ext, x* = x + dt v*;
//! - per iteration, on x*:
//!   - density rho_i = sum_j m W_poly6(|x_i - x_j|, h) + rho_walls(x_i) (kg/m^3), constraint
//!     C_i = max(rho_i / rho0 - 1, 0): unilateral, as most implementations make it. The
//!     paper's bilateral C pulls a free-surface particle (rho < rho0, few neighbours, so a
//!     small denominator) into its neighbours with a huge lambda: a block of water flew apart
//!     by 0.3 m in one iteration in the test;
//!   - gradients: d C_i / d x_j = -(m / rho0) grad W_spiky(x_i - x_j) for j != i,
//!     d C_i / d x_i = (m / rho0) sum_j grad W_spiky(x_i - x_j) - sum_walls Phi'(d) n (1/m);
//!   - lambda_i = -C_i / (sum_k |d C_i / d x_k|^2 + epsilon) (m^2);
//!   - dx_i = (m / rho0) sum_j (lambda_i + lambda_j + s_corr) grad W_spiky(x_i - x_j) -
//!     lambda_i sum_walls Phi'(d) n (m), with the tensile term s_corr = -k (W_poly6(r) /
//!     W_poly6(dq))^n / S0 (m^2, as lambda), S0 = [`rest_gradient_sum`]: the paper's k is
//!     relative to a unit constraint violation;
//! - v = (x* - x) / dt, then XSPH: v_i += c sum_j (m / rho_j) (v_j - v_i) W_poly6(r).
//!
//! The closed walls count as the virtual fluid they are for the Müller 2003 model
//! ([`super::walls`]), so particles next to a wall are not pulled into it.

use super::grid::NeighbourGrid;
use super::kernels::SmoothingKernels;
use super::walls::{density_fraction_slope, wall_density};
use crate::error::Result;
use crate::params::{FluidParams, in_range};
use glam::Vec3;

/// Settings of the position-based solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PbfParams {
    /// Constraint iterations per substep.
    pub iterations: u32,
    /// Relaxation epsilon of lambda, as a fraction of sum_k |dC/dx_k|^2 of a particle in a
    /// full neighbourhood at rest ([`rest_gradient_sum`]); Macklin and Müller's epsilon is
    /// about 0.01 of it.
    pub relaxation: f32,
    /// Tensile-instability term s_corr = -k (W(r) / W(dq))^n: k.
    pub scorr_k: f32,
    /// Its exponent n.
    pub scorr_n: i32,
    /// Its reference distance dq as a fraction of h.
    pub scorr_dq: f32,
    /// XSPH viscosity c (dimensionless, about 0.01).
    pub xsph: f32,
}

impl Default for PbfParams {
    fn default() -> Self {
        Self {
            iterations: 3,
            relaxation: 0.01,
            scorr_k: 0.1,
            scorr_n: 4,
            scorr_dq: 0.2,
            xsph: 0.01,
        }
    }
}

impl PbfParams {
    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        in_range("iterations", self.iterations as f32, 1.0, 64.0)?;
        in_range("relaxation", self.relaxation, 1e-6, 10.0)?;
        in_range("scorr_k", self.scorr_k, 0.0, 1.0)?;
        in_range("scorr_n", self.scorr_n as f32, 1.0, 8.0)?;
        in_range("scorr_dq", self.scorr_dq, 0.01, 0.9)?;
        in_range("xsph", self.xsph, 0.0, 1.0)
    }
}

/// sum_k |d C_i / d x_k|^2 (1/m^2) of a particle inside a rest lattice of the fluid's spacing:
/// the scale of lambda's denominator, which `relaxation` is relative to.
pub fn rest_gradient_sum(p: &FluidParams) -> f32 {
    let k = SmoothingKernels::new(p.h);
    let scale = p.particle_mass() / p.rest_density;
    let n = (p.h / p.spacing).ceil() as i32;
    let (mut own, mut others) = (Vec3::ZERO, 0.0f32);
    for x in -n..=n {
        for y in -n..=n {
            for z in -n..=n {
                let d = Vec3::new(x as f32, y as f32, z as f32) * p.spacing;
                let r = d.length();
                if r > 0.0 && r < p.h {
                    let g = scale * k.spiky_dr(r) * d / r;
                    own += g;
                    others += g.length_squared();
                }
            }
        }
    }
    own.length_squared() + others
}

/// x* = x + dt (v + dt a) and v* = v + dt a, for every particle (`a` the external
/// acceleration: gravity and the coupling's).
pub fn predict(pos: &[Vec3], vel: &[Vec3], a: Vec3, dt: f32) -> (Vec<Vec3>, Vec<Vec3>) {
    pos.iter()
        .zip(vel)
        .map(|(&x, &v)| {
            let v = v + dt * a;
            (x + dt * v, v)
        })
        .unzip()
}

/// -sum_walls Phi'(d) n at `x`: d C / d x of the closed walls' virtual fluid (1/m).
fn wall_gradient(x: Vec3, p: &FluidParams) -> Vec3 {
    let open = p.open.mask();
    let mut g = Vec3::ZERO;
    for a in 0..3 {
        let mut n = Vec3::ZERO;
        n[a] = 1.0;
        if open & (1 << (2 * a)) == 0 {
            g -= density_fraction_slope(x[a] - p.domain.min[a], p.h) * n;
        }
        if open & (1 << (2 * a + 1)) == 0 {
            g += density_fraction_slope(p.domain.max[a] - x[a], p.h) * n;
        }
    }
    g
}

/// Density (kg/m^3) and lambda (m^2) of every particle at the predicted positions `pos`.
pub fn lambdas(
    grid: &NeighbourGrid,
    pos: &[Vec3],
    p: &FluidParams,
    s: &PbfParams,
) -> (Vec<f32>, Vec<f32>) {
    let k = SmoothingKernels::new(p.h);
    let (m, h2) = (p.particle_mass(), p.h * p.h);
    let scale = m / p.rest_density;
    let epsilon = s.relaxation * rest_gradient_sum(p);
    pos.iter()
        .map(|&xi| {
            let (mut rho, mut own, mut others) = (0.0f32, Vec3::ZERO, 0.0f32);
            grid.for_each_neighbour(pos, xi, h2, |_, d, r2| {
                rho += m * k.poly6(r2);
                let r = r2.sqrt();
                if r > 0.0 {
                    let g = scale * k.spiky_dr(r) * d / r;
                    own += g;
                    others += g.length_squared();
                }
            });
            rho += wall_density(xi, p);
            own += wall_gradient(xi, p);
            let c = (rho / p.rest_density - 1.0).max(0.0);
            (rho, -c / (own.length_squared() + others + epsilon))
        })
        .unzip()
}

/// Position correction dx_i (m) of every particle from the lambdas.
pub fn corrections(
    grid: &NeighbourGrid,
    pos: &[Vec3],
    lambda: &[f32],
    p: &FluidParams,
    s: &PbfParams,
) -> Vec<Vec3> {
    let k = SmoothingKernels::new(p.h);
    let h2 = p.h * p.h;
    let scale = p.particle_mass() / p.rest_density;
    let dq = s.scorr_dq * p.h;
    let w_dq = k.poly6(dq * dq);
    let unit = 1.0 / rest_gradient_sum(p);
    pos.iter()
        .enumerate()
        .map(|(i, &xi)| {
            let mut dx = Vec3::ZERO;
            grid.for_each_neighbour(pos, xi, h2, |j, d, r2| {
                let r = r2.sqrt();
                if j == i || r == 0.0 {
                    return;
                }
                let scorr = -s.scorr_k * unit * (k.poly6(r2) / w_dq).powi(s.scorr_n);
                dx += (lambda[i] + lambda[j] + scorr) * scale * k.spiky_dr(r) * d / r;
            });
            dx + lambda[i] * wall_gradient(xi, p)
        })
        .collect()
}

/// XSPH: v_i + c sum_j (m / rho_j) (v_j - v_i) W_poly6(r), from the velocities `vel` and
/// densities `rho` at positions `pos`.
pub fn xsph(
    grid: &NeighbourGrid,
    pos: &[Vec3],
    vel: &[Vec3],
    rho: &[f32],
    p: &FluidParams,
    c: f32,
) -> Vec<Vec3> {
    let k = SmoothingKernels::new(p.h);
    let (m, h2) = (p.particle_mass(), p.h * p.h);
    pos.iter()
        .enumerate()
        .map(|(i, &xi)| {
            let mut dv = Vec3::ZERO;
            grid.for_each_neighbour(pos, xi, h2, |j, _, r2| {
                if j != i && rho[j] > 0.0 {
                    dv += m / rho[j] * (vel[j] - vel[i]) * k.poly6(r2);
                }
            });
            vel[i] + c * dv
        })
        .collect()
}
