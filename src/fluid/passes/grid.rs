use super::{shader, source};
use crate::fluid::buffers::{FluidBuffers, FrameGpu, SimParamsGpu, StateGpu};
use crate::gpu::{ComputeKernel, Gpu, PrefixScan, Slot};

/// `fluid/grid.wgsl`, `gpu/scan.wgsl`, `fluid/grid_scatter.wgsl` and `fluid/grid_rank.wgsl`:
/// the neighbour grid by counting sort, stable within cells (by id), in four stages: count
/// (under PBF done by the predict instead), scan (two dispatches up to 4096 blocks of cells;
/// it leaves the counts zeroed for the next build), scatter (of the particles' indices and
/// ids only), rank. Reads particles `[cur]` and moves each once, into `[1 - cur]` sorted by
/// (cell, id): the caller then swaps the arrays. Under PBF the rank carries the substep's start
/// positions (the scratch array, in the order before the sort) into `prev` as well.
pub(crate) struct GridPass {
    count: ComputeKernel,
    scan: PrefixScan,
    scatter: ComputeKernel,
    rank: ComputeKernel,
    count_groups: [wgpu::BindGroup; 2],
    scatter_groups: [wgpu::BindGroup; 2],
    rank_groups: [wgpu::BindGroup; 2],
}

impl GridPass {
    /// The passes over `b`; with `carry` (PBF) the rank carries the start positions.
    pub(crate) fn new(gpu: &Gpu, b: &FluidBuffers, carry: bool) -> Self {
        let (r4, w4) = (Slot::read::<[f32; 4]>(), Slot::read_write::<[f32; 4]>());
        let (ru, wu) = (Slot::read::<u32>(), Slot::read_write::<u32>());
        let (params, state) = (
            Slot::uniform::<SimParamsGpu>(),
            Slot::read_write::<StateGpu>(),
        );
        let m = shader(gpu, "grid", source("grid"));
        let count = ComputeKernel::new(
            gpu,
            &m,
            "grid_count",
            &[params, state, r4, r4, wu, Slot::read_write::<[u32; 2]>()],
        );
        let count_groups = [0, 1].map(|c| {
            count.bind(
                gpu,
                &[
                    b.params.raw(),
                    b.state.raw(),
                    b.pos[c].raw(),
                    b.vel[c].raw(),
                    b.counts.raw(),
                    b.cellrank.raw(),
                ],
            )
        });
        let scan = PrefixScan::consuming(gpu, b.counts.raw(), b.cells.raw(), b.cells.len() as u32);
        let m = shader(gpu, "grid_scatter", source("grid_scatter"));
        let scatter = ComputeKernel::new(
            gpu,
            &m,
            "grid_scatter",
            &[Slot::read::<[u32; 2]>(), ru, ru, wu, wu],
        );
        let scatter_groups = [0, 1].map(|c| {
            scatter.bind(
                gpu,
                &[
                    b.cellrank.raw(),
                    b.cells.raw(),
                    b.ids[c].raw(),
                    b.keys.raw(),
                    b.origin.raw(),
                ],
            )
        });
        let m = shader(gpu, "grid_rank", source("grid_rank"));
        let mut slots = vec![params, ru, ru, ru, r4, r4, w4, w4, wu, state];
        let entry = match carry {
            false => "grid_rank",
            true => {
                slots.extend([r4, w4, Slot::uniform::<FrameGpu>()]);
                "grid_rank_carry"
            }
        };
        let rank = ComputeKernel::new(gpu, &m, entry, &slots);
        // From `[c]`, where the particles are before the sort, into `[1 - c]`.
        let rank_groups = [0, 1].map(|c| {
            let mut buffers = vec![
                b.params.raw(),
                b.cells.raw(),
                b.origin.raw(),
                b.keys.raw(),
                b.pos[c].raw(),
                b.vel[c].raw(),
                b.pos[1 - c].raw(),
                b.vel[1 - c].raw(),
                b.ids[1 - c].raw(),
                b.state.raw(),
            ];
            if carry {
                buffers.extend([b.scratch.raw(), b.prev.raw(), b.frame.raw()]);
            }
            rank.bind(gpu, &buffers)
        });
        Self {
            count,
            scan,
            scatter,
            rank,
            count_groups,
            scatter_groups,
            rank_groups,
        }
    }

    /// The cell of each particle with per-cell atomic counts (zero since the last scan).
    pub(crate) fn encode_count(&self, pass: &mut crate::gpu::PassCommands, cur: usize, upper: u32) {
        self.count.dispatch(pass, &self.count_groups[cur], upper);
    }

    /// Cell counts into cell starts, the counts zeroed.
    pub(crate) fn encode_scan(&self, pass: &mut crate::gpu::PassCommands) {
        self.scan.encode(pass);
    }

    /// The scattered order of the particles' indices and ids.
    pub(crate) fn encode_scatter(
        &self,
        pass: &mut crate::gpu::PassCommands,
        cur: usize,
        upper: u32,
    ) {
        self.scatter
            .dispatch(pass, &self.scatter_groups[cur], upper);
    }

    /// The stable order within cells: from `[cur]` into `[1 - cur]` sorted by (cell, id),
    /// the new count stored (by the first invocation: at least one runs), and under PBF the
    /// start positions carried.
    pub(crate) fn encode_stable(
        &self,
        pass: &mut crate::gpu::PassCommands,
        cur: usize,
        upper: u32,
    ) {
        self.rank
            .dispatch(pass, &self.rank_groups[cur], upper.max(1));
    }
}
