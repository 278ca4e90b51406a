//! SPH smoothing kernels of Müller et al. 2003, all zero for r >= h. Units: r, h in m;
//! W in 1/m^3, grad W in 1/m^4, lap W in 1/m^5.

use std::f32::consts::PI;

/// Kernel normalisation constants for one support radius h.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothingKernels {
    /// h (m).
    pub h: f32,
    /// 315 / (64 pi h^9).
    pub poly6: f32,
    /// 15 / (pi h^6).
    pub spiky: f32,
    /// 45 / (pi h^6): |grad W_spiky| = spiky_grad (h - r)^2.
    pub spiky_grad: f32,
    /// 15 / (2 pi h^3).
    pub visc: f32,
    /// 45 / (pi h^6): lap W_visc = visc_lap (h - r).
    pub visc_lap: f32,
}

impl SmoothingKernels {
    /// Constants for support radius `h` (m).
    pub fn new(h: f32) -> Self {
        let h3 = h * h * h;
        let h6 = h3 * h3;
        Self {
            h,
            poly6: 315.0 / (64.0 * PI * h6 * h3),
            spiky: 15.0 / (PI * h6),
            spiky_grad: 45.0 / (PI * h6),
            visc: 15.0 / (2.0 * PI * h3),
            visc_lap: 45.0 / (PI * h6),
        }
    }

    /// W_poly6(r) = 315/(64 pi h^9) (h^2 - r^2)^3, taking r^2 (m^2).
    pub fn poly6(&self, r2: f32) -> f32 {
        let h2 = self.h * self.h;
        if r2 >= h2 {
            0.0
        } else {
            let d = h2 - r2;
            self.poly6 * d * d * d
        }
    }

    /// W_spiky(r) = 15/(pi h^6) (h - r)^3.
    pub fn spiky(&self, r: f32) -> f32 {
        if r >= self.h || r < 0.0 {
            0.0
        } else {
            let d = self.h - r;
            self.spiky * d * d * d
        }
    }

    /// dW_spiky/dr = -45/(pi h^6) (h - r)^2 (the gradient is this times r_hat).
    pub fn spiky_dr(&self, r: f32) -> f32 {
        if r >= self.h || r < 0.0 {
            0.0
        } else {
            let d = self.h - r;
            -self.spiky_grad * d * d
        }
    }

    /// W_visc(r) = 15/(2 pi h^3) (-r^3/(2h^3) + r^2/h^2 + h/(2r) - 1), r > 0.
    pub fn visc(&self, r: f32) -> f32 {
        if r >= self.h || r <= 0.0 {
            0.0
        } else {
            let h = self.h;
            self.visc * (-r * r * r / (2.0 * h * h * h) + r * r / (h * h) + h / (2.0 * r) - 1.0)
        }
    }

    /// lap W_visc(r) = 45/(pi h^6) (h - r).
    pub fn visc_lap(&self, r: f32) -> f32 {
        if r >= self.h || r < 0.0 {
            0.0
        } else {
            self.visc_lap * (self.h - r)
        }
    }
}
