// Stable order within cells, for determinism: after grid_scatter (which places particles within
// a cell in the order of its atomics, different from run to run), the final slot of each
// particle is its cell's start plus the number of particles in the cell with a smaller id (ids
// are unique), so the arrays end sorted by (cell, id) whatever the atomics did. Then
// grid_permute moves the particles there. CPU twin: `sph::grid::NeighbourGrid::build` on
// particles in id order (a stable counting sort). The first invocation also stores the new
// count (the sorted arrays now hold cell_start[num_cells] particles, none flagged).

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> ids: array<u32>;
@group(0) @binding(4) var<storage, read_write> slots: array<u32>;
@group(0) @binding(5) var<storage, read_write> state: SimState;

@compute @workgroup_size(256)
fn grid_rank(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let k = linear_id(wid, nwg, lid);
    if k == 0u {
        atomicStore(&state.count, cell_start[P.num_cells]);
        atomicStore(&state.pending, 0u);
    }
    if k >= cell_start[P.num_cells] {
        return;
    }
    let c = cell_index(cell_coords(pos[k].xyz, P), P);
    let a = cell_start[c];
    let me = ids[k];
    var r = 0u;
    for (var j = a; j < cell_start[c + 1u]; j++) {
        r += select(0u, 1u, ids[j] < me);
    }
    slots[k] = a + r;
}
