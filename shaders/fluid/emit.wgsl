// Writes the particles of this frame's granted faucet layers into their reserved slots:
// x = x0 + o_k + d u a + g a^2 / 2, v = d u + g a, a = age0 + j T (layer j, lattice point k).
// Invocation i is particle i of the frame's request, faucet by faucet.
// CPU twin: `sources::emitted`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<uniform> E: EmitFrame;
@group(0) @binding(2) var<storage, read> faucets: array<FaucetGpu>;
@group(0) @binding(3) var<storage, read> lattice: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> grants: array<vec2<u32>>;
@group(0) @binding(5) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> ids: array<u32>;
@group(0) @binding(8) var<storage, read_write> density: array<f32>;

@compute @workgroup_size(256)
fn emit(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= E.requested {
        return;
    }
    var f = 0u;
    for (; f + 1u < E.faucets; f++) {
        let F = faucets[f];
        if i < F.request_start + F.layers * F.lattice_len {
            break;
        }
    }
    let F = faucets[f];
    let g = grants[f];
    if g.y == 0u || i < F.request_start {
        return;
    }
    let local = i - F.request_start;
    let j = local / F.lattice_len;
    let k = local % F.lattice_len;
    let a = F.age0 + f32(j) * F.period;
    let v = F.dir * F.speed + P.gravity * a;
    let x = F.origin + lattice[F.lattice_start + k].xyz + F.dir * F.speed * a
        + 0.5 * P.gravity * a * a;
    let slot = g.x + local;
    pos[slot] = vec4<f32>(x, FLAG_ALIVE);
    vel[slot] = vec4<f32>(v, 0.0);
    ids[slot] = F.id_base + local;
    density[slot] = 0.0;
}
