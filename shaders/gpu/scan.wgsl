// Exclusive prefix scan of u32 (Blelloch-style in three kernels, hierarchical over levels):
// scan_blocks scans 1024 elements per workgroup and writes each block's total to `sums`;
// after `sums` has itself been scanned, add_offsets adds each block's offset back.
// scan_consume is the first level of a scan from one buffer into another that zeroes the
// source as it reads it.

struct ScanParams {
    n: u32,
    _p0: u32,
    _p1: u32,
    _p2: u32,
}

@group(0) @binding(0) var<uniform> sp: ScanParams;
@group(0) @binding(1) var<storage, read_write> data: array<u32>;
@group(0) @binding(2) var<storage, read_write> sums: array<u32>;
// `scan_consume`'s output: data is scanned into it and left zeroed (counts ready for the next
// counting pass without a clear).
@group(0) @binding(3) var<storage, read_write> out: array<u32>;

const SCAN_PER_THREAD: u32 = 4u;
const SCAN_BLOCK: u32 = 1024u;
var<workgroup> tmp: array<u32, 256>;

// This workgroup's block, or none past the last (uniform across the workgroup).
fn block_of(wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    let block = wid.y * nwg.x + wid.x;
    if block >= (sp.n + SCAN_BLOCK - 1u) / SCAN_BLOCK {
        return SKIP_BLOCK;
    }
    return block;
}

const SKIP_BLOCK: u32 = 0xffffffffu;

// The exclusive offset of invocation `lid` among the workgroup's totals (Hillis-Steele in
// workgroup memory); the block's sum is left in tmp[255]. Called in uniform control flow.
fn workgroup_offset(lid: u32, total: u32) -> u32 {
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
    return tmp[lid] - total;
}

// In-thread exclusive prefix of the thread's four elements x; returns their total.
fn thread_prefix(x: ptr<function, array<u32, 4>>) -> u32 {
    var total = 0u;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        let v = (*x)[k];
        (*x)[k] = total;
        total += v;
    }
    return total;
}

@compute @workgroup_size(256)
fn scan_blocks(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let block = block_of(wid, nwg);
    if block == SKIP_BLOCK {
        return;
    }
    let base = block * SCAN_BLOCK + lid * SCAN_PER_THREAD;
    var v: array<u32, 4>;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        if base + k < sp.n {
            v[k] = data[base + k];
        }
    }
    let excl = workgroup_offset(lid, thread_prefix(&v));
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        if base + k < sp.n {
            data[base + k] = excl + v[k];
        }
    }
    if lid == 255u {
        sums[block] = tmp[255];
    }
}

// As `scan_blocks`, from `data` into `out`, zeroing `data`.
@compute @workgroup_size(256)
fn scan_consume(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let block = block_of(wid, nwg);
    if block == SKIP_BLOCK {
        return;
    }
    let base = block * SCAN_BLOCK + lid * SCAN_PER_THREAD;
    var v: array<u32, 4>;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        if base + k < sp.n {
            v[k] = data[base + k];
            data[base + k] = 0u;
        }
    }
    let excl = workgroup_offset(lid, thread_prefix(&v));
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        if base + k < sp.n {
            out[base + k] = excl + v[k];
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
    let block = block_of(wid, nwg);
    if block == SKIP_BLOCK {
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

// Level 0's offsets where its blocks are few (at most SCAN_TOP, `gpu::scan`): each workgroup
// sums the totals of the blocks before its own itself (sums[0..block), at most 16 loads an
// invocation, then a tree in workgroup memory), instead of a scan of the totals between: one
// dispatch fewer. The sums are integers, so the order of the additions does not matter.
@compute @workgroup_size(256)
fn add_offsets_reduced(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let block = block_of(wid, nwg);
    if block == SKIP_BLOCK {
        return;
    }
    var s = 0u;
    for (var b = lid; b < block; b += 256u) {
        s += sums[b];
    }
    tmp[lid] = s;
    workgroupBarrier();
    for (var off = 128u; off > 0u; off >>= 1u) {
        if lid < off {
            tmp[lid] += tmp[lid + off];
        }
        workgroupBarrier();
    }
    let add = tmp[0];
    let base = block * SCAN_BLOCK + lid * SCAN_PER_THREAD;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        let i = base + k;
        if i < sp.n {
            data[i] += add;
        }
    }
}
