// Before each substep's contact pass, BODY_LANES invocations a body (below): the impulses the water gave the
// body since the last update (the change of its 64-bit sums) change the velocity the water
// sees. The body and the water it met, of mass m_w (the particles it stopped, and under PBF
// those its faces pushed as virtual fluid: the support count over the iterations,
// C.support_share a term), share the change as in an inelastic collision, s = 1 / (1 + m_w / m)
// per axis and s_w = 1 / (1 + m_w / m_min) for the spin. The contact pass pushes each particle
// as if the body were immovable and the particle keeps s_lag of that push, the share the last
// update left (`shares`, WaterShare::FULL at first), so the contacts' sums J hold what the
// water lost; the body takes J r + pay of it, r = min(1, s / s_lag), pay the impulse owed as far
// as the room below s / s_lag allows (`taken`), and what it could not take is owed. The support
// terms (body_support.wgsl) are a position constraint, which the water keeps in full: of their
// sums J_s the body takes its share s J_s. With J_b the sum,
//   v += J_b / m + s g dt,   w += I^-1 (T r_w + T_s s_w),   owed += (1 - r) J - pay
// and the water keeps s of the next contacts' pushes, lowered by what is owed over this push as
// an immovable body's, down to s / 2 (`kept_by_water`), so that the body has room to be paid.
// While the water it meets holds steady (s = s_lag) the body takes all the water lost to its
// contacts, and the two keep their momentum (where that water grows from substep to substep the
// body is owed the difference: a blob thrown at a free box lost 6.4 % of its momentum under PBF
// with the water keeping each whole push, 3 % with the share alone, none with the owed
// impulse); it never takes more than s of what an immovable body would have (a body lighter
// than the water it meets in one substep would otherwise take J / m beyond the water's speed
// and blow up: with the support terms left out of m_w, a body over compressed water in
// tests/support.rs took 3800 m/s in one substep where the shared change gives 4.4), so a body
// slows as it pushes water within a frame instead of only at the next frame. Gravity (the
// fluid's, times the body's gravity scale) is shared too, so a body resting on the water is
// seen at rest while the water under it carries its whole weight (with the support terms'
// share on the water's side too, the water carried only s of it and a floating ball of
// tests/buoyancy.rs rode 25 % high; with gravity then not shared, the constraint left unmet
// sank it 40 % deep). The body's displacement since the heightmap was
// drawn, offset += v dt, moves its layers to where the body is at the end of this substep,
// which is where the contact pass then keeps the particles out of it (with a contact before the
// move, particles pushed by a moving body would be left inside it by v dt_sub: 3 mm at 0.6 m/s
// and PBF's 1/180 s).
// The body's sums are then rewritten to the impulse it received, J' = J_b - s m_w g dt and
// T' = T r_w + T_s s_w (so that m (v' - v) = J' + m g dt), the support terms' sums emptied:
// what comes back to rapier is the change the water made here (a body lighter than the water it
// met left the frame J / m fast, with J an immovable body's, while the water saw it stop;
// tests/drops.rs: a 62 g cone entering the water at 1.5 m/s was thrown out at 3.2 m/s). CPU
// twin: `coupling::gpu_bodies::BodyGpu::apply`.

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

// Adds x (N s) to the 64-bit sum at accum[k], accum[k + 1] (as prelude `add64` adds it) and to
// its copy in `seen`, so the change is not seen again. One invocation a body, in a pass of its
// own: no other access races these words, and after `delta` the sum is its copy, so the new
// sum is worked out from the copy and stored, with no atomic read-modify-write to wait for
// (the update's 26 words a body one after another were most of its time).
fn rewrite(k: u32, x: f32) {
    let v = fixed_of(x);
    let u = bitcast<u32>(v);
    let lo = seen[k] + u;
    let carry = select(0u, 1u, lo < u);
    let hi = seen[k + 1u] + select(0u, 0xffffffffu, v < 0) + carry;
    atomicStore(&accum[k], lo);
    atomicStore(&accum[k + 1u], hi);
    seen[k] = lo;
    seen[k + 1u] = hi;
}

// What body b met since the last update: the change of its sums (N s, N m s), the contacts'
// (and the friction's) and the support terms', and the mass of the water (kg), its contacts'
// particles and its support terms times C.support_share, and the water the last frame's
// closing pass met (`carried`); the sums are marked seen.
struct Met {
    j: vec3<f32>,
    t: vec3<f32>,
    support_j: vec3<f32>,
    support_t: vec3<f32>,
    water: f32,
}

// BODY_LANES invocations a body (`coupling::gpu_bodies::BODY_LANES`), 256 / BODY_LANES bodies a
// workgroup: lane l < 12 reads and rewrites one of the body's twelve 64-bit sums, lanes 12 and
// 13 its two counts, so the body's words are loaded at once instead of one after another by
// one invocation (30 us a dispatch on the H100 for any number of bodies: each load waited for);
// lane 0 does the body's arithmetic between, on the changes the lanes left in workgroup
// memory. The same operations as one invocation a body would do, so the same bits.
const BODY_LANES: u32 = 16u;
var<workgroup> lane_words: array<array<f32, BODY_LANES>, 16>;

// Invocation `lid` of workgroup `wid`: its body b, the body's place in the workgroup and the
// lane.
struct BodyLane {
    b: u32,
    slot: u32,
    lane: u32,
}

fn body_lane(wid: vec3<u32>, nwg: vec3<u32>, lid: u32) -> BodyLane {
    let slot = lid / BODY_LANES;
    return BodyLane((wid.y * nwg.x + wid.x) * (256u / BODY_LANES) + slot, slot, lid % BODY_LANES);
}

// The first word of the sum lane l (< 12) takes: J, T, the support terms' J, T, per axis.
fn sum_word(l: u32) -> u32 {
    return select(0u, SUPPORT_SUMS, l >= 6u) + 2u * (l % 6u);
}

// Lane l's change since the last update, into workgroup memory: its sum's (over C.scale) or,
// lanes 12 and 13, its count's; the words marked seen.
fn gather(at: BodyLane) {
    let base = at.b * WORDS_PER_BODY;
    if at.lane < 12u {
        lane_words[at.slot][at.lane] = delta(base + sum_word(at.lane)) / C.scale;
    } else if at.lane < 14u {
        let k = base + select(SUPPORT_WORD, CONTACT_WORD, at.lane == 12u);
        let c = atomicLoad(&accum[k]);
        lane_words[at.slot][at.lane] = f32(c - seen[k]);
        seen[k] = c;
    }
}

// What the body of `slot` met, from its lanes' changes (lane 0, after `gather`).
fn met_of(slot: u32, carried: f32) -> Met {
    let w = lane_words[slot];
    let m = Met(
        vec3<f32>(w[0], w[1], w[2]),
        vec3<f32>(w[3], w[4], w[5]),
        vec3<f32>(w[6], w[7], w[8]),
        vec3<f32>(w[9], w[10], w[11]),
        (w[12] + w[13] * C.support_share) * C.mass + carried,
    );
    return m;
}

// The shares of the change body b and the water it met make together, s = 1 / (1 + m_w / m)
// per axis and, with the smallest mass, s_w = 1 / (1 + m_w / m_min) for the spin
// (`WaterShare::of`).
fn share_of(body: Body, water: f32) -> WaterShare {
    let im = body.inv_mass.xyz;
    let spin = 1.0 / (1.0 + water * max(im.x, max(im.y, im.z)));
    return WaterShare(1.0 / (1.0 + water * im), spin, vec3<f32>(0.0), 0.0);
}

// What the body takes of what the water met (`WaterShare::take`): of the contacts' J, what the
// water lost, per axis J r + pay (N s), r = min(1, s / s_lag), pay the impulse owed as far as
// the room below s / s_lag allows, |pay| <= (s / s_lag - 1) |J|; of the support terms' J_s,
// its share s J_s; what stays owed, owed - pay + (1 - r) J; and the angular impulse,
// T r_w + T_s s_w with r_w = min(1, s_w / s_w_lag).
struct Taken {
    j: vec3<f32>,
    t: vec3<f32>,
    owed: vec3<f32>,
}

fn taken(m: Met, now: WaterShare, lag: WaterShare) -> Taken {
    let q = now.linear / lag.linear;
    let r = min(q, vec3<f32>(1.0));
    let room = max(q - 1.0, vec3<f32>(0.0)) * abs(m.j);
    let pay = clamp(lag.owed, -room, room);
    let kept = m.j * r;
    let t = m.t * min(now.spin / lag.spin, 1.0) + m.support_t * now.spin;
    return Taken(kept + pay + now.linear * m.support_j, t, (lag.owed - pay) + (m.j - kept));
}

// The share the water keeps of the next contacts' pushes (`WaterShare::kept_by_water`): s per
// axis, lowered by what is owed over this substep's contacts' push as an immovable body's,
// |owed| / |J / s_lag|, down to s / 2 at most, so that the body has room to take it in the
// next update.
fn kept_by_water(m: Met, now: WaterShare, lag: WaterShare, k: Taken) -> vec3<f32> {
    let full = abs(m.j) / lag.linear;
    let cut = select(vec3<f32>(0.0), abs(k.owed) / full, full > vec3<f32>(0.0));
    return clamp(now.linear - cut, 0.5 * now.linear, now.linear);
}

// What to add to the body's sums to make them what it received instead of what the water met
// (the support terms' sums emptied into the contacts'), J' = J_b - s m_w g dt, T' = T_b (see the
// top), into its lanes' workgroup words (lane 0); `scatter` then adds them.
fn write_received(slot: u32, body: Body, m: Met, now: WaterShare, k: Taken) {
    let jr = k.j - now.linear * m.water * body.gravity.xyz * state.dt;
    for (var a = 0u; a < 3u; a++) {
        lane_words[slot][a] = jr[a] - m.j[a];
        lane_words[slot][3u + a] = k.t[a] - m.t[a];
        lane_words[slot][6u + a] = -m.support_j[a];
        lane_words[slot][9u + a] = -m.support_t[a];
    }
}

// Lane l < 12 adds its word to its sum.
fn scatter(at: BodyLane) {
    if at.lane < 12u {
        rewrite(at.b * WORDS_PER_BODY + sum_word(at.lane), lane_words[at.slot][at.lane]);
    }
}

@compute @workgroup_size(256)
fn body_update(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let at = body_lane(wid, nwg, lid);
    let b = at.b;
    let valid = b < arrayLength(&bodies);
    if valid {
        gather(at);
    }
    workgroupBarrier();
    if valid && at.lane == 0u {
        let lag = shares[b];
        let m = met_of(at.slot, lag.carried);
        var body = bodies[b];
        let now = share_of(body, m.water);
        let k = taken(m, now, lag);
        let ia = body.inv_inertia_a;
        let ib = body.inv_inertia_b;
        let t = k.t;
        let w = vec3<f32>(
            ia.x * t.x + ia.y * t.y + ia.z * t.z,
            ia.y * t.x + ia.w * t.y + ib.x * t.z,
            ia.z * t.x + ib.x * t.y + ib.y * t.z,
        );
        let dv = k.j * body.inv_mass.xyz + body.gravity.xyz * state.dt * now.linear;
        body.linvel = vec4<f32>(body.linvel.xyz + dv, 0.0);
        body.angvel = vec4<f32>(body.angvel.xyz + w, 0.0);
        body.offset = vec4<f32>(body.offset.xyz + body.linvel.xyz * state.dt, 0.0);
        bodies[b] = body;
        write_received(at.slot, body, m, now, k);
        shares[b] = WaterShare(kept_by_water(m, now, lag, k), now.spin, k.owed, 0.0);
    }
    workgroupBarrier();
    if valid {
        scatter(at);
    }
}

// After the frame's last contacts: their sums rewritten as body_update would, the bodies left
// where that contact pass saw them and the shares as the last update left them (the water met
// here is the last contacts' alone: the next frame's first passes push with the shares of the
// last whole substep, and its first update counts this water as met, `carried`, as every
// other update counts the contacts before it).
@compute @workgroup_size(256)
fn body_sums(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let at = body_lane(wid, nwg, lid);
    let b = at.b;
    let valid = b < arrayLength(&bodies);
    if valid {
        gather(at);
    }
    workgroupBarrier();
    if valid && at.lane == 0u {
        let m = met_of(at.slot, shares[b].carried);
        let body = bodies[b];
        let now = share_of(body, m.water);
        let k = taken(m, now, shares[b]);
        write_received(at.slot, body, m, now, k);
        shares[b].owed = k.owed;
        shares[b].carried = m.water;
    }
    workgroupBarrier();
    if valid {
        scatter(at);
    }
}
