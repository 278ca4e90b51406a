// Neighbour grid by counting sort: grid_count (cell of each particle, quarantine of
// non-finite ones, per-cell counts with atomics), then a prefix scan of the counts into the
// cell starts that leaves the counts zeroed for the next build (scan.wgsl, `scan_consume`),
// then grid_scatter (reorder particle data by cell); grid_rank stores the new count.
// CPU twin: `sph::grid::NeighbourGrid::build`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read_write> state: SimState;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read_write> cellrank: array<vec2<u32>>;

@compute @workgroup_size(256)
fn grid_count(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= arrayLength(&cellrank) {
        return;
    }
    var c = SKIP;
    if i < atomicLoad(&state.count) {
        c = grid_cell_of(pos[i], vel[i].xyz, P);
    }
    count_in_cell(i, c);
}

// Particle i into cell c's count (rank = its order among the cell's atomics), or out of the
// sort (SKIP, NON_FINITE_CELL: the latter counted as removed). pbf_predict.wgsl has the same
// over its own bindings.
fn count_in_cell(i: u32, c: u32) {
    if c == NON_FINITE_CELL {
        atomicAdd(&state.removed_non_finite, 1u);
    }
    if c >= NON_FINITE_CELL {
        cellrank[i] = vec2<u32>(SKIP, 0u);
    } else {
        cellrank[i] = vec2<u32>(c, atomicAdd(&cell_count[c], 1u));
    }
}
