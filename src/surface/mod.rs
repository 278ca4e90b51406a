//! The water surface: a scalar field gathered from the particles, marching cubes over it, a
//! welded indexed mesh. [`GpuSurface`] builds it on the GPU every frame into buffers a renderer
//! draws directly; [`cpu::extract`] is its CPU twin.

pub mod cpu;
pub mod export;
mod gpu;
mod stages;
pub mod tables;

pub use gpu::{GpuSurface, SurfaceState, VERTEX_STRIDE};
pub use stages::SurfaceParamsGpu;

/// Every surface shader's full source, by entry point (shader contract tests).
#[doc(hidden)]
pub fn shader_sources() -> Vec<(&'static str, String)> {
    stages::SOURCES
        .iter()
        .map(|(entry, src)| (*entry, stages::source(src)))
        .collect()
}

use crate::error::{CascataError, Result};
use glam::Vec3;

/// Surface extraction settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceParams {
    /// Marching-cubes cell size as a multiple of the particle spacing (paper: 0.7).
    pub cell_factor: f32,
    /// Iso-level of the field phi(x) = sum_j (m_j / rho_j) W_poly6(|x - x_j|, h), the fluid's
    /// volume fraction (1 inside, 0 outside); default 0.5.
    pub iso: f32,
    /// Initial capacity of the field grid (nodes); grows when a frame needs more.
    pub max_nodes: u32,
    /// Initial vertex capacity; grows when a frame needs more.
    pub max_vertices: u32,
    /// Initial triangle capacity; grows when a frame needs more.
    pub max_triangles: u32,
}

impl Default for SurfaceParams {
    fn default() -> Self {
        Self {
            cell_factor: 0.7,
            iso: 0.5,
            max_nodes: 1 << 16,
            max_vertices: 1 << 15,
            max_triangles: 1 << 16,
        }
    }
}

/// Triangles a particle that [`SurfaceParams::for_fluid`] makes room for: a collapsing 1 m
/// column of 1M particles splashing into a pool meshed 6.2 a particle at the default cell
/// (`BENCHMARKS.md` run 38, where the domain's box area alone made room for a quarter of that).
pub const SPLASH_TRIANGLES: u32 = 8;

impl SurfaceParams {
    /// Capacities sized for water filling `p`'s domain: the field grid over the whole domain
    /// (cells of `cell_factor` s, plus the plan's padding of h + a cell on each side) and a
    /// surface of twice the domain's box area in triangles or [`SPLASH_TRIANGLES`] a particle
    /// of capacity, the larger, so that a scene's first frames and its splashes do not
    /// overflow. Capped at 2^24 nodes and triangles; they still grow if a frame needs more.
    pub fn for_fluid(p: &crate::FluidParams) -> Self {
        let d = Self::default();
        let cell = d.cell_factor * p.spacing;
        // The plan pads the particles' bounds by h + cell and snaps to the lattice.
        let n = ((p.domain.extent() + 2.0 * (p.h + cell)) / cell).ceil() + 2.0;
        let nodes = (n.x as f64 * n.y as f64 * n.z as f64).min((1u64 << 24) as f64) as u32;
        let faces = 2.0 * (n.x * n.y + n.y * n.z + n.x * n.z) as f64;
        let splash = SPLASH_TRIANGLES as f64 * p.capacity as f64;
        let triangles = (4.0 * faces).max(splash).min((1u64 << 24) as f64) as u32;
        Self {
            max_nodes: nodes.max(d.max_nodes),
            max_triangles: triangles.max(d.max_triangles),
            max_vertices: (triangles / 2).max(d.max_vertices),
            ..d
        }
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        for (field, v, min, max) in [
            ("cell_factor", self.cell_factor, 0.1, 10.0),
            ("iso", self.iso, 1e-3, 10.0),
        ] {
            if !v.is_finite() || !(min..=max).contains(&v) {
                return Err(CascataError::OutOfRange {
                    field,
                    value: v,
                    min,
                    max,
                });
            }
        }
        for (field, v) in [
            ("max_nodes", self.max_nodes),
            ("max_vertices", self.max_vertices),
            ("max_triangles", self.max_triangles),
        ] {
            if v == 0 || v > 1 << 28 {
                return Err(CascataError::OutOfRange {
                    field,
                    value: v as f32,
                    min: 1.0,
                    max: (1u32 << 28) as f32,
                });
            }
        }
        Ok(())
    }
}

/// A welded triangle mesh (counter-clockwise seen from outside the water).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SurfaceMesh {
    /// Vertex positions (m).
    pub positions: Vec<Vec3>,
    /// Unit normals pointing out of the water.
    pub normals: Vec<Vec3>,
    /// Three vertex indices per triangle.
    pub indices: Vec<u32>,
}

impl SurfaceMesh {
    /// Triangle count.
    pub fn triangles(&self) -> usize {
        self.indices.len() / 3
    }

    /// Enclosed volume by the divergence theorem (m^3); meaningful for a closed mesh.
    pub fn volume(&self) -> f64 {
        self.indices
            .chunks_exact(3)
            .map(|t| {
                let [a, b, c] = [0, 1, 2].map(|k| self.positions[t[k] as usize].as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// Every edge is shared by exactly two triangles, traversed once in each direction
    /// (closed, manifold, consistently oriented). Returns the first offending edge if not.
    pub fn check_closed_manifold(&self) -> std::result::Result<(), (u32, u32)> {
        let mut half = std::collections::HashMap::new();
        for t in self.indices.chunks_exact(3) {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a == b {
                    return Err((a, b));
                }
                *half.entry((a, b)).or_insert(0u32) += 1;
            }
        }
        for (&(a, b), &n) in &half {
            if n != 1 || half.get(&(b, a)) != Some(&1) {
                return Err((a, b));
            }
        }
        Ok(())
    }
}

/// The field grid: nodes at origin + cell * (i, j, k), snapped to a global lattice of pitch
/// `cell` so that it does not swim as the fluid moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldGrid {
    /// Node (0, 0, 0) (m).
    pub origin: Vec3,
    /// Node pitch (m).
    pub cell: f32,
    /// Nodes per axis.
    pub dims: [u32; 3],
}

impl FieldGrid {
    /// Grid over particles in [lo, hi], padded by h + cell so the field is zero on its
    /// border and the mesh closes.
    pub fn around(lo: Vec3, hi: Vec3, h: f32, cell: f32) -> Self {
        let pad = h + cell;
        let origin = ((lo - pad) / cell).floor() * cell;
        let n = ((hi + pad - origin) / cell).ceil() + 1.0;
        Self {
            origin,
            cell,
            dims: [n.x as u32, n.y as u32, n.z as u32],
        }
    }

    /// Node count.
    pub fn nodes(&self) -> u64 {
        self.dims.iter().map(|&d| d as u64).product()
    }
}
