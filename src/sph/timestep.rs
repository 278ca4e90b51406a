//! Adaptive substep limit, shared by the CPU solver and mirrored by `shaders/fluid/plan.wgsl`.

use crate::params::FluidParams;

/// Largest stable substep (s):
/// dt <= lambda h / (c + v_max) (Courant, c = sqrt(k)) and dt <= 0.25 sqrt(h / a_max) (force).
pub fn substep_limit(p: &FluidParams, v_max: f32, a_max: f32) -> f32 {
    let courant = p.courant * p.h / (p.sound_speed() + v_max.max(0.0));
    let force = if a_max > 0.0 {
        0.25 * (p.h / a_max).sqrt()
    } else {
        f32::INFINITY
    };
    courant.min(force)
}

/// Substeps needed for `dt` seconds at a constant limit `limit` (capped by `max_substeps`).
pub fn substeps_for(dt: f32, limit: f32, max_substeps: u32) -> u32 {
    if limit.is_nan() || limit <= 0.0 {
        return max_substeps;
    }
    // A small margin so a limit that shrinks a little during the frame still fits.
    let n = (dt / limit * 1.02).ceil();
    (n as u32).clamp(1, max_substeps)
}
