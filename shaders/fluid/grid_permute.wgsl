// Moves each particle from its scattered slot k to its stable slot slots[k] (grid_rank.wgsl).

@group(0) @binding(0) var<storage, read> cell_start: array<u32>;
@group(0) @binding(1) var<storage, read> slots: array<u32>;
@group(0) @binding(2) var<storage, read> pos_in: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> vel_in: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> id_in: array<u32>;
@group(0) @binding(5) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> vel_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> id_out: array<u32>;

@compute @workgroup_size(256)
fn grid_permute(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let k = linear_id(wid, nwg, lid);
    if k >= cell_start[arrayLength(&cell_start) - 1u] {
        return;
    }
    let d = slots[k];
    pos_out[d] = pos_in[k];
    vel_out[d] = vel_in[k];
    id_out[d] = id_in[k];
}
