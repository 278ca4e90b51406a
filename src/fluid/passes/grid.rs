use crate::fluid::buffers::FluidBuffers;
use crate::gpu::{Binding, ComputeKernel, Gpu, PrefixScan, shader_module};

/// `grid.wgsl` + `scan.wgsl` + `grid_scatter.wgsl` + `grid_commit.wgsl`: the neighbour grid
/// by counting sort. Reads particles `[cur]`, writes them sorted into `[1 - cur]`.
pub struct GridPass {
    clear: ComputeKernel,
    clear_group: wgpu::BindGroup,
    count: ComputeKernel,
    scatter: ComputeKernel,
    commit: ComputeKernel,
    pub scan: PrefixScan,
    count_groups: [wgpu::BindGroup; 2],
    scatter_groups: [wgpu::BindGroup; 2],
    commit_group: wgpu::BindGroup,
    cells: u32,
}

impl GridPass {
    pub fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        use Binding::*;
        let m = shader_module(gpu, "grid", include_str!("../../../shaders/grid.wgsl"));
        let count = ComputeKernel::new(
            gpu,
            &m,
            "grid_count",
            &[Uniform, ReadWrite, ReadOnly, ReadOnly, ReadWrite, ReadWrite],
        );
        let m = shader_module(
            gpu,
            "grid_scatter",
            include_str!("../../../shaders/grid_scatter.wgsl"),
        );
        let scatter = ComputeKernel::new(
            gpu,
            &m,
            "grid_scatter",
            &[
                ReadOnly, ReadOnly, ReadOnly, ReadOnly, ReadOnly, ReadWrite, ReadWrite, ReadWrite,
            ],
        );
        let m = shader_module(
            gpu,
            "grid_commit",
            include_str!("../../../shaders/grid_commit.wgsl"),
        );
        let commit = ComputeKernel::new(gpu, &m, "grid_commit", &[ReadWrite, ReadOnly]);
        let count_groups = [0, 1].map(|c| {
            count.bind(
                gpu,
                &[
                    &b.params.buffer,
                    &b.state.buffer,
                    &b.pos[c].buffer,
                    &b.vel[c].buffer,
                    &b.cells.buffer,
                    &b.cellrank.buffer,
                ],
            )
        });
        let scatter_groups = [0, 1].map(|c| {
            scatter.bind(
                gpu,
                &[
                    &b.cellrank.buffer,
                    &b.cells.buffer,
                    &b.pos[c].buffer,
                    &b.vel[c].buffer,
                    &b.ids[c].buffer,
                    &b.pos[1 - c].buffer,
                    &b.vel[1 - c].buffer,
                    &b.ids[1 - c].buffer,
                ],
            )
        });
        let commit_group = commit.bind(gpu, &[&b.state.buffer, &b.cells.buffer]);
        let m = shader_module(
            gpu,
            "grid_clear",
            include_str!("../../../shaders/grid_clear.wgsl"),
        );
        let clear = ComputeKernel::new(gpu, &m, "grid_clear", &[ReadWrite]);
        let clear_group = clear.bind(gpu, &[&b.cells.buffer]);
        let scan = PrefixScan::new(gpu, &b.cells.buffer, b.cells.len() as u32);
        Self {
            clear,
            clear_group,
            count,
            scatter,
            commit,
            scan,
            count_groups,
            scatter_groups,
            commit_group,
            cells: b.cells.len() as u32,
        }
    }

    /// Zeroes the cell counts.
    pub fn encode_clear(&self, pass: &mut wgpu::ComputePass<'_>) {
        self.clear.dispatch(pass, &self.clear_group, self.cells);
    }

    /// Cell of each particle with per-cell atomic counts (cells must be zeroed first).
    pub fn encode_count(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32) {
        self.count.dispatch(pass, &self.count_groups[cur], upper);
    }

    /// Reorder into `[1 - cur]` and store the new count.
    pub fn encode_scatter(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32) {
        self.scatter
            .dispatch(pass, &self.scatter_groups[cur], upper);
        pass.set_pipeline(&self.commit.pipeline);
        pass.set_bind_group(0, &self.commit_group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
    }
}
