// Reorders particle data into cell order: dst = cell_start[cell] + rank, and origin[dst] = i,
// the particle's index before (grid_rank_carry follows it). Skipped entries (removed, or past
// the count) are dropped. Then grid_rank orders each cell by id and stores the new count.

@group(0) @binding(0) var<storage, read> cellrank: array<vec2<u32>>;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> pos_in: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> vel_in: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> id_in: array<u32>;
@group(0) @binding(5) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> vel_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> id_out: array<u32>;
@group(0) @binding(8) var<storage, read_write> origin: array<u32>;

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
    pos_out[dst] = pos_in[i];
    vel_out[dst] = vel_in[i];
    id_out[dst] = id_in[i];
    origin[dst] = i;
}
