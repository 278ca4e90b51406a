// The counting sort's scatter, of indices only: scattered slot dst = cell_start[cell] + rank
// gets origin[dst] = i, the particle's index before the sort, and keys[dst] = its id. The
// particles themselves stay where they are: grid_rank orders each cell by id and moves each
// particle once, from its origin to its final slot. Skipped entries (removed, or past the
// count) are dropped.

@group(0) @binding(0) var<storage, read> cellrank: array<vec2<u32>>;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> id_in: array<u32>;
@group(0) @binding(3) var<storage, read_write> keys: array<u32>;
@group(0) @binding(4) var<storage, read_write> origin: array<u32>;

@compute @workgroup_size(256)
fn grid_scatter(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= arrayLength(&cellrank) {
        return;
    }
    let cr = cellrank[i];
    if cr.x == SKIP {
        return;
    }
    let dst = cell_start[cr.x] + cr.y;
    keys[dst] = id_in[i];
    origin[dst] = i;
}
