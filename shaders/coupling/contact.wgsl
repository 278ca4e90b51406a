// Contact search against the heightmap (paper: "Collision with the height map"), per particle
// after integrate. The segment A (before integrate) -> B (after) is marched in steps of at most
// one texel horizontally until the first point inside a solid, then bisected; at the crossing
// C the particle is reflected, D = B + c ((C - B) . n) n with c = 1 + e, and its velocity
// relative to the body at C loses -(1 + e) of its normal part when it points into the surface.
// Height jumps between texels are side faces with horizontal normals. Where D is inside a
// solid (`freed`), the particle goes straight out through the face at D's column, or, where
// that is no way out (a wedge between a body and the floor, a corner), it is held at C and
// keeps no speed into the solid along its path. A particle already inside
// at A (the body moved into it) is pushed out through the nearer of the body's top and bottom
// and takes the body's velocity along the normal; where the point under the bottom is below
// the domain's floor or in another solid (a body resting on the floor), the particle is
// squeezed out sideways to the nearest free point at its height (through the top where none
// is within SQUEEZE_TEXELS texels). The momentum the particle gains goes, with
// the opposite sign, to the body as impulse and angular impulse about its centre of mass,
// summed in 64-bit fixed point (order-independent). CPU twin: `coupling::contact::contact_cpu`.

// Groups: 0 the fluid (`fluid/access.wgsl`), 1 the heightmap, 2 the coupling's bodies.

// Texels searched sideways for free water at the particle's height (`coupling::contact`'s
// SQUEEZE_TEXELS).
const SQUEEZE_TEXELS: u32 = 32u;

// The nearest free point level with b, inside the domain: along x, z and the diagonals, one
// texel further each round, up to SQUEEZE_TEXELS texels. w: 1 when found, else 0.
fn squeezed_out(b: vec3<f32>) -> vec4<f32> {
    let e = 0.70710678;
    let dirs = array<vec2<f32>, 8>(
        vec2<f32>(1.0, 0.0),
        vec2<f32>(-1.0, 0.0),
        vec2<f32>(0.0, 1.0),
        vec2<f32>(0.0, -1.0),
        vec2<f32>(e, e),
        vec2<f32>(-e, e),
        vec2<f32>(e, -e),
        vec2<f32>(-e, -e),
    );
    let step = min(H.texel.x, H.texel.y);
    for (var r = 1u; r <= SQUEEZE_TEXELS; r++) {
        for (var k = 0u; k < 8u; k++) {
            let q = b + vec3<f32>(dirs[k].x, 0.0, dirs[k].y) * (f32(r) * step);
            let inside = q.x > P.domain_min.x && q.x < P.domain_max.x && q.z > P.domain_min.z
                && q.z < P.domain_max.z;
            if inside && solid_at(q) == 0u {
                return vec4<f32>(q, 1.0);
            }
        }
    }
    return vec4<f32>(b, 0.0);
}

// Whether p is free water once moved back inside the closed walls (as the pass's result is).
fn free_in_walls(p: vec3<f32>) -> bool {
    return solid_at(clamp_to_walls(p, P)) == 0u;
}

// The reflection r of a crossing c off a face of normal n, made free (inside the closed walls,
// where the result goes): r where it is free; else, off a top or a bottom (n not level), r
// moved straight out through the surface of the solid at r's column by at most a texel (a
// face up to 45 degrees is drawn in texel steps of at most a texel, so a reflection off its
// true plane can land inside a step); else c moved out by the skin, or c itself (the last free
// point of the march) where both are inside, at a corner or in a wedge between a body and the
// floor. w: 1 where the particle goes on, 0 where it is held at the crossing.
fn freed(r: vec3<f32>, n: vec3<f32>, c: vec3<f32>) -> vec4<f32> {
    if free_in_walls(r) {
        return vec4<f32>(r, 1.0);
    }
    let kind = solid_at(r);
    if n.y != 0.0 && kind != 0u {
        var q = r;
        if kind == 1u {
            q.y = textureLoad(ground_s, texel_of(r), 0).w + C.skin;
        } else {
            let m = moving_at(r);
            q.y = select(m.bot.w - C.skin, m.top.w + C.skin, n.y > 0.0);
        }
        if abs(q.y - r.y) <= max(H.texel.x, H.texel.y) && free_in_walls(q) {
            return vec4<f32>(q, 1.0);
        }
    }
    let s = c + C.skin * n;
    if free_in_walls(s) {
        return vec4<f32>(s, 0.0);
    }
    return vec4<f32>(c, 0.0);
}

@compute @workgroup_size(256)
fn contact_pass(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if alive(i) {
        resolve_contact(i);
    }
}

// The contact and then the moving bodies' friction (body_friction.wgsl, prelude
// `add_body_friction`) in one pass, for a world whose bodies have friction: each thread reads
// and writes only its own particle (the bodies' data it reads is not written here; impulses
// are integer sums), so the one pass gives what the two give, bit for bit, one dispatch (and
// one sweep over the particles) fewer per substep.
@compute @workgroup_size(256)
fn contact_friction(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if alive(i) {
        resolve_contact(i);
        add_body_friction(i);
    }
}

// The contact of live particle i.
fn resolve_contact(i: u32) {
    let b = pos[i].xyz;
    let kind_b = solid_at(b);
    if kind_b == 0u {
        return;
    }
    let a = prev[i].xyz;
    let v0 = vel[i].xyz;
    var n = vec3<f32>(0.0, 1.0, 0.0);
    var cpt = b;
    var owner = 0u;
    var d = b;
    var held = false;
    let big = max(H.texel.x, H.texel.y);
    if solid_at(a) == 0u {
        // Linear march, then bisection.
        let seg = b - a;
        let steps = clamp(u32(ceil(length(seg.xz) / min(H.texel.x, H.texel.y))) + 1u, 1u, C.max_steps);
        var t0 = 0.0;
        var t1 = 1.0;
        for (var k = 1u; k <= steps; k++) {
            let t = f32(k) / f32(steps);
            if solid_at(a + seg * t) != 0u {
                t1 = t;
                break;
            }
            t0 = t;
        }
        for (var k = 0u; k < C.bisect; k++) {
            let m = 0.5 * (t0 + t1);
            if solid_at(a + seg * m) != 0u {
                t1 = m;
            } else {
                t0 = m;
            }
        }
        cpt = a + seg * t0;
        let pin = a + seg * t1;
        let ti = texel_of(pin);
        let tc = texel_of(cpt);
        let side = vec3<f32>(f32(tc.x - ti.x), 0.0, f32(tc.y - ti.y));
        let tol = min(length(seg), big) + 1e-4;
        if solid_at(pin) == 1u {
            let g = textureLoad(ground_s, ti, 0);
            n = g.xyz;
            owner = textureLoad(ground_o, ti, 0).x;
            if any(tc != ti) && g.w - textureLoad(ground_s, tc, 0).w > big && cpt.y < g.w - tol {
                n = normalize(side);
            }
        } else {
            let m = moving_at(pin);
            let top = m.top;
            let bot = m.bot;
            owner = m.owner;
            // Side faces of the body where it is now.
            let mi = texel_of(pin - m.off);
            let mc = texel_of(cpt - m.off);
            if cpt.y >= top.w - tol {
                n = top.xyz;
            } else if cpt.y <= bot.w + tol {
                n = bot.xyz;
            } else if any(mc != mi) {
                n = normalize(vec3<f32>(f32(mc.x - mi.x), 0.0, f32(mc.y - mi.y)));
            } else {
                n = select(bot.xyz, top.xyz, top.w - cpt.y < cpt.y - bot.w);
            }
        }
        n = normalize(n);
        let f = freed(b + (1.0 + C.restitution) * dot(cpt - b, n) * n + C.skin * n, n, cpt);
        d = f.xyz;
        held = f.w == 0.0;
    } else {
        // Inside at A as well: pushed out through the nearer face.
        let t = texel_of(b);
        if kind_b == 1u {
            let g = textureLoad(ground_s, t, 0);
            n = select(vec3<f32>(0.0, 1.0, 0.0), normalize(g.xyz), dot(g.xyz, g.xyz) > 0.0);
            owner = textureLoad(ground_o, t, 0).x;
            d = vec3<f32>(b.x, g.w + C.skin, b.z);
        } else {
            let m = moving_at(b);
            let top = m.top;
            let bot = m.bot;
            owner = m.owner;
            // Out through the bottom only where that is free water inside the domain; water
            // caught under a body resting on the floor or the ground is squeezed out sideways
            // (through the top where no free column is near).
            let down = vec3<f32>(b.x, bot.w - C.skin, b.z);
            let down_free = down.y > P.domain_min.y && solid_at(down) == 0u;
            n = top.xyz;
            d = vec3<f32>(b.x, top.w + C.skin, b.z);
            if top.w - b.y > b.y - bot.w {
                if down_free {
                    n = bot.xyz;
                    d = down;
                } else {
                    let side = squeezed_out(b);
                    if side.w != 0.0 {
                        d = side.xyz;
                        n = vec3<f32>(d.x - b.x, 0.0, d.z - b.z);
                    }
                }
            }
            n = normalize(n);
        }
        cpt = d;
    }
    // Velocity relative to the body at the contact point.
    var vb = vec3<f32>(0.0);
    var com = cpt;
    if owner != 0u {
        let body = bodies[owner - 1u];
        com = centre_of(body);
        vb = body.linvel.xyz + cross(body.angvel.xyz, cpt - com);
    }
    // The water keeps its share s of the push an immovable body would give (a moving body's
    // from the last body update; all of it for the ground and fixed bodies).
    let s = water_share(owner);
    var vr = v0 - vb;
    let vn = dot(vr, n);
    if vn < 0.0 {
        vr -= s * ((1.0 + C.restitution) * vn * n);
    }
    var kept = vec3<f32>(0.0); // of the water's change, what the body does not take
    if held {
        // Held at the crossing, the particle did not go where it was heading: it keeps no
        // speed into the solid along its path (else that speed, never spent, grows every
        // substep), all of it, the body taking its share s (the rest goes to the solid on the
        // particle's other side).
        let u = normalize(b - a);
        let dh = max(dot(vr, u), 0.0) * u;
        vr -= dh;
        kept = (1.0 - s) * dh;
    }
    let v1 = vb + vr;
    // The water a moving body meets carries that body's weight with it: the body update gives
    // the body s g dt of its gravity (body_update.wgsl), and the rest, (1 - s) m g dt =
    // s m_w g dt, reaches the water as s g dt on each particle it met (the body's impulse
    // leaves it out: it is the water's share of the body's weight, not a push).
    var carry = vec3<f32>(0.0);
    if owner != 0u {
        carry = s * bodies[owner - 1u].gravity.xyz * state.dt;
    }
    // Kept inside the closed walls (whose rule ran before this pass): a reflection off a body
    // beside a wall can cross it. The body's impulse is what the body did, before this.
    let dw = clamp_to_walls(d, P);
    var vw = v1 + carry;
    for (var a = 0u; a < 3u; a++) {
        if dw[a] > d[a] {
            vw[a] = max(vw[a], 0.0);
        } else if dw[a] < d[a] {
            vw[a] = min(vw[a], 0.0);
        }
    }
    pos[i] = vec4<f32>(dw, FLAG_ALIVE);
    vel[i] = vec4<f32>(vw, 0.0);
    if owner != 0u {
        let j = -C.mass * (v1 - v0 + kept); // impulse on the body (N s)
        add_impulse(owner, j, cross(cpt - com, j));
        atomicAdd(&accum[(owner - 1u) * WORDS_PER_BODY + CONTACT_WORD], 1u);
    }
}
