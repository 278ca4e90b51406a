//! GPU exclusive prefix scan over a `u32` buffer (used by the neighbour grid's counting sort
//! and reusable by any compaction). CPU twin: [`crate::sph::grid::exclusive_scan`].

use super::{ComputeKernel, Gpu, GpuArray, Slot, WORKGROUP, kernel::shader_module};

const BLOCK: u64 = 1024;
/// Most blocks of a scan done in two dispatches: scan the blocks, then add to each the sum of
/// the block totals before it (`add_offsets_reduced`). Past this, the totals are scanned by
/// further levels.
const TOP: u64 = 4096;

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
    /// The consuming scan's first level (`scan_consume`).
    first: bool,
    scan: wgpu::BindGroup,
    add: Option<wgpu::BindGroup>,
    _params: wgpu::Buffer,
}

/// Exclusive scan of the first `n` elements of a buffer, in place or into another
/// ([`PrefixScan::consuming`]): `out[i] = sum_{j<i} in[j]`. Sums wrap modulo 2^32 (callers
/// keep totals below that).
pub struct PrefixScan {
    scan_blocks: ComputeKernel,
    add_offsets: ComputeKernel,
    consume: Option<ComputeKernel>,
    levels: Vec<Level>,
    _sums: Vec<GpuArray<u32>>,
}

impl PrefixScan {
    /// Prepares the levels for `n` elements of `data` (a STORAGE buffer of at least n u32).
    pub fn new(gpu: &Gpu, data: &wgpu::Buffer, n: u32) -> Self {
        Self::build(gpu, data, None, n)
    }

    /// A scan of the first `n` elements of `src` into `dst` (both STORAGE buffers of at least
    /// n u32) that leaves `src` zeroed: counts scanned into offsets, ready for the next
    /// counting pass with no clear.
    pub fn consuming(gpu: &Gpu, src: &wgpu::Buffer, dst: &wgpu::Buffer, n: u32) -> Self {
        Self::build(gpu, src, Some(dst), n)
    }

    fn build(gpu: &Gpu, data: &wgpu::Buffer, out: Option<&wgpu::Buffer>, n: u32) -> Self {
        let module = shader_module(gpu, "scan", &[SOURCE]);
        let b = [
            Slot::uniform::<ScanParams>(),
            Slot::read_write::<u32>(),
            Slot::read_write::<u32>(),
        ];
        let scan_blocks = ComputeKernel::new(gpu, &module, "scan_blocks", &b);
        let add_offsets = ComputeKernel::new(gpu, &module, "add_offsets", &b);
        let add_reduced = ComputeKernel::new(gpu, &module, "add_offsets_reduced", &b);
        let consume = out.map(|_| {
            let slots = [b[0], b[1], b[2], Slot::read_write::<u32>()];
            ComputeKernel::new(gpu, &module, "scan_consume", &slots)
        });
        let mut sizes = vec![n.max(1) as u64];
        // Two dispatches up to TOP blocks; else a hierarchy of levels.
        let reduced = (2..=TOP).contains(&sizes[0].div_ceil(BLOCK));
        while !reduced && *sizes.last().unwrap() > BLOCK {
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
            let sum = &sums[i].buffer;
            // Level 0 of a consuming scan reads `data` and leaves its offsets in `out`.
            let (scan, d) = match (i, out, &consume) {
                (0, Some(o), Some(k)) => (k.bind(gpu, &[&params.buffer, data, sum, o]), o),
                _ => {
                    let d = if i == 0 { data } else { &sums[i - 1].buffer };
                    (scan_blocks.bind(gpu, &[&params.buffer, d, sum]), d)
                }
            };
            let add = if reduced {
                Some(add_reduced.bind(gpu, &[&params.buffer, d, sum]))
            } else {
                (i + 1 < sizes.len()).then(|| add_offsets.bind(gpu, &[&params.buffer, d, sum]))
            };
            levels.push(Level {
                n: s as u32,
                first: i == 0 && out.is_some(),
                scan,
                add,
                _params: params.buffer,
            });
        }
        Self {
            scan_blocks,
            add_offsets: if reduced { add_reduced } else { add_offsets },
            consume,
            levels,
            _sums: sums,
        }
    }

    /// Records the scan into `pass`.
    pub fn encode(&self, pass: &mut crate::gpu::PassCommands) {
        let threads = |n: u32| (n as u64).div_ceil(BLOCK) as u32 * WORKGROUP;
        for l in &self.levels {
            let k = match (&self.consume, l.first) {
                (Some(c), true) => c,
                _ => &self.scan_blocks,
            };
            k.dispatch(pass, &l.scan, threads(l.n));
        }
        for l in self.levels.iter().rev() {
            if let Some(add) = &l.add {
                self.add_offsets.dispatch(pass, add, threads(l.n));
            }
        }
    }

    /// Number of hierarchy levels: 1 up to 4096 blocks of 1024 (one dispatch up to one block,
    /// two above), else one more for each factor of 1024.
    pub fn levels(&self) -> usize {
        self.levels.len()
    }
}
