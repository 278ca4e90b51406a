//! Uniform neighbour grid built by counting sort: CPU twin of the GPU `grid_*` passes.
//!
//! Cells are [`FluidParams::cell_size`] (just over h) in y and z and that over k =
//! [`FluidParams::grid_split`] in x, over the domain box, indexed x-fastest:
//! c = x + nx (y + ny z). Positions outside the box are clamped to the border cells. A
//! neighbour sweep visits the 3 x 3 rows of 2k + 1 cells about a particle's cell.

use crate::params::FluidParams;
use glam::Vec3;

/// Grid geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    /// Domain lower corner (m).
    pub min: Vec3,
    /// 1 / cell size (1/m), in y and z.
    pub inv_cell: f32,
    /// k / cell size (1/m), in x.
    pub inv_cell_x: f32,
    /// Cells per cell size in x, k.
    pub split_x: u32,
    /// Cells per axis.
    pub dims: [u32; 3],
}

impl GridSpec {
    /// Geometry for `p`.
    pub fn new(p: &FluidParams) -> Self {
        let k = p.grid_split();
        Self {
            min: p.domain.min,
            inv_cell: 1.0 / p.cell_size(),
            inv_cell_x: k as f32 / p.cell_size(),
            split_x: k,
            dims: p.grid_dims(),
        }
    }

    /// Number of cells.
    pub fn cells(&self) -> u32 {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// Integer cell coordinates of `p`, clamped into the grid.
    pub fn coords(&self, p: Vec3) -> [u32; 3] {
        let g = (p - self.min) * Vec3::new(self.inv_cell_x, self.inv_cell, self.inv_cell);
        let c = |v: f32, n: u32| (v.floor().max(0.0) as u32).min(n - 1);
        [
            c(g.x, self.dims[0]),
            c(g.y, self.dims[1]),
            c(g.z, self.dims[2]),
        ]
    }

    /// Linear cell index of `p`.
    pub fn index(&self, p: Vec3) -> u32 {
        let c = self.coords(p);
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }
}

/// Exclusive prefix scan in place; returns the total. CPU twin of [`crate::gpu::PrefixScan`].
pub fn exclusive_scan(v: &mut [u32]) -> u32 {
    let mut acc = 0u32;
    for x in v.iter_mut() {
        let t = *x;
        *x = acc;
        acc = acc.wrapping_add(t);
    }
    acc
}

/// Particles sorted by cell, with each cell's range.
#[derive(Debug, Clone)]
pub struct NeighbourGrid {
    /// Geometry.
    pub spec: GridSpec,
    /// `cell_start[c]..cell_start[c + 1]` are the sorted indices in cell c (len cells + 1).
    pub cell_start: Vec<u32>,
    /// `order[k]` = unsorted index of the k-th sorted particle.
    pub order: Vec<u32>,
}

impl NeighbourGrid {
    /// Counting sort of `positions` into cells (stable: equal cells keep input order).
    pub fn build(spec: GridSpec, positions: &[Vec3]) -> Self {
        let n = spec.cells() as usize;
        let mut count = vec![0u32; n + 1];
        let cells: Vec<u32> = positions.iter().map(|&p| spec.index(p)).collect();
        for &c in &cells {
            count[c as usize] += 1;
        }
        exclusive_scan(&mut count);
        let cell_start = count.clone();
        let mut order = vec![0u32; positions.len()];
        for (i, &c) in cells.iter().enumerate() {
            order[count[c as usize] as usize] = i as u32;
            count[c as usize] += 1;
        }
        Self {
            spec,
            cell_start,
            order,
        }
    }

    /// Calls `f(j, r_ij, r^2)` for every sorted index j with |p - x_j|^2 < h^2, where
    /// r_ij = p - x_j and `sorted` are the positions in sorted order. Includes p itself if it
    /// is one of the particles. Visits the same 3 x 3 rows of 2k + 1 cells as the GPU passes.
    pub fn for_each_neighbour(
        &self,
        sorted: &[Vec3],
        p: Vec3,
        h2: f32,
        mut f: impl FnMut(usize, Vec3, f32),
    ) {
        let [nx, ny, nz] = self.spec.dims;
        let c = self.spec.coords(p);
        let k = self.spec.split_x;
        let x0 = c[0].saturating_sub(k);
        let x1 = (c[0] + k).min(nx - 1);
        for z in c[2].saturating_sub(1)..=(c[2] + 1).min(nz - 1) {
            for y in c[1].saturating_sub(1)..=(c[1] + 1).min(ny - 1) {
                let row = nx * (y + ny * z);
                let a = self.cell_start[(row + x0) as usize] as usize;
                let b = self.cell_start[(row + x1 + 1) as usize] as usize;
                for (j, &xj) in sorted.iter().enumerate().take(b).skip(a) {
                    let d = p - xj;
                    let r2 = d.dot(d);
                    if r2 < h2 {
                        f(j, d, r2);
                    }
                }
            }
        }
    }
}
