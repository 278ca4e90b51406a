// Sinks: flags every alive particle inside a sink (box: a.xyz..b.xyz; sphere: centre a.xyz,
// radius a.w) for removal at the next grid build, and counts it.
// CPU twin: `sources::Sink::contains`.

@group(0) @binding(0) var<uniform> E: EmitFrame;
@group(0) @binding(1) var<storage, read_write> state: SimState;
@group(0) @binding(2) var<storage, read> sinks: array<SinkGpu>;
@group(0) @binding(3) var<storage, read_write> pos: array<vec4<f32>>;

fn inside(s: SinkGpu, x: vec3<f32>) -> bool {
    if s.kind == SINK_SPHERE {
        let d = x - s.a.xyz;
        return dot(d, d) <= s.a.w * s.a.w;
    }
    return all(x >= s.a.xyz) && all(x <= s.b.xyz);
}

@compute @workgroup_size(256)
fn drain(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= atomicLoad(&state.count) || pos[i].w != FLAG_ALIVE {
        return;
    }
    let x = pos[i].xyz;
    for (var s = 0u; s < E.sinks; s++) {
        if inside(sinks[s], x) {
            pos[i].w = FLAG_DRAINED;
            atomicAdd(&state.drained_new, 1u);
            atomicAdd(&state.pending, 1u);
            return;
        }
    }
}
