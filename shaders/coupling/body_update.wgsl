// Before each substep's contact pass, one invocation per body: the impulse the body received
// in the last substep (the change of its 64-bit sums since the last update) changes the velocity
// the water sees, v += (J / m + g dt) / (1 + m_w / m), w += I^-1 T / (1 + m_w / m) with m_w the
// mass of the water it met: the particles it stopped, and under PBF those its faces pushed as
// virtual fluid (the support count over the iterations, C.support_share a term). An inelastic
// collision's shared change: the contact pass and the support terms push each particle as if
// the body were immovable, and a body lighter than the water it meets in one substep would
// otherwise take J / m beyond the water's speed and blow up (with the support terms left out,
// a body over compressed water in tests/support.rs took 3800 m/s in one substep where the
// shared change gives 4.4), so a body slows as it pushes water within a frame
// instead of only at the next frame (a body that did not respond for a whole frame of
// substeps would overshoot, and light bodies would be thrown out). Gravity (the fluid's, times
// the body's gravity scale) is added too, v += g dt, so a body resting on the water is seen
// at rest, not rising. The body's displacement since the heightmap was drawn, offset += v dt,
// moves its layers to where the body is at the end of this substep, which is where the contact
// pass then keeps the particles out of it (with a contact before the move, particles pushed by
// a moving body would be left inside it by v dt_sub: 3 mm at 0.6 m/s and PBF's 1/180 s).
// rapier still receives the frame's impulse. CPU twin: `coupling::contact::BodyGpu::apply`.

// Groups: 0 the fluid (`fluid/access.wgsl`: state.dt), 2 the coupling's bodies (prelude).

// (hi, lo) - (phi, plo) as f32: the 64-bit change of a sum since the last update. A change
// that fits in 32 bits (most: 2048 N s) is converted exactly from i32; only a larger one goes
// through hi * 2^32 + lo (where f32(lo) would lose up to 128 units of a small negative change).
fn delta(k: u32) -> f32 {
    let lo = atomicLoad(&accum[k]);
    let hi = atomicLoad(&accum[k + 1u]);
    let plo = seen[k];
    let phi = seen[k + 1u];
    let borrow = select(0u, 1u, lo < plo);
    let dlo = lo - plo;
    let dhi = hi - phi - borrow;
    seen[k] = lo;
    seen[k + 1u] = hi;
    let small = (dhi == 0u && dlo < 0x80000000u) || (dhi == 0xffffffffu && dlo >= 0x80000000u);
    if small {
        return f32(bitcast<i32>(dlo));
    }
    return f32(bitcast<i32>(dhi)) * 4294967296.0 + f32(dlo);
}

@compute @workgroup_size(256)
fn body_update(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let b = linear_id(wid, nwg, lid);
    if b >= arrayLength(&bodies) {
        return;
    }
    let base = b * WORDS_PER_BODY;
    var j = vec3<f32>(0.0);
    var t = vec3<f32>(0.0);
    for (var a = 0u; a < 3u; a++) {
        j[a] = delta(base + 2u * a) / C.scale;
        t[a] = delta(base + 6u + 2u * a) / C.scale;
    }
    let kc = base + CONTACT_WORD;
    let ks = base + SUPPORT_WORD;
    let count = atomicLoad(&accum[kc]);
    let support = atomicLoad(&accum[ks]);
    let met = f32(count - seen[kc]) + f32(support - seen[ks]) * C.support_share;
    let water = met * C.mass;
    seen[kc] = count;
    seen[ks] = support;
    var body = bodies[b];
    let ia = body.inv_inertia_a;
    let ib = body.inv_inertia_b;
    let w = vec3<f32>(
        ia.x * t.x + ia.y * t.y + ia.z * t.z,
        ia.y * t.x + ia.w * t.y + ib.x * t.z,
        ia.z * t.x + ib.x * t.y + ib.y * t.z,
    );
    let im = body.inv_mass.xyz;
    let share = 1.0 / (1.0 + water * im);
    let share_w = 1.0 / (1.0 + water * max(im.x, max(im.y, im.z)));
    body.linvel = vec4<f32>(body.linvel.xyz + (j * im + body.gravity.xyz * state.dt) * share, 0.0);
    body.angvel = vec4<f32>(body.angvel.xyz + w * share_w, 0.0);
    body.offset = vec4<f32>(body.offset.xyz + body.linvel.xyz * state.dt, 0.0);
    bodies[b] = body;
}
