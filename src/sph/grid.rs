//! Uniform neighbour grid built by counting sort: CPU twin of the GPU `grid_*` passes.
//!
//! Cells are [`FluidParams::cell_size`] (just over h) in y and z and that over k =
//! [`FluidParams::grid_split`] in x, over the domain box, indexed x-fastest:
//! c = x + nx (y + ny z). Positions outside the box are clamped to the border cells. A
//! neighbour sweep visits the 3 x 3 rows of 2k + 1 cells about a particle's cell, each cut to
//! the cells the sphere of radius h about the particle touches ([`GridSpec::row_near`]).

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

    /// The cells `first..end` of the x-row through cell `c` offset by (dy, dz) that can hold
    /// a point within `sqrt(r2)` (at most the cell size) of `p` in cell `c`: none when the
    /// row's y-z slab lies that far or farther, else the cells over [x - r, x + r] with
    /// r = sqrt(r2 - e^2) (e the slab's distance), both with [`GridSpec::near_slack`] cells to
    /// spare, within the 2k + 1 cells about c. CPU twin of the WGSL prelude's `row_near`, the
    /// same f32 operations.
    pub fn row_near(&self, p: Vec3, c: [u32; 3], dy: i32, dz: i32, r2: f32) -> Option<(u32, u32)> {
        let [nx, ny, nz] = self.dims;
        let y = c[1] as i32 + dy;
        let z = c[2] as i32 + dz;
        if y < 0 || z < 0 || y >= ny as i32 || z >= nz as i32 {
            return None;
        }
        let scale = Vec3::new(self.inv_cell_x, self.inv_cell, self.inv_cell);
        let g =
            ((p - self.min) * scale).clamp(Vec3::ZERO, Vec3::new(nx as f32, ny as f32, nz as f32));
        let slack = self.near_slack();
        let gap = |g: f32, c: u32, d: i32| match d.signum() {
            1 => (c as i32 + d) as f32 - g,
            -1 => g - (c as i32 + d + 1) as f32,
            _ => 0.0,
        };
        let ey = (gap(g.y, c[1], dy) - slack).max(0.0) / self.inv_cell;
        let ez = (gap(g.z, c[2], dz) - slack).max(0.0) / self.inv_cell;
        let rest = r2 - ey * ey - ez * ez;
        if rest <= 0.0 {
            return None;
        }
        let reach = rest.sqrt() * self.inv_cell_x + slack;
        let k = self.split_x as i32;
        let x0 = ((g.x - reach).floor() as i32).max((c[0] as i32 - k).max(0));
        let x1 = ((g.x + reach).floor() as i32).min((c[0] as i32 + k).min(nx as i32 - 1));
        if x1 < x0 {
            return None;
        }
        let row = nx * (y as u32 + ny * z as u32);
        Some((row + x0 as u32, row + x1 as u32 + 1))
    }

    /// Slack of [`GridSpec::row_near`] (cells): 1e-3 of a cell for the pair distance's
    /// rounding and a few ulps of the largest cell coordinate for the cells'.
    pub fn near_slack(&self) -> f32 {
        let [nx, ny, nz] = self.dims;
        1e-3 + 4e-7 * nx.max(ny).max(nz) as f32
    }

    /// Linear cell index of `p`.
    pub fn index(&self, p: Vec3) -> u32 {
        self.cell_index(self.coords(p))
    }

    /// Linear index of cell coordinates c (x fastest, then y, then z).
    pub fn cell_index(&self, c: [u32; 3]) -> u32 {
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

    /// The sorted indices [lo, hi) that hold every candidate of a point at p: the cells from
    /// (x - k, y - 1, z - 1) to (x + k, y + 1, z + 1) about its cell, consecutive in the sorted
    /// order (the rows [`NeighbourGrid::for_each_neighbour`] visits lie within them).
    pub fn candidate_range(&self, p: Vec3) -> (u32, u32) {
        let (s, c) = (&self.spec, self.spec.coords(p));
        let k = s.split_x;
        let low = [
            c[0].saturating_sub(k),
            c[1].saturating_sub(1),
            c[2].saturating_sub(1),
        ];
        let high = [
            (c[0] + k).min(s.dims[0] - 1),
            (c[1] + 1).min(s.dims[1] - 1),
            (c[2] + 1).min(s.dims[2] - 1),
        ];
        let (a, b) = (s.cell_index(low) as usize, s.cell_index(high) as usize);
        (self.cell_start[a], self.cell_start[b + 1])
    }

    /// Calls `f(j, r_ij, r^2)` for every sorted index j with |p - x_j|^2 < h^2, where
    /// r_ij = p - x_j and `sorted` are the positions in sorted order. Includes p itself if it
    /// is one of the particles. Visits the same cells as the GPU passes: of the 3 x 3 rows of
    /// 2k + 1 cells about p's, those [`GridSpec::row_near`] keeps.
    pub fn for_each_neighbour(
        &self,
        sorted: &[Vec3],
        p: Vec3,
        h2: f32,
        mut f: impl FnMut(usize, Vec3, f32),
    ) {
        let c = self.spec.coords(p);
        for dz in -1..=1 {
            for dy in -1..=1 {
                let Some((first, end)) = self.spec.row_near(p, c, dy, dz, h2) else {
                    continue;
                };
                let a = self.cell_start[first as usize] as usize;
                let b = self.cell_start[end as usize] as usize;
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
