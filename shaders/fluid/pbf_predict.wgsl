// PBF predict (Macklin and Müller 2013): v* = v + dt g, x* = x + dt v* (m/s, m), with no wall
// response yet (the iterations clamp); the start x goes to `start` in this unsorted order, and
// the grid carries it into sorted order (`grid_permute_carry`) as `prev`, the start A of each
// particle's segment A -> B for the contact search. CPU twin: `sph::pbf2013::predict`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read_write> state: SimState;
@group(0) @binding(2) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> start: array<vec4<f32>>;

@compute @workgroup_size(256)
fn pbf_predict(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= atomicLoad(&state.count) || pos[i].w != FLAG_ALIVE {
        return;
    }
    let dt = state.dt;
    let x = pos[i].xyz;
    let v = vel[i].xyz + dt * P.gravity;
    start[i] = vec4<f32>(x, 0.0);
    pos[i] = vec4<f32>(x + dt * v, FLAG_ALIVE);
    vel[i] = vec4<f32>(v, 0.0);
}
