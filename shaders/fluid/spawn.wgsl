// Appends uploaded particles after the current count (atomic slot per particle). The upload
// arrays are reused between spawns: `batch.count` says how many of their entries are new.

struct SpawnBatch {
    count: u32,
    _b0: u32,
    _b1: u32,
    _b2: u32,
}

@group(0) @binding(8) var<uniform> batch: SpawnBatch;
@group(0) @binding(0) var<storage, read_write> state: SimState;
@group(0) @binding(1) var<storage, read> src_pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> src_vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> src_id: array<u32>;
@group(0) @binding(4) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> ids: array<u32>;
@group(0) @binding(7) var<storage, read_write> density: array<f32>;

@compute @workgroup_size(256)
fn spawn(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= batch.count {
        return;
    }
    let k = atomicAdd(&state.count, 1u);
    if k >= arrayLength(&ids) {
        atomicSub(&state.count, 1u);
        return;
    }
    pos[k] = vec4<f32>(src_pos[i].xyz, FLAG_ALIVE);
    vel[k] = vec4<f32>(src_vel[i].xyz, 0.0);
    ids[k] = src_id[i];
    density[k] = 0.0;
}
