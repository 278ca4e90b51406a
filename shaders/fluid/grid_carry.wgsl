// Carries one more per-particle array through the counting sort, as grid_scatter and
// grid_permute move the particles: out[slots[cell_start[cell] + rank]] = in[i] (PBF: the
// substep's start positions).

@group(0) @binding(0) var<storage, read> cellrank: array<vec2<u32>>;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> carry_in: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> carry_out: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> slots: array<u32>;

@compute @workgroup_size(256)
fn grid_carry(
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
    carry_out[slots[cell_start[cr.x] + cr.y]] = carry_in[i];
}
