// Stable order within cells, for determinism: grid_scatter placed the particles' indices
// within a cell in the order of its atomics (different from run to run); the final slot of
// scattered entry k is its cell's start plus the number of entries in the cell with a smaller
// id (ids are unique), so the arrays end sorted by (cell, id) whatever the atomics did. The
// same invocation moves the particle there from where it was before the sort, from `[cur]`
// into `[1 - cur]` (the particle arrays swap after the grid): out[slot] = in[origin[k]].
// Under PBF (`grid_rank_carry`) it also carries the substep's start positions, in the order
// before the sort, the same way. CPU twin: `sph::grid::NeighbourGrid::build` on particles in
// id order (a stable counting sort). The first invocation also stores the new count (the
// sorted arrays now hold cell_start[num_cells] particles, none flagged).

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> origin: array<u32>;
@group(0) @binding(3) var<storage, read> keys: array<u32>;
@group(0) @binding(4) var<storage, read> pos_in: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> vel_in: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> vel_out: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> id_out: array<u32>;
@group(0) @binding(9) var<storage, read_write> state: SimState;

// The stable slot of scattered entry k (k < the count), after its particle (at index o before
// the sort) has moved there.
fn place(k: u32, o: u32) -> u32 {
    let x = pos_in[o];
    let c = cell_index(cell_coords(x.xyz, P), P);
    let a = cell_start[c];
    let me = keys[k];
    var r = 0u;
    for (var j = a; j < cell_start[c + 1u]; j++) {
        r += select(0u, 1u, keys[j] < me);
    }
    let d = a + r;
    pos_out[d] = x;
    vel_out[d] = vel_in[o];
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
        place(k, origin[k]);
    }
}

@group(0) @binding(10) var<storage, read> carry_in: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> carry_out: array<vec4<f32>>;
@group(0) @binding(12) var<uniform> F: FrameParams;

@compute @workgroup_size(256)
fn grid_rank_carry(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let k = linear_id(wid, nwg, lid);
    if k == 0u {
        // Under PBF the substep's plan (plan_rule.wgsl): pbf_predict took its dt.
        commit_plan();
    }
    if counted(k) {
        let o = origin[k];
        carry_out[place(k, o)] = carry_in[o];
    }
}
