// Zeroes the per-cell counts before grid_count (a dispatch, so the whole step stays in one
// compute pass).

@group(0) @binding(0) var<storage, read_write> cells: array<u32>;

@compute @workgroup_size(256)
fn grid_clear(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i < arrayLength(&cells) {
        cells[i] = 0u;
    }
}
