//! The velocity update's CPU twins (`shaders/fluid/pbf_velocity.wgsl`): the raw velocities,
//! their caps, XSPH and the speed limit.

use crate::params::FluidParams;
use crate::sph::kernels::SmoothingKernels;
use glam::Vec3;

/// v = (x* - x) / dt of every particle, from the corrected `pos` and the substep's `start`.
pub fn velocities(pos: &[Vec3], start: &[Vec3], dt: f32) -> Vec<Vec3> {
    pos.iter()
        .zip(start)
        .map(|(&x, &x0)| (x - x0) / dt)
        .collect()
}

/// The substep's final velocities, v* + clamp(v - v*, cap) + clamp(v_xsph - v, cap): the
/// parts the corrections (`raw` v against the predicted v*) and XSPH (`smoothed` against
/// `raw`) added, each capped at `cap` in length (m/s; the GPU's `v_cap` = reach / nominal
/// substep), so that a correction that does not shrink with dt does not become speed.
pub fn capped_velocities(
    raw: &[Vec3],
    predicted: &[Vec3],
    smoothed: &[Vec3],
    cap: f32,
) -> Vec<Vec3> {
    let clamp = |c: Vec3| {
        let l = c.length();
        if l > cap { c * (cap / l) } else { c }
    };
    (0..raw.len())
        .map(|i| predicted[i] + clamp(raw[i] - predicted[i]) + clamp(smoothed[i] - raw[i]))
        .collect()
}

/// v clamped to |v| <= `max_speed` (m/s; `None`: v as is), [`super::PbfParams::max_speed`].
pub fn clamp_speed(v: Vec3, max_speed: Option<f32>) -> Vec3 {
    match max_speed {
        Some(m) if v.length() > m => v * (m / v.length()),
        _ => v,
    }
}

/// XSPH: v_i + c sum_j (m / rho_j) (v_j - v_i) W_poly6(r), from the velocities `vel` at
/// positions `pos`, over the pairs of `lists` ([`super::neighbour_lists`]: on the GPU the
/// substep's, made at the predicted positions before the corrections) still within h, with
/// `seen[j]` = (v_j, rho_j) as the sum reads neighbour j (on the GPU in half precision,
/// [`half_raw`]; v_i is `vel[i]` itself).
pub fn xsph(
    lists: &[Vec<u32>],
    pos: &[Vec3],
    vel: &[Vec3],
    seen: &[(Vec3, f32)],
    p: &FluidParams,
    c: f32,
) -> Vec<Vec3> {
    let k = SmoothingKernels::new(p.h);
    let (m, h2) = (p.particle_mass(), p.h * p.h);
    pos.iter()
        .enumerate()
        .map(|(i, &xi)| {
            let mut dv = Vec3::ZERO;
            for &j in &lists[i] {
                let j = j as usize;
                let r2 = (xi - pos[j]).length_squared();
                let (vj, rho) = seen[j];
                if r2 < h2 && rho > 0.0 {
                    dv += m / rho * (vj - vel[i]) * k.poly6(r2);
                }
            }
            vel[i] + c * dv
        })
        .collect()
}

/// A neighbour's raw velocity (m/s) and density (kg/m^3) as the velocity pass reads them
/// (`pack_raw` in `shaders/fluid/prelude.wgsl`): each rounded to half precision, 11
/// significant bits (a relative step of 2^-11; WGSL lets a GPU round to either neighbouring
/// half, so the GPU's may differ from these by one step).
pub fn half_raw(v: Vec3, rho: f32) -> (Vec3, f32) {
    let h = |x: f32| half::f16::from_f32(x).to_f32();
    (Vec3::new(h(v.x), h(v.y), h(v.z)), h(rho))
}
