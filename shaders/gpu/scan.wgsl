// Exclusive prefix scan of u32 (Blelloch-style in three kernels, hierarchical over levels):
// scan_blocks scans 1024 elements per workgroup and writes each block's total to `sums`;
// after `sums` has itself been scanned, add_offsets adds each block's offset back.

struct ScanParams {
    n: u32,
    _p0: u32,
    _p1: u32,
    _p2: u32,
}

@group(0) @binding(0) var<uniform> sp: ScanParams;
@group(0) @binding(1) var<storage, read_write> data: array<u32>;
@group(0) @binding(2) var<storage, read_write> sums: array<u32>;

const SCAN_PER_THREAD: u32 = 4u;
const SCAN_BLOCK: u32 = 1024u;
var<workgroup> tmp: array<u32, 256>;

@compute @workgroup_size(256)
fn scan_blocks(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let block = wid.y * nwg.x + wid.x;
    let nblocks = (sp.n + SCAN_BLOCK - 1u) / SCAN_BLOCK;
    if block >= nblocks {
        return; // uniform across the workgroup
    }
    let base = block * SCAN_BLOCK + lid * SCAN_PER_THREAD;
    var v: array<u32, 4>;
    var total = 0u;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        let i = base + k;
        var x = 0u;
        if i < sp.n {
            x = data[i];
        }
        v[k] = total;
        total += x;
    }
    tmp[lid] = total;
    workgroupBarrier();
    for (var off = 1u; off < 256u; off <<= 1u) {
        var t = 0u;
        if lid >= off {
            t = tmp[lid - off];
        }
        workgroupBarrier();
        tmp[lid] += t;
        workgroupBarrier();
    }
    let excl = tmp[lid] - total;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        let i = base + k;
        if i < sp.n {
            data[i] = excl + v[k];
        }
    }
    if lid == 255u {
        sums[block] = tmp[255];
    }
}

@compute @workgroup_size(256)
fn add_offsets(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let block = wid.y * nwg.x + wid.x;
    let nblocks = (sp.n + SCAN_BLOCK - 1u) / SCAN_BLOCK;
    if block >= nblocks {
        return;
    }
    let add = sums[block];
    let base = block * SCAN_BLOCK + lid * SCAN_PER_THREAD;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        let i = base + k;
        if i < sp.n {
            data[i] += add;
        }
    }
}
