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
// The body's sums are then rewritten to the impulse it received, J' = (J - m_w g dt) / (1 +
// m_w / m), T' = T / (1 + m_w / m_min) (so that m (v' - v) = J' + m g dt): what comes back to
// rapier is the change the water made here, not the J an immovable body would take. With J,
// a body lighter than the water it met left the frame J / m fast while the water saw it
// stop (tests/drops.rs: a 62 g cone entering the water at 1.5 m/s was thrown out at 3.2 m/s).
// The water keeps the push it was given. CPU twin: `coupling::gpu_bodies::BodyGpu::apply`.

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

// Adds x (N s) to the 64-bit sum at accum[k], accum[k + 1] (prelude `add64`) and to its copy
// in `seen` (equal to it after `delta`), so the change is not seen again. One invocation a
// body, in a pass of its own: no other access races these words.
fn rewrite(k: u32, x: f32) {
    add64(k, x);
    seen[k] = atomicLoad(&accum[k]);
    seen[k + 1u] = atomicLoad(&accum[k + 1u]);
}

// What body b met since the last update: the change of its sums (N s, N m s) and the mass of
// the water (kg), its contacts' particles and its support terms times C.support_share; the
// sums are marked seen.
struct Met {
    j: vec3<f32>,
    t: vec3<f32>,
    water: f32,
}

fn take(b: u32) -> Met {
    let base = b * WORDS_PER_BODY;
    var m = Met(vec3<f32>(0.0), vec3<f32>(0.0), 0.0);
    for (var a = 0u; a < 3u; a++) {
        m.j[a] = delta(base + 2u * a) / C.scale;
        m.t[a] = delta(base + 6u + 2u * a) / C.scale;
    }
    let kc = base + CONTACT_WORD;
    let ks = base + SUPPORT_WORD;
    let count = atomicLoad(&accum[kc]);
    let support = atomicLoad(&accum[ks]);
    m.water = (f32(count - seen[kc]) + f32(support - seen[ks]) * C.support_share) * C.mass;
    seen[kc] = count;
    seen[ks] = support;
    return m;
}

// The body's share of the change it and the water it met make together, per axis for the
// velocity, 1 / (1 + m_w / m), and with the smallest mass for the spin, 1 / (1 + m_w / m_min).
fn share_of(body: Body, water: f32) -> vec3<f32> {
    return 1.0 / (1.0 + water * body.inv_mass.xyz);
}

fn spin_share_of(body: Body, water: f32) -> f32 {
    let im = body.inv_mass.xyz;
    return 1.0 / (1.0 + water * max(im.x, max(im.y, im.z)));
}

// Rewrites body b's sums from what it met, m.j and m.t, to what it received (see the top).
fn write_received(b: u32, body: Body, m: Met) {
    let base = b * WORDS_PER_BODY;
    let jr = (m.j - m.water * body.gravity.xyz * state.dt) * share_of(body, m.water);
    let tr = m.t * spin_share_of(body, m.water);
    for (var a = 0u; a < 3u; a++) {
        rewrite(base + 2u * a, jr[a] - m.j[a]);
        rewrite(base + 6u + 2u * a, tr[a] - m.t[a]);
    }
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
    let m = take(b);
    var body = bodies[b];
    let ia = body.inv_inertia_a;
    let ib = body.inv_inertia_b;
    let t = m.t;
    let w = vec3<f32>(
        ia.x * t.x + ia.y * t.y + ia.z * t.z,
        ia.y * t.x + ia.w * t.y + ib.x * t.z,
        ia.z * t.x + ib.x * t.y + ib.y * t.z,
    );
    let dv = (m.j * body.inv_mass.xyz + body.gravity.xyz * state.dt) * share_of(body, m.water);
    body.linvel = vec4<f32>(body.linvel.xyz + dv, 0.0);
    body.angvel = vec4<f32>(body.angvel.xyz + w * spin_share_of(body, m.water), 0.0);
    body.offset = vec4<f32>(body.offset.xyz + body.linvel.xyz * state.dt, 0.0);
    bodies[b] = body;
    write_received(b, body, m);
}

// After the frame's last contacts: their sums rewritten as body_update would, the bodies left
// where that contact pass saw them.
@compute @workgroup_size(256)
fn body_sums(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let b = linear_id(wid, nwg, lid);
    if b >= arrayLength(&bodies) {
        return;
    }
    write_received(b, bodies[b], take(b));
}
