//! Closed domain walls as a virtual fluid at rest density behind each closed face.
//!
//! The paper's walls only reflect particles; with SPH that leaves the particles next to a wall
//! with half a kernel of neighbours, so they carry no pressure and the fluid piles up into the
//! wall plane. Integrating the kernels over the half-space behind a wall at distance d gives
//! its share in closed form (r = distance, t = d / h):
//! - density: rho_wall = rho0 Phi(d) (several walls: rho0 (1 - prod (1 - Phi))), Phi(d) = 2 pi int_d^h W_poly6(r) r (r - d) dr
//!   = 315/32 [16/315 - (t^3/3 - 3t^5/5 + 3t^7/7 - t^9/9) - t (1 - t^2)^4 / 8] (Phi(0) = 1/2);
//! - pressure: the force that makes the wall term energy-consistent with the density,
//!   a_wall = -(p_i / rho_i^2) rho0 dPhi/dd n = (p_i rho0 / rho_i^2) 315/(256 h) (1 - t^2)^4 n
//!   (n the wall's inward normal). A spiky-based wall force instead pumps energy into the fluid.
//!
//! The same formulas are in `shaders/fluid/prelude.wgsl`.

use crate::params::FluidParams;
use glam::Vec3;

/// Phi(d): fraction of the poly6 kernel behind a plane at distance d (dimensionless); for
/// d < 0 (a particle behind the plane, which the contact pass or the walls' clamp resolves)
/// Phi(0) = 1/2. (The exact 1 - Phi(-d) there pushed water caught below a ground plane out
/// so hard that a floating box in a basin rocked at 1.7 rad/s.)
pub fn density_fraction(d: f32, h: f32) -> f32 {
    if d >= h {
        return 0.0;
    }
    let t = (d / h).max(0.0);
    let t2 = t * t;
    let t3 = t2 * t;
    let f = t3 / 3.0 - 3.0 * t3 * t2 / 5.0 + 3.0 * t3 * t2 * t2 / 7.0 - t3 * t3 * t3 / 9.0;
    let w = 1.0 - t2;
    315.0 / 32.0 * (16.0 / 315.0 - f - t * w * w * w * w / 8.0)
}

/// -dPhi/dd = 2 pi int_d^h W_poly6(r) r dr = 315 / (256 h) (1 - t^2)^4 (1/m), its value at 0
/// for d < 0.
pub fn density_fraction_slope(d: f32, h: f32) -> f32 {
    if d >= h {
        return 0.0;
    }
    let t = (d / h).max(0.0);
    let w = 1.0 - t * t;
    315.0 / (256.0 * h) * w * w * w * w
}

/// Phi(d - shift): the share of the kernel a fixed boundary's face at distance `d` stands for,
/// its virtual fluid beginning [`FluidParams::boundary_shift`] in front of the face. The
/// closed walls and the ground take their terms from this and [`boundary_slope`]; moving
/// bodies' faces take [`density_fraction`] at d.
pub fn boundary_fraction(d: f32, p: &FluidParams) -> f32 {
    density_fraction(d - p.boundary_shift(), p.h)
}

/// -dPhi/dd at d - shift (1/m), as [`boundary_fraction`].
pub fn boundary_slope(d: f32, p: &FluidParams) -> f32 {
    density_fraction_slope(d - p.boundary_shift(), p.h)
}

/// Iterates over the closed faces within h of `x`: (distance, inward normal).
fn closed_faces(x: Vec3, p: &FluidParams, mut f: impl FnMut(f32, Vec3)) {
    let open = p.open.mask();
    for a in 0..3 {
        let mut n = Vec3::ZERO;
        n[a] = 1.0;
        if open & (1 << (2 * a)) == 0 {
            let d = x[a] - p.domain.min[a];
            if d < p.h {
                f(d, n);
            }
        }
        if open & (1 << (2 * a + 1)) == 0 {
            let d = p.domain.max[a] - x[a];
            if d < p.h {
                f(d, -n);
            }
        }
    }
}

/// Density the closed walls add at `x` (kg/m^3): rho0 (1 - prod_faces (1 - Phi(d))), so a
/// corner counts the space behind two or three walls once (exact for a separable kernel,
/// and exactly 3/4 and 7/8 at an edge or corner).
pub fn wall_density(x: Vec3, p: &FluidParams) -> f32 {
    let mut inside = 1.0;
    closed_faces(x, p, |d, _| inside *= 1.0 - boundary_fraction(d, p));
    p.rest_density * (1.0 - inside)
}

/// Acceleration the closed walls add to a particle of pressure `pi` (Pa) and density `rhoi`.
pub fn wall_acceleration(x: Vec3, pi: f32, rhoi: f32, p: &FluidParams) -> Vec3 {
    let mut g = Vec3::ZERO;
    closed_faces(x, p, |d, n| g += boundary_slope(d, p) * n);
    g * (pi * p.rest_density / (rhoi * rhoi))
}

/// Wall friction (PBF): the closed walls' virtual fluid is at rest, and drags the velocity
/// along each wall within h, v_t <- v_t max(0, 1 - k Phi(d) dt), with `k` the friction rate
/// (1/s) and dt the substep (s), one wall after another; the normal part is the constraint's.
/// A rate, so the drag over a second does not depend on the substep count.
pub fn wall_friction(x: Vec3, v: Vec3, p: &FluidParams, k: f32, dt: f32) -> Vec3 {
    let mut out = v;
    closed_faces(x, p, |d, n| {
        let normal = out.dot(n) * n;
        let keep = (1.0 - k * boundary_fraction(d, p) * dt).max(0.0);
        out = normal + (out - normal) * keep;
    });
    out
}
