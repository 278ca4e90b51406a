// Stable order within cells, for determinism: grid_scatter placed the particles within a cell
// in the order of its atomics (different from run to run); the final slot of scattered
// particle k is its cell's start plus the number of particles in the cell with a smaller id
// (ids are unique), so the arrays end sorted by (cell, id) whatever the atomics did. The same
// invocation moves the particle there, from `[1 - cur]` back into `[cur]`. Under PBF
// (`grid_rank_carry`) it also carries the substep's start positions, still in the order before
// the sort, through the sort: out[slot] = in[origin[k]], origin[k] the particle's index before
// grid_scatter. CPU twin: `sph::grid::NeighbourGrid::build` on particles in id order (a stable
// counting sort). The first invocation also stores the new count (the sorted arrays now hold
// cell_start[num_cells] particles, none flagged).

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> pos_in: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> vel_in: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> id_in: array<u32>;
@group(0) @binding(5) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> vel_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> id_out: array<u32>;
@group(0) @binding(8) var<storage, read_write> state: SimState;

// The stable slot of scattered particle k (k < the count), after it has moved there.
fn place(k: u32) -> u32 {
    let x = pos_in[k];
    let c = cell_index(cell_coords(x.xyz, P), P);
    let a = cell_start[c];
    let me = id_in[k];
    var r = 0u;
    for (var j = a; j < cell_start[c + 1u]; j++) {
        r += select(0u, 1u, id_in[j] < me);
    }
    let d = a + r;
    pos_out[d] = x;
    vel_out[d] = vel_in[k];
    id_out[d] = me;
    return d;
}

// The new count, by the first invocation (at least one runs), and whether k holds a particle.
fn counted(k: u32) -> bool {
    let n = cell_start[P.num_cells];
    if k == 0u {
        atomicStore(&state.count, n);
        atomicStore(&state.pending, 0u);
    }
    return k < n;
}

@compute @workgroup_size(256)
fn grid_rank(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let k = linear_id(wid, nwg, lid);
    if counted(k) {
        place(k);
    }
}

@group(0) @binding(9) var<storage, read> origin: array<u32>;
@group(0) @binding(10) var<storage, read> carry_in: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> carry_out: array<vec4<f32>>;

@compute @workgroup_size(256)
fn grid_rank_carry(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let k = linear_id(wid, nwg, lid);
    if counted(k) {
        carry_out[place(k)] = carry_in[origin[k]];
    }
}
