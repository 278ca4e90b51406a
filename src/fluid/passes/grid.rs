use super::{shader, source};
use crate::fluid::buffers::{FluidBuffers, SimParamsGpu, StateGpu};
use crate::gpu::{ComputeKernel, Gpu, PrefixScan, Slot};

/// `fluid/grid.wgsl`, `gpu/scan.wgsl`, `fluid/grid_scatter.wgsl`, `fluid/grid_rank.wgsl` and
/// `fluid/grid_permute.wgsl`: the neighbour grid by counting sort, stable within cells (by
/// id). Reads particles `[cur]`, scatters them into `[1 - cur]` and permutes them back into
/// `[cur]` sorted by (cell, id); under PBF the permutation carries the substep's start
/// positions (the scratch array, in the order before the sort) into `prev` as well.
pub(crate) struct GridPass {
    rank: ComputeKernel,
    permute: ComputeKernel,
    rank_groups: [wgpu::BindGroup; 2],
    permute_groups: [wgpu::BindGroup; 2],
    clear: ComputeKernel,
    clear_group: wgpu::BindGroup,
    count: ComputeKernel,
    scatter: ComputeKernel,
    scan: PrefixScan,
    count_groups: [wgpu::BindGroup; 2],
    scatter_groups: [wgpu::BindGroup; 2],
    cells: u32,
}

impl GridPass {
    /// The passes over `b`; with `carry` (PBF) the permutation carries the start positions.
    pub(crate) fn new(gpu: &Gpu, b: &FluidBuffers, carry: bool) -> Self {
        let (r4, w4) = (Slot::read::<[f32; 4]>(), Slot::read_write::<[f32; 4]>());
        let (ru, wu) = (Slot::read::<u32>(), Slot::read_write::<u32>());
        let m = shader(gpu, "grid", source("grid"));
        let count = ComputeKernel::new(
            gpu,
            &m,
            "grid_count",
            &[
                Slot::uniform::<SimParamsGpu>(),
                Slot::read_write::<StateGpu>(),
                r4,
                r4,
                wu,
                Slot::read_write::<[u32; 2]>(),
            ],
        );
        let m = shader(gpu, "grid_scatter", source("grid_scatter"));
        let scatter = ComputeKernel::new(
            gpu,
            &m,
            "grid_scatter",
            &[Slot::read::<[u32; 2]>(), ru, r4, r4, ru, w4, w4, wu],
        );
        let count_groups = [0, 1].map(|c| {
            count.bind(
                gpu,
                &[
                    b.params.raw(),
                    b.state.raw(),
                    b.pos[c].raw(),
                    b.vel[c].raw(),
                    b.cells.raw(),
                    b.cellrank.raw(),
                ],
            )
        });
        let scatter_groups = [0, 1].map(|c| {
            scatter.bind(
                gpu,
                &[
                    b.cellrank.raw(),
                    b.cells.raw(),
                    b.pos[c].raw(),
                    b.vel[c].raw(),
                    b.ids[c].raw(),
                    b.pos[1 - c].raw(),
                    b.vel[1 - c].raw(),
                    b.ids[1 - c].raw(),
                ],
            )
        });
        let m = shader(gpu, "grid_rank", source("grid_rank"));
        let rank = ComputeKernel::new(
            gpu,
            &m,
            "grid_rank",
            &[
                Slot::uniform::<SimParamsGpu>(),
                ru,
                r4,
                ru,
                wu,
                Slot::read_write::<StateGpu>(),
            ],
        );
        let m = shader(gpu, "grid_permute", source("grid_permute"));
        let mut slots = vec![ru, ru, r4, r4, ru, w4, w4, wu];
        let entry = match carry {
            false => "grid_permute",
            true => {
                slots.extend([Slot::read::<[u32; 2]>(), r4, w4]);
                "grid_permute_carry"
            }
        };
        let permute = ComputeKernel::new(gpu, &m, entry, &slots);
        // After the scatter from `[c]` the particles are in `[1 - c]`.
        let rank_groups = [0, 1].map(|c| {
            rank.bind(
                gpu,
                &[
                    b.params.raw(),
                    b.cells.raw(),
                    b.pos[1 - c].raw(),
                    b.ids[1 - c].raw(),
                    b.slots.raw(),
                    b.state.raw(),
                ],
            )
        });
        let permute_groups = [0, 1].map(|c| {
            let mut buffers = vec![
                b.cells.raw(),
                b.slots.raw(),
                b.pos[1 - c].raw(),
                b.vel[1 - c].raw(),
                b.ids[1 - c].raw(),
                b.pos[c].raw(),
                b.vel[c].raw(),
                b.ids[c].raw(),
            ];
            if carry {
                buffers.extend([b.cellrank.raw(), b.scratch.raw(), b.prev.raw()]);
            }
            permute.bind(gpu, &buffers)
        });
        let m = shader(gpu, "grid_clear", source("grid_clear"));
        let clear = ComputeKernel::new(gpu, &m, "grid_clear", &[wu]);
        let clear_group = clear.bind(gpu, &[b.cells.raw()]);
        let scan = PrefixScan::new(gpu, b.cells.raw(), b.cells.len() as u32);
        Self {
            rank,
            permute,
            rank_groups,
            permute_groups,
            clear,
            clear_group,
            count,
            scatter,
            scan,
            count_groups,
            scatter_groups,
            cells: b.cells.len() as u32,
        }
    }

    /// Zeroes the cell counts, then the cell of each particle with per-cell atomic counts.
    pub(crate) fn encode_count(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32) {
        self.clear.dispatch(pass, &self.clear_group, self.cells);
        self.count.dispatch(pass, &self.count_groups[cur], upper);
    }

    /// Cell counts into cell starts.
    pub(crate) fn encode_scan(&self, pass: &mut wgpu::ComputePass<'_>) {
        self.scan.encode(pass);
    }

    /// Reorder into `[1 - cur]`.
    pub(crate) fn encode_scatter(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32) {
        self.scatter
            .dispatch(pass, &self.scatter_groups[cur], upper);
    }

    /// The stable order within cells: from `[1 - cur]` back into `[cur]` sorted by (cell, id),
    /// the new count stored (by the rank's first invocation: at least one runs), and under PBF
    /// the start positions carried.
    pub(crate) fn encode_stable(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32) {
        self.rank
            .dispatch(pass, &self.rank_groups[cur], upper.max(1));
        self.permute
            .dispatch(pass, &self.permute_groups[cur], upper);
    }
}
