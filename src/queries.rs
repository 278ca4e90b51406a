//! Water queries for gameplay, as plain data, with the CPU twins of `shaders/fluid/query.wgsl`.
//! A game sets its queries once ([`crate::GpuFluid::set_queries`]); every frame answers them on
//! the GPU and the answers come back a frame late through a read-back ring, never blocking
//! ([`crate::GpuFluid::answers`]).
//!
//! - [`WaterQuery::Column`]: the water column through (x, z): over the particles within
//!   r = h / 2 of the vertical line, the surface height max y + s/2 and the depth
//!   max y - min y + s (m). Exact for a resting pool to about s / 2.
//! - [`WaterQuery::Point`]: at a point, the water's volume fraction
//!   phi = sum_j (m / rho_j) W_poly6(|x - x_j|, h) (about 1 inside the water, 0 outside) and its
//!   velocity, Shepard-normalised: v = sum_j (m / rho_j) v_j W / phi (m/s).

use crate::params::FluidParams;
use crate::sph::kernels::SmoothingKernels;
use glam::{Vec2, Vec3, Vec3Swizzles};

/// Most queries a fluid answers per frame.
pub const MAX_QUERIES: usize = 1024;

/// A question about the water.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WaterQuery {
    /// The column through (x, z) (m).
    Column { x: f32, z: f32 },
    /// A point (m).
    Point(Vec3),
}

/// The answer to a [`WaterQuery`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WaterAnswer {
    /// No water in the column.
    Dry,
    /// The column's water surface height and depth (m), and how many particles it holds.
    Column {
        surface: f32,
        depth: f32,
        particles: u32,
    },
    /// The water's volume fraction and velocity (m/s; zero where phi is about 0).
    Point { fraction: f32, velocity: Vec3 },
}

impl WaterAnswer {
    /// Decodes one answer of `query.wgsl`.
    pub(crate) fn decode(q: &WaterQuery, a: [f32; 4]) -> Self {
        match q {
            WaterQuery::Column { .. } if a[3] == 0.0 => WaterAnswer::Dry,
            WaterQuery::Column { .. } => WaterAnswer::Column {
                surface: a[0],
                depth: a[1],
                particles: a[2] as u32,
            },
            WaterQuery::Point(_) => WaterAnswer::Point {
                fraction: a[3],
                velocity: Vec3::new(a[0], a[1], a[2]),
            },
        }
    }

    /// The surface height of a column answer (None when dry or not a column).
    pub fn surface(&self) -> Option<f32> {
        match self {
            WaterAnswer::Column { surface, .. } => Some(*surface),
            _ => None,
        }
    }
}

/// CPU twin of the column query over alive particles `pos`.
pub fn column(pos: &[Vec3], p: &FluidParams, x: f32, z: f32) -> WaterAnswer {
    let r2 = 0.25 * p.h * p.h;
    let q = Vec2::new(x, z);
    let ys: Vec<f32> = pos
        .iter()
        .filter(|v| (v.xz() - q).length_squared() < r2)
        .map(|v| v.y)
        .collect();
    if ys.is_empty() {
        return WaterAnswer::Dry;
    }
    let top = ys.iter().copied().fold(f32::MIN, f32::max);
    let bottom = ys.iter().copied().fold(f32::MAX, f32::min);
    WaterAnswer::Column {
        surface: top + 0.5 * p.spacing,
        depth: top - bottom + p.spacing,
        particles: ys.len() as u32,
    }
}

/// CPU twin of the point query over alive particles (`rho`: their last densities, 0 for new
/// ones, which count at rho0).
pub fn point(pos: &[Vec3], vel: &[Vec3], rho: &[f32], p: &FluidParams, x: Vec3) -> WaterAnswer {
    let k = SmoothingKernels::new(p.h);
    let (mut phi, mut mv) = (0.0f32, Vec3::ZERO);
    for j in 0..pos.len() {
        let r2 = (x - pos[j]).length_squared();
        if r2 < p.h * p.h {
            let r = if rho[j] > 0.5 * p.rest_density {
                rho[j]
            } else {
                p.rest_density
            };
            let w = p.particle_mass() / r * k.poly6(r2);
            phi += w;
            mv += w * vel[j];
        }
    }
    WaterAnswer::Point {
        fraction: phi,
        velocity: if phi > 1e-6 { mv / phi } else { Vec3::ZERO },
    }
}
