// PBF velocity update (Macklin and Müller 2013): v_i = (x*_i - x_i) / dt from the corrected
// position and the substep's start (`prev`), then XSPH viscosity
//   v_i += c sum_{j != i} (m / rho_j) (v_j - v_i) W_poly6(r)
// with the neighbours' v_j taken the same way. The part of v_i the corrections added,
// v_i - v*_i (v*: the predicted velocity), is capped at state.v_cap = reach / nominal dt: a
// correction that does not shrink with the substep (a contact pushing water into water) moves
// the particle but does not turn into speed 1/dt times larger, which would shorten the next
// substep and run away (split-impulse stabilisation). Flags particles past an open face (escaped)
// and non-finite ones; reduces the substep's max |v| over the particles with a neighbour
// within h (`rule_speed`: what the speed rule follows). Last, the closed walls' friction
// (prelude `wall_friction`), then the speed limit |v| <= P.pbf_max_speed. XSPH sums over the substep's neighbour lists
// (written by pbf_density.wgsl's listing sweep). After the substep's last correction (RAW) a
// neighbour's raw velocity and density come from `raw`, which that correction wrote
// (pbf_correct.wgsl) in half precision (prelude `pack_raw`: 8 bytes, so a neighbour's loads
// take 24 bytes instead of 32, a fifth less time), one load a neighbour instead of three;
// else from the positions, the start and the densities. A particle's own raw velocity is
// always taken from its position and start, in full precision. CPU twin:
// `sph::pbf2013::velocities`, `xsph` (over `half_raw` neighbours),
// `sph::walls::wall_friction`, `sph::pbf2013::clamp_speed`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read_write> state: SimState;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> prev: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> density: array<f32>;
@group(0) @binding(6) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> list: array<u32>;
@group(0) @binding(8) var<storage, read> list_count: array<u32>;
@group(0) @binding(9) var<storage, read> raw: array<vec2<u32>>;

// Whether `raw` holds this substep's raw velocities (pbf_correct.wgsl), compiled in.
override RAW: bool = false;
var<workgroup> wg_vmax: atomic<u32>;

// v_i = (x*_i - x_i) / dt of particle i (m/s), in full precision (`raw` holds the
// neighbours' in half).
fn raw_velocity(i: u32, inv_dt: f32) -> vec3<f32> {
    return (pos[i].xyz - prev[i].xyz) * inv_dt;
}

// XSPH's sum over list entries first, first + step, ... of particle i:
// sum_j (m / rho_j) (v_j - v_i) W_poly6(r) without the factor c (m/s). Two entries a round
// (a packed list's word, or two words), both neighbours loaded before either is added, added
// in order.
fn xsph_sum(i: u32, xi: vec3<f32>, vi: vec3<f32>, inv_dt: f32, first: u32, step: u32) -> vec3<f32> {
    var dv = vec3<f32>(0.0);
    let cw = list_count[i];
    let n = list_kept(cw, P);
    if list_by_words(cw) {
        for (var w = first; 2u * w < n; w += step) {
            let j = packed_pair(i, list[list_word(i, w, P)]);
            xsph_round(&dv, xi, vi, inv_dt, j.x, j.y, 2u * w + 1u < n);
        }
        return dv;
    }
    for (var k = first; k < n; k += 2u * step) {
        let second = k + step < n;
        let ja = list[list_word(i, k, P)];
        let jb = list[list_word(i, select(k, k + step, second), P)];
        xsph_round(&dv, xi, vi, inv_dt, ja, jb, second);
    }
    return dv;
}

// One round of `xsph_sum`: neighbours ja and (if `second`) jb.
fn xsph_round(dv: ptr<function, vec3<f32>>, xi: vec3<f32>, vi: vec3<f32>, inv_dt: f32, ja: u32, jb: u32, second: bool) {
    let xa = pos[ja].xyz;
    let xb = pos[jb].xyz;
    *dv += xsph_pair(xi, vi, inv_dt, ja, xa);
    if second {
        *dv += xsph_pair(xi, vi, inv_dt, jb, xb);
    }
}

// Neighbour j at x_j of particle i's XSPH sum: (m / rho_j) (v_j - v_i) W_poly6(r) within h.
fn xsph_pair(xi: vec3<f32>, vi: vec3<f32>, inv_dt: f32, j: u32, xj: vec3<f32>) -> vec3<f32> {
    let d = xi - xj;
    let r2 = dot(d, d);
    if r2 < P.h2 {
        var vj: vec3<f32>;
        var rhoj: f32;
        if RAW {
            let q = unpack_raw(raw[j]);
            vj = q.xyz;
            rhoj = q.w;
        } else {
            vj = (xj - prev[j].xyz) * inv_dt;
            rhoj = density[j];
        }
        if rhoj > 0.0 {
            let w = P.h2 - r2;
            return (P.mass / rhoj * P.poly6 * w * w * w) * (vj - vi);
        }
    }
    return vec3<f32>(0.0);
}

// The new velocity of particle i from its raw velocity vi and XSPH's sum dv: the caps, the
// walls' friction, the speed limit and the flags; returns |v| of a particle still alive
// (0 else).
fn finish_velocity(i: u32, xi: vec3<f32>, vi: vec3<f32>, dv: vec3<f32>) -> f32 {
    let vp = vel[i].xyz;
    var vc = vi - vp;
    let lc = length(vc);
    if lc > state.v_cap {
        vc *= state.v_cap / lc;
    }
    // XSPH's share is capped likewise: it smooths the neighbours' raw velocities.
    var sm = P.xsph * dv;
    let ls = length(sm);
    if ls > state.v_cap {
        sm *= state.v_cap / ls;
    }
    var v = wall_friction(xi, vp + vc + sm, P, state.dt);
    let speed = length(v);
    if speed > P.pbf_max_speed {
        v *= P.pbf_max_speed / speed;
    }
    var escaped = false;
    for (var a = 0u; a < 3u; a++) {
        let below = xi[a] < P.domain_min[a] && (P.open_mask & (1u << (2u * a))) != 0u;
        let above = xi[a] > P.domain_max[a] && (P.open_mask & (1u << (2u * a + 1u))) != 0u;
        escaped = escaped || below || above;
    }
    var vmax = 0.0;
    if !(finite3(xi) && finite3(v)) {
        pos[i].w = FLAG_NON_FINITE;
        atomicAdd(&state.removed_non_finite, 1u);
        atomicAdd(&state.pending, 1u);
    } else if escaped {
        pos[i].w = FLAG_ESCAPED;
        atomicAdd(&state.removed_escaped, 1u);
        atomicAdd(&state.pending, 1u);
    } else {
        vmax = length(v);
    }
    vel[i] = vec4<f32>(v, 0.0);
    return vmax;
}

// The speed the speed rule sees of particle i moving at `speed`: 0 for a particle with no
// neighbour within h in this substep's list (a lone drop in flight has no constraint a long
// move could break, and the contact search follows its whole segment), so that one fast
// drop does not raise every particle's substeps for the frames of its flight.
fn rule_speed(i: u32, speed: f32) -> f32 {
    return select(0.0, speed, list_total(list_count[i]) > 0u);
}

// The workgroup's largest |v| into the substep's.
fn reduce_vmax(lid: u32, vmax: f32) {
    atomicMax(&wg_vmax, bitcast<u32>(vmax));
    workgroupBarrier();
    if lid == 0u {
        atomicMax(&state.v_max, atomicLoad(&wg_vmax));
    }
}

@compute @workgroup_size(256)
fn pbf_velocity(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    var vmax = 0.0;
    if i < cell_start[P.num_cells] && pos[i].w == FLAG_ALIVE {
        let inv_dt = 1.0 / state.dt;
        let xi = pos[i].xyz;
        let vi = raw_velocity(i, inv_dt);
        let v = finish_velocity(i, xi, vi, xsph_sum(i, xi, vi, inv_dt, 0u, 1u));
        vmax = rule_speed(i, v);
    }
    reduce_vmax(lid, vmax);
}

// The same update with LANES invocations a particle (lane l takes list entries l, l + LANES,
// ..., or a packed list's words; pbf_density.wgsl's `pbf_density_lanes`), for small particle counts; the first lane adds
// the partial sums in lane order and finishes.
var<workgroup> part_dv: array<vec3<f32>, 256>;

@compute @workgroup_size(256)
fn pbf_velocity_lanes(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let id = lane_id(wid, nwg, lid);
    let valid = id.i < cell_start[P.num_cells] && pos[id.i].w == FLAG_ALIVE;
    let inv_dt = 1.0 / state.dt;
    var xi = vec3<f32>(0.0);
    var vi = vec3<f32>(0.0);
    var dv = vec3<f32>(0.0);
    if valid {
        xi = pos[id.i].xyz;
        vi = raw_velocity(id.i, inv_dt);
        dv = xsph_sum(id.i, xi, vi, inv_dt, id.part, LANES);
    }
    part_dv[lid] = dv;
    workgroupBarrier();
    var vmax = 0.0;
    if valid && id.part == 0u {
        for (var q = 1u; q < LANES; q++) {
            dv += part_dv[id.lp + q * PER_LANE_GROUP];
        }
        vmax = rule_speed(id.i, finish_velocity(id.i, xi, vi, dv));
    }
    reduce_vmax(lid, vmax);
}
