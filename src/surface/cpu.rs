//! CPU twin of the GPU surface passes: field, classification, welded emission.

use super::tables::{CORNERS, edge, edge_end, triangle_table};
use super::{FieldGrid, SurfaceMesh, SurfaceParams};
use crate::params::FluidParams;
use crate::sph::grid::{GridSpec, NeighbourGrid};
use crate::sph::kernels::SmoothingKernels;
use glam::Vec3;

/// Relative density above which a particle's volume in the field is its own, m / rho (-).
pub const SPARSE_HI: f32 = 0.6;
/// Relative density below which it is [`SPARSE_BOOST`] times that (-).
pub const SPARSE_LO: f32 = 0.3;
/// The largest volume factor of a sparse particle: an isolated particle's blob at iso 0.5
/// grows from 0.45 h to 0.71 h in radius, so a one-particle stream stays connected while its
/// particles are less than about 1.55 h apart (1.22 h without).
pub const SPARSE_BOOST: f32 = 4.0;

/// b(rho / rho0): 1 above [`SPARSE_HI`], [`SPARSE_BOOST`] below [`SPARSE_LO`], a smoothstep
/// between (as `field.wgsl`).
pub fn sparse_boost(relative: f32) -> f32 {
    let t = ((relative - SPARSE_HI) / (SPARSE_LO - SPARSE_HI)).clamp(0.0, 1.0);
    1.0 + (SPARSE_BOOST - 1.0) * t * t * (3.0 - 2.0 * t)
}

/// phi at every node: phi(x) = sum_j V_j W_poly6(|x - x_j|, h), V_j = (m / rho_j)
/// [`sparse_boost`]`(rho_j / rho0)`, x-fastest order; particles with rho = 0 (not yet through a
/// density pass) are left out.
pub fn field(grid: &FieldGrid, pos: &[Vec3], density: &[f32], p: &FluidParams) -> Vec<f32> {
    let ng = NeighbourGrid::build(GridSpec::new(p), pos);
    let sorted: Vec<Vec3> = ng.order.iter().map(|&i| pos[i as usize]).collect();
    let vol: Vec<f32> = ng
        .order
        .iter()
        .map(|&i| {
            let rho = density[i as usize];
            if rho > 0.0 {
                p.particle_mass() / rho * sparse_boost(rho / p.rest_density)
            } else {
                0.0
            }
        })
        .collect();
    let k = SmoothingKernels::new(p.h);
    let h2 = p.h * p.h;
    let [nx, ny, nz] = grid.dims;
    let mut out = Vec::with_capacity(grid.nodes() as usize);
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let q = grid.origin + Vec3::new(x as f32, y as f32, z as f32) * grid.cell;
                let mut s = 0.0f32;
                ng.for_each_neighbour(&sorted, q, h2, |j, _, r2| s += vol[j] * k.poly6(r2));
                out.push(s);
            }
        }
    }
    out
}

/// Node index.
pub fn node_index(dims: [u32; 3], x: u32, y: u32, z: u32) -> usize {
    (x + dims[0] * (y + dims[1] * z)) as usize
}

/// Outward normal at a node: -grad phi by central (border: one-sided) differences.
fn node_gradient(phi: &[f32], dims: [u32; 3], c: [u32; 3]) -> Vec3 {
    let mut g = Vec3::ZERO;
    for a in 0..3 {
        let mut lo = c;
        let mut hi = c;
        lo[a] = c[a].saturating_sub(1);
        hi[a] = (c[a] + 1).min(dims[a] - 1);
        let span = (hi[a] - lo[a]).max(1) as f32;
        g[a] = (phi[node_index(dims, hi[0], hi[1], hi[2])]
            - phi[node_index(dims, lo[0], lo[1], lo[2])])
            / span;
    }
    g
}

/// Marching cubes over `phi` (from [`field`]) at `iso`, vertices clamped into `clip` (min,
/// max; the GPU clamps into the domain). Vertices are ordered by owner node, then axis;
/// triangles by cell, then table order: the GPU emits the same order.
pub fn marching_cubes(
    grid: &FieldGrid,
    phi: &[f32],
    iso: f32,
    clip: Option<(Vec3, Vec3)>,
) -> SurfaceMesh {
    let (lo, hi) = clip.unwrap_or((Vec3::splat(f32::MIN), Vec3::splat(f32::MAX)));
    let table = triangle_table();
    let dims = grid.dims;
    let n = grid.nodes() as usize;
    let inside = |i: usize| phi[i] > iso;
    // Vertex numbering: node n owns the edges from it along +x, +y, +z.
    let mut first_vertex = vec![0u32; n + 1];
    let mut mesh = SurfaceMesh::default();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let i = node_index(dims, x, y, z);
                first_vertex[i] = mesh.positions.len() as u32;
                let c = [x, y, z];
                for a in 0..3 {
                    let mut d = c;
                    d[a] += 1;
                    if d[a] >= dims[a] {
                        continue;
                    }
                    let j = node_index(dims, d[0], d[1], d[2]);
                    if inside(i) == inside(j) {
                        continue;
                    }
                    let t = ((iso - phi[i]) / (phi[j] - phi[i])).clamp(0.0, 1.0);
                    let pa = grid.origin + Vec3::new(x as f32, y as f32, z as f32) * grid.cell;
                    let mut step = Vec3::ZERO;
                    step[a] = grid.cell;
                    mesh.positions.push((pa + step * t).clamp(lo, hi));
                    let g = node_gradient(phi, dims, c).lerp(node_gradient(phi, dims, d), t);
                    mesh.normals.push((-g).normalize_or_zero());
                }
            }
        }
    }
    first_vertex[n] = mesh.positions.len() as u32;
    let vertex_of = |cell: [u32; 3], e: usize| -> u32 {
        let (a, c0) = edge(e);
        let o = [
            cell[0] + CORNERS[c0][0],
            cell[1] + CORNERS[c0][1],
            cell[2] + CORNERS[c0][2],
        ];
        let i = node_index(dims, o[0], o[1], o[2]);
        // Rank of axis a among the owner's crossed edges.
        let mut rank = 0;
        for b in 0..a {
            let mut d = o;
            d[b] += 1;
            if d[b] < dims[b] && inside(i) != inside(node_index(dims, d[0], d[1], d[2])) {
                rank += 1;
            }
        }
        first_vertex[i] + rank
    };
    for z in 0..dims[2].saturating_sub(1) {
        for y in 0..dims[1].saturating_sub(1) {
            for x in 0..dims[0].saturating_sub(1) {
                let cell = [x, y, z];
                let mut case = 0usize;
                for (k, o) in CORNERS.iter().enumerate() {
                    if inside(node_index(dims, x + o[0], y + o[1], z + o[2])) {
                        case |= 1 << k;
                    }
                }
                for &e in table[case].iter().take_while(|&&e| e != u8::MAX) {
                    mesh.indices.push(vertex_of(cell, e as usize));
                }
            }
        }
    }
    let _ = edge_end;
    mesh
}

/// The whole CPU surface of particles (positions, densities) with the given settings,
/// clamped into the fluid's domain as the GPU's.
pub fn extract(pos: &[Vec3], density: &[f32], p: &FluidParams, s: &SurfaceParams) -> SurfaceMesh {
    if pos.is_empty() {
        return SurfaceMesh::default();
    }
    let (lo, hi) = pos.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(l, h), &x| (l.min(x), h.max(x)),
    );
    let grid = FieldGrid::around(lo, hi, p.h, s.cell_factor * p.spacing);
    let phi = field(&grid, pos, density, p);
    marching_cubes(&grid, &phi, s.iso, Some((p.domain.min, p.domain.max)))
}
