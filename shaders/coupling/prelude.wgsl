// The coupling's prelude: its GPU structs (mirrored by `src/coupling/gpu_bodies.rs`), its group
// (group 2: contact settings, bodies, impulse sums) and the solid test against the heightmap
// (group 1, `heightmap/sample.wgsl`). CPU twin: `heightmap::cpu::Layers`.

struct ContactParams {
    restitution: f32,
    skin: f32,
    mass: f32,           // particle mass (kg)
    scale: f32,          // fixed-point units per N s
    bisect: u32,
    max_steps: u32,
    radius: f32,         // particle radius kept off moving bodies (m)
    friction: f32,       // friction rate k of the water on moving bodies (1/s)
    support_share: f32,  // water a body meets per PBF support term: 1 / iterations (0: WCSPH)
    body_shift: f32,     // depth behind a body's face where its PBF virtual fluid begins (m)
}

struct Body {
    linvel: vec4<f32>,
    angvel: vec4<f32>,
    com: vec4<f32>,
    inv_mass: vec4<f32>,
    inv_inertia_a: vec4<f32>,
    inv_inertia_b: vec4<f32>,
    gravity: vec4<f32>,       // acceleration the body has besides the water (m/s^2)
    offset: vec4<f32>,        // displacement since the frame's heightmap (m)
}

// The share of a push on a body that the water keeps, set by each substep's body update from
// the water the body met (body_update.wgsl; `coupling::gpu_bodies::WaterShare`).
struct WaterShare {
    linear: vec3<f32>,   // per axis, of the change of velocity the water keeps
    spin: f32,           // of the angular part (the body's side)
    owed: vec3<f32>,     // impulse (N s) the water lost and the body was not yet given
    carried: f32,        // water (kg) the frame's closing pass met, counted in the next update
}

@group(2) @binding(0) var<uniform> C: ContactParams;
@group(2) @binding(1) var<storage, read_write> bodies: array<Body>;
// Per body: six 64-bit fixed-point sums (impulse, angular impulse) of the contacts and the
// friction, the contact count (word 12), the support count (word 13: PBF's virtual-fluid terms
// that pushed on it), and from word SUPPORT_SUMS six more sums, the support terms' impulses.
const WORDS_PER_BODY: u32 = 26u;
const CONTACT_WORD: u32 = 12u;
const SUPPORT_WORD: u32 = 13u;
const SUPPORT_SUMS: u32 = 14u;
@group(2) @binding(2) var<storage, read_write> accum: array<atomic<u32>>; // WORDS_PER_BODY a body
@group(2) @binding(3) var<storage, read_write> seen: array<u32>;          // accum at the last update
@group(2) @binding(4) var<storage, read_write> shares: array<WaterShare>;  // one a body

// The water's share of a contact's push on body `owner` (owner = id + 1; 0, no body: all of
// it). The contact pass pushes a particle as if the body were immovable; the particle keeps
// this share of the change, and the body's sums get what the water lost.
fn water_share(owner: u32) -> vec3<f32> {
    if owner == 0u {
        return vec3<f32>(1.0);
    }
    return shares[owner - 1u].linear;
}

// The moving layers at p as they are now, in the first slot whose body holds p (H.slots
// slots, one body over another in a column each in its own slot; `heightmap::moving_slots`):
// a body moves on within the frame (its velocity changes every substep), so its layers are
// read at p - offset and raised by offset.y, where offset is its displacement since the
// heightmap was drawn (rotation within a frame is not followed). Top and bottom are moved out
// by the particle radius: a particle stands for a cube of water of side s around its centre,
// so its centre stays s/2 from a body's faces, as the walls' virtual fluid keeps it from the
// domain's. owner 0: no body holds p.
struct Moving {
    top: vec4<f32>,     // normal, height of the top
    bot: vec4<f32>,     // normal, height of the bottom
    owner: u32,
    off: vec3<f32>,     // the body's offset (texel_of(p - off) is the texel read)
}

// `occ`: the occupancy at p (`occupancy_of(p)`), whose bit k tells whether slot k has a body at
// p's texel: where it has none the slot's layers are not read.
fn moving_in(p: vec3<f32>, k: u32, occ: u32) -> Moving {
    var m = Moving(vec4<f32>(0.0), vec4<f32>(0.0), 0u, vec3<f32>(0.0));
    if (occ & (1u << k)) == 0u {
        return m;
    }
    let first = textureLoad(top_o, texel_of(p), k, 0).x;
    let off = bodies[first - 1u].offset.xyz;
    m.off = off;
    let t = texel_of(p - off);
    m.owner = textureLoad(top_o, t, k, 0).x;
    m.top = textureLoad(top_s, t, k, 0) + vec4<f32>(0.0, 0.0, 0.0, off.y + C.radius);
    m.bot = textureLoad(bot_s, t, k, 0) + vec4<f32>(0.0, 0.0, 0.0, off.y - C.radius);
    return m;
}

fn moving_at(p: vec3<f32>) -> Moving {
    return moving_at_occ(p, occupancy_of(p));
}

// `moving_at` where the occupancy at p, `occ`, is read already.
fn moving_at_occ(p: vec3<f32>, occ: u32) -> Moving {
    for (var k = 0u; k < H.slots && ((occ & SLOT_BITS) >> k) != 0u; k++) {
        let m = moving_in(p, k, occ);
        if m.owner != 0u && p.y <= m.top.w && p.y >= m.bot.w {
            return m;
        }
    }
    return Moving(vec4<f32>(0.0), vec4<f32>(0.0), 0u, vec3<f32>(0.0));
}

// 0: free, 1: below the ground, 2: inside a moving body.
fn solid_at(p: vec3<f32>) -> u32 {
    let occ = occupancy_of(p);
    if occ == 0u {
        return 0u;
    }
    if (occ & GROUND_BIT) != 0u && p.y < textureLoad(ground_s, texel_of(p), 0).w {
        return 1u;
    }
    if (occ & SLOT_BITS) != 0u && moving_at_occ(p, occ).owner != 0u {
        return 2u;
    }
    return 0u;
}

// Texels whose normal has |n_y| below this (steeper than about 72 degrees) get no virtual
// fluid (`coupling::support::MIN_NY`).
const MIN_NY: f32 = 0.3;

// The ground plane below x: unit normal into the water (xyz) and distance (w; BIG when none
// counts). `occ`: the occupancy at x (`occupancy_of(x)`); without GROUND_BIT the texel has no
// ground surface, and its layer is not read.
fn ground_plane(x: vec3<f32>, occ: u32) -> vec4<f32> {
    let none = vec4<f32>(0.0, 1.0, 0.0, BIG);
    if (occ & GROUND_BIT) == 0u {
        return none;
    }
    let g = textureLoad(ground_s, texel_of(x), 0);
    let floor_closed = (P.open_mask & 4u) == 0u;
    if g.w < NO_SURFACE_BELOW || x.y < g.w || (floor_closed && g.w <= P.domain_min.y + 1e-3 * P.h) {
        return none;
    }
    let l = length(g.xyz);
    if l == 0.0 || abs(g.y) < MIN_NY * l {
        return none;
    }
    let n = g.xyz / l;
    return vec4<f32>(n, (x.y - g.w) * abs(n.y));
}

// The ground's share of live particle i's PBF density and constraint gradient (the stage
// `ground_constraint` of ground_support.wgsl; also the first half of body_support.wgsl's
// `solids_constraint`): rho += rho0 s Phi(d), grad += -s (-dPhi/dd) n, s = prod_walls (1 - Phi_w),
// and lambda_i again from them (fluid prelude `pbf_lambda_of`).
fn add_ground_constraint(i: u32, x: vec3<f32>, occ: u32) {
    let g = ground_plane(x, occ);
    if g.w >= P.h {
        return;
    }
    let share = 1.0 - wall_terms(x, P).w;
    let rho = density[i] + P.rest_density * share * boundary_fraction(g.w, P);
    let t0 = accel[i];
    let t = vec4<f32>(t0.xyz - share * boundary_slope(g.w, P) * g.xyz, t0.w);
    density[i] = rho;
    accel[i] = t;
    pos_lambda[i].w = pbf_lambda_of(rho, t, P);
}

fn alive(i: u32) -> bool {
    return i < cell_start[P.num_cells] && pos[i].w == FLAG_ALIVE;
}


// x (N s) in the sums' fixed point, C.scale units (clamped to an i32).
fn fixed_of(x: f32) -> i32 {
    return i32(clamp(round(x * C.scale), -2147483520.0, 2147483520.0));
}

// Adds x (N s) to the 64-bit fixed-point sum at accum[slot], accum[slot + 1] (lo, hi).
fn add64(slot: u32, x: f32) {
    let v = fixed_of(x);
    let u = bitcast<u32>(v);
    let old = atomicAdd(&accum[slot], u);
    let carry = select(0u, 1u, old + u < old);
    let hi = select(0u, 0xffffffffu, v < 0) + carry;
    if hi != 0u {
        atomicAdd(&accum[slot + 1u], hi);
    }
}

// Where body b's centre of mass is now (m): where it was when the heightmap was drawn, moved by
// the body's displacement since (its layers are moved the same way). Lever arms and surface
// velocities are taken about it; the frame's com is stale by up to a frame of the body's
// motion (7 cm at 4 m/s), which gave impulses a spurious torque. CPU twin `BodyGpu::centre`.
fn centre_of(b: Body) -> vec3<f32> {
    return b.com.xyz + b.offset.xyz;
}

// Adds impulse j (N s) and angular impulse tq (N m s) to body `owner`'s sums from word `first`
// of its words (owner = id + 1).
fn add_impulse_to(owner: u32, first: u32, j: vec3<f32>, tq: vec3<f32>) {
    let base = (owner - 1u) * WORDS_PER_BODY + first;
    for (var a = 0u; a < 3u; a++) {
        add64(base + 2u * a, j[a]);
        add64(base + 6u + 2u * a, tq[a]);
    }
}

// A contact's or the friction's impulse on body `owner`.
fn add_impulse(owner: u32, j: vec3<f32>, tq: vec3<f32>) {
    add_impulse_to(owner, 0u, j, tq);
}

// A support term's impulse on body `owner` (body_support.wgsl), in sums of its own: the water
// keeps the whole of a support term's correction (a position constraint), the body its share.
fn add_support_impulse(owner: u32, j: vec3<f32>, tq: vec3<f32>) {
    add_impulse_to(owner, SUPPORT_SUMS, j, tq);
}

// The face of slot k's body (its layers m at x, from `moving_in`) that x sees as a virtual
// fluid (body_support.wgsl, body_friction.wgsl): above its top or below its bottom in x's
// column, its unit normal n into the water not steeper than MIN_NY, at distance d = gap |n_y|
// < h (C.radius, the gap the contact pass keeps, is not part of the body). xyz: n; w: d, or
// BIG when no face counts. CPU twin: `coupling::support::body_face`.
fn body_face(x: vec3<f32>, m: Moving) -> vec4<f32> {
    let none = vec4<f32>(0.0, 1.0, 0.0, BIG);
    if m.owner == 0u {
        return none;
    }
    let top = m.top.w - C.radius;
    let bot = m.bot.w + C.radius;
    var f = vec4<f32>(0.0);
    if x.y >= top {
        f = vec4<f32>(m.top.xyz, x.y - top);
    } else if x.y <= bot {
        f = vec4<f32>(m.bot.xyz, bot - x.y);
    } else {
        return none;
    }
    let l = length(f.xyz);
    if l == 0.0 || abs(f.y) < MIN_NY * l {
        return none;
    }
    let n = f.xyz / l;
    let d = f.w * abs(n.y);
    if d >= P.h {
        return none;
    }
    return vec4<f32>(n, d);
}

// The cover c at q (a point in the frame the heightmap was drawn in) of body `owner` in slot
// k: the share of q and the eight points h/2 from it (along x, z and the diagonals) whose
// texels hold the same body in the same slot. A body's face counts near the rim of its
// footprint (where air or free water lies beyond it) only by this much. CPU twin:
// `coupling::support::footprint_cover`.
fn footprint_cover(q: vec3<f32>, k: u32, owner: u32) -> f32 {
    let r = 0.5 * P.h;
    let e = r * 0.70710678;
    let around = array<vec3<f32>, 9>(
        vec3<f32>(0.0),
        vec3<f32>(r, 0.0, 0.0),
        vec3<f32>(-r, 0.0, 0.0),
        vec3<f32>(0.0, 0.0, r),
        vec3<f32>(0.0, 0.0, -r),
        vec3<f32>(e, 0.0, e),
        vec3<f32>(-e, 0.0, e),
        vec3<f32>(e, 0.0, -e),
        vec3<f32>(-e, 0.0, -e),
    );
    var n = 0u;
    for (var a = 0u; a < 9u; a++) {
        n += select(0u, 1u, textureLoad(top_o, texel_of(q + around[a]), k, 0).x == owner);
    }
    return f32(n) / 9.0;
}

// The moving bodies' friction on live particle i and its impulses on them (the stage
// `body_friction` of body_friction.wgsl, whose header gives the rule; also the second half of
// contact.wgsl's `contact_friction`).
fn add_body_friction(i: u32) {
    let x = pos[i].xyz;
    let occ = occupancy_of(x);
    if (occ & SLOT_BITS) == 0u {
        return;
    }
    let v0 = vel[i].xyz;
    var v = v0;
    for (var k = 0u; k < min(H.slots, MOVING_SLOTS); k++) {
        let m = moving_in(x, k, occ);
        let face = body_face(x, m);
        if face.w >= P.h {
            continue;
        }
        let n = face.xyz;
        let cpt = x - face.w * n;
        let body = bodies[m.owner - 1u];
        let vr = v - body.linvel.xyz - cross(body.angvel.xyz, cpt - centre_of(body));
        let vt = vr - dot(vr, n) * n;
        let c = footprint_cover(x - m.off, k, m.owner);
        let keep = max(1.0 - C.friction * c * wall_density_fraction(face.w, P.h) * state.dt, 0.0);
        let dv = (keep - 1.0) * vt;
        let j = -C.mass * dv; // on the body (N s)
        if !finite3(j) {
            continue;
        }
        v += dv;
        add_impulse(m.owner, j, cross(cpt - centre_of(body), j));
    }
    if any(v != v0) {
        vel[i] = vec4<f32>(v, vel[i].w);
    }
}
