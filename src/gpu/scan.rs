//! GPU exclusive prefix scan over a `u32` buffer (used by the neighbour grid's counting sort
//! and reusable by any compaction). CPU twin: [`crate::sph::grid::exclusive_scan`].

use super::{ComputeKernel, Gpu, GpuArray, Slot, WORKGROUP, kernel::shader_module};

const BLOCK: u64 = 1024;

/// `ScanParams` of `shaders/gpu/scan.wgsl` (uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct ScanParams {
    pub(crate) n: u32,
    pub(crate) _pad: [u32; 3],
}

/// `shaders/gpu/scan.wgsl`.
pub(crate) const SOURCE: &str = include_str!("../../shaders/gpu/scan.wgsl");

/// Elements one scan workgroup covers (`SCAN_BLOCK` of the shader).
#[cfg(test)]
pub(crate) const SCAN_BLOCK: u64 = BLOCK;

struct Level {
    n: u32,
    scan: wgpu::BindGroup,
    add: Option<wgpu::BindGroup>,
    _params: wgpu::Buffer,
}

/// In-place exclusive scan of the first `n` elements of a buffer: `out[i] = sum_{j<i} in[j]`.
/// Sums wrap modulo 2^32 (callers keep totals below that).
pub struct PrefixScan {
    scan_blocks: ComputeKernel,
    add_offsets: ComputeKernel,
    levels: Vec<Level>,
    _sums: Vec<GpuArray<u32>>,
}

impl PrefixScan {
    /// Prepares the levels for `n` elements of `data` (a STORAGE buffer of at least n u32).
    pub fn new(gpu: &Gpu, data: &wgpu::Buffer, n: u32) -> Self {
        let module = shader_module(gpu, "scan", &[SOURCE]);
        let b = [
            Slot::uniform::<ScanParams>(),
            Slot::read_write::<u32>(),
            Slot::read_write::<u32>(),
        ];
        let scan_blocks = ComputeKernel::new(gpu, &module, "scan_blocks", &b);
        let add_offsets = ComputeKernel::new(gpu, &module, "add_offsets", &b);
        let mut sizes = vec![n.max(1) as u64];
        while *sizes.last().unwrap() > BLOCK {
            sizes.push(sizes.last().unwrap().div_ceil(BLOCK));
        }
        // sums[i] holds the block totals of level i; the top level's go to a 1-element sink.
        let sums: Vec<GpuArray<u32>> = sizes
            .iter()
            .map(|&s| {
                GpuArray::new(
                    gpu,
                    "scan sums",
                    s.div_ceil(BLOCK),
                    wgpu::BufferUsages::empty(),
                )
            })
            .collect();
        let mut levels = Vec::new();
        for (i, &s) in sizes.iter().enumerate() {
            let params = GpuArray::from_slice(
                gpu,
                "scan params",
                &[ScanParams {
                    n: s as u32,
                    _pad: [0; 3],
                }],
                wgpu::BufferUsages::UNIFORM,
            );
            let d = if i == 0 { data } else { &sums[i - 1].buffer };
            let scan = scan_blocks.bind(gpu, &[&params.buffer, d, &sums[i].buffer]);
            let add = (i + 1 < sizes.len())
                .then(|| add_offsets.bind(gpu, &[&params.buffer, d, &sums[i].buffer]));
            levels.push(Level {
                n: s as u32,
                scan,
                add,
                _params: params.buffer,
            });
        }
        Self {
            scan_blocks,
            add_offsets,
            levels,
            _sums: sums,
        }
    }

    /// Records the scan into `pass`.
    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>) {
        let threads = |n: u32| (n as u64).div_ceil(BLOCK) as u32 * WORKGROUP;
        for l in &self.levels {
            self.scan_blocks.dispatch(pass, &l.scan, threads(l.n));
        }
        for l in self.levels.iter().rev() {
            if let Some(add) = &l.add {
                self.add_offsets.dispatch(pass, add, threads(l.n));
            }
        }
    }

    /// Number of hierarchy levels (1 up to 1024 elements, 2 up to 2^20, ...).
    pub fn levels(&self) -> usize {
        self.levels.len()
    }
}
