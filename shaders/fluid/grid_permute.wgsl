// Moves each particle from its scattered slot k to its stable slot slots[k] (grid_rank.wgsl).
// Under PBF (`grid_permute_carry`) the same invocations carry one more per-particle array
// through the sort, the substep's start positions: out[slots[cell_start[cell] + rank]] = in[i]
// for the particle i that grid_scatter placed at rank `rank` of its cell.

@group(0) @binding(0) var<storage, read> cell_start: array<u32>;
@group(0) @binding(1) var<storage, read> slots: array<u32>;
@group(0) @binding(2) var<storage, read> pos_in: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> vel_in: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> id_in: array<u32>;
@group(0) @binding(5) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> vel_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> id_out: array<u32>;

// Scattered slot k to its stable slot.
fn permute(k: u32) {
    if k >= cell_start[arrayLength(&cell_start) - 1u] {
        return;
    }
    let d = slots[k];
    pos_out[d] = pos_in[k];
    vel_out[d] = vel_in[k];
    id_out[d] = id_in[k];
}

@compute @workgroup_size(256)
fn grid_permute(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    permute(linear_id(wid, nwg, lid));
}

@group(0) @binding(8) var<storage, read> cellrank: array<vec2<u32>>;
@group(0) @binding(9) var<storage, read> carry_in: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read_write> carry_out: array<vec4<f32>>;

@compute @workgroup_size(256)
fn grid_permute_carry(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let t = linear_id(wid, nwg, lid);
    permute(t);
    if t < arrayLength(&cellrank) {
        let cr = cellrank[t];
        if cr.x != SKIP {
            carry_out[slots[cell_start[cr.x] + cr.y]] = carry_in[t];
        }
    }
}
