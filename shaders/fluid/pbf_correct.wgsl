// PBF position correction (Macklin and Müller 2013), Jacobi: from the multipliers
// lambda_i = -C_i / (|grad_i|^2 + others_i + epsilon) (m^2) of pbf_density.wgsl (written again
// by a coupling pass that adds a solid's share) and the constraint terms (the same),
//   dx_i = omega (m / rho0) sum_j (lambda_i + lambda_j + s_corr) grad W_spiky(x_i - x_j) + lambda_i g_b
//   with s_corr = -k w (W_poly6(r) / W_poly6(dq))^n / S0 (w = state.scorr_scale, (dt / nominal)^2
//   in a substep the speed rule shortened, else 1) and g_b = grad_i - (m / rho0) sum_j
//   grad W_spiky, the boundary's (walls', solids') gradient;
// then x* + dx moved back inside the closed walls, in place: each invocation reads its own
// particle's position and writes it, and takes its neighbours' x*_j and lambda_j from `pos_lambda`
// (one load; the density sweep wrote x*_j there beside lambda_j), so the correction needs no
// second position array.
// The sum runs over the substep's neighbour lists (written by pbf_density.wgsl's listing sweep).
// A non-finite correction is dropped. The substep's last correction (RAW) also writes each
// particle's raw velocity v_i = (x*_i - x_i) / dt (m/s) from its corrected position and its
// start, and its density (kg/m^3), into `raw` in half precision (prelude `pack_raw`) for
// pbf_velocity.wgsl, whose neighbour loads then take one array instead of three. CPU twin: `sph::pbf2013::corrections`,
// `clamp_to_walls`, `velocities`.

// The exponent n of s_corr (PbfParams::scorr_n), compiled into the pipeline.
override SCORR_N: u32 = 4u;
// Whether this is the substep's last correction (it writes `raw`), compiled into the pipeline.
override RAW: bool = false;

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> pos_lambda: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> terms: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> list: array<u32>;
@group(0) @binding(6) var<storage, read> list_count: array<u32>;
@group(0) @binding(7) var<storage, read_write> state: SimState;
@group(0) @binding(8) var<storage, read> prev: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read> density: array<f32>;
@group(0) @binding(10) var<storage, read_write> raw: array<vec2<u32>>;

// The correction's sums over list entries first, first + step, ... of particle i (multiplier
// li): sum_j (li + lambda_j + s_corr) grad W and sum_j grad W, both times m / rho0.
struct Correction {
    dx: vec3<f32>,
    own: vec3<f32>,
}

// Neighbour j of particle i (at xi, multiplier li) with x*_j and lambda_j in xl, added to
// the sums when within h.
fn add_correction(c: ptr<function, Correction>, i: u32, xi: vec3<f32>, li: f32, sk: f32, j: u32, xl: vec4<f32>) {
    let d = xi - xl.xyz;
    let r2 = dot(d, d);
    if r2 < P.h2 {
        let g = pbf_grad(i, j, d, r2, P) * (P.mass / P.rest_density);
        let q = (P.h2 - r2) * P.scorr_inv;
        var s = 1.0;
        for (var e = 0u; e < SCORR_N; e++) {
            s *= q * q * q;
        }
        (*c).dx += (li + xl.w - sk * s) * g;
        (*c).own += g;
    }
}

// Two list entries a round (a packed list's word, or two words), both neighbours loaded
// before either is added (the loads of a round overlap), added in order: the sums of one
// entry a round, bit for bit.
fn correction_sums(i: u32, xi: vec3<f32>, li: f32, first: u32, step: u32) -> Correction {
    var c = Correction(vec3<f32>(0.0), vec3<f32>(0.0));
    // s_corr's factor k w, loaded once.
    let sk = P.scorr_k * state.scorr_scale;
    let cw = list_count[i];
    let n = list_kept(cw, P);
    if list_by_words(cw) {
        for (var w = first; 2u * w < n; w += step) {
            let j = packed_pair(i, list[list_word(i, w, P)]);
            correction_round(&c, i, xi, li, sk, j.x, j.y, 2u * w + 1u < n);
        }
        return c;
    }
    for (var k = first; k < n; k += 2u * step) {
        let second = k + step < n;
        let ja = list[list_word(i, k, P)];
        let jb = list[list_word(i, select(k, k + step, second), P)];
        correction_round(&c, i, xi, li, sk, ja, jb, second);
    }
    return c;
}

// One round of `correction_sums`: neighbours ja and (if `second`) jb.
fn correction_round(c: ptr<function, Correction>, i: u32, xi: vec3<f32>, li: f32, sk: f32, ja: u32, jb: u32, second: bool) {
    let xa = pos_lambda[ja];
    let xb = pos_lambda[jb];
    add_correction(c, i, xi, li, sk, ja, xa);
    if second {
        add_correction(c, i, xi, li, sk, jb, xb);
    }
}

// x* + dx of particle i from its sums, moved back inside the closed walls, in place.
fn store_corrected(i: u32, xi: vec3<f32>, li: f32, c: Correction) {
    let dx = P.omega * (c.dx + li * (terms[i].xyz - c.own));
    var x = xi + dx;
    if !finite3(x) {
        x = xi;
    }
    let xo = clamp_to_walls(x, P);
    pos[i] = vec4<f32>(xo, pos[i].w);
    if RAW {
        // pbf_velocity.wgsl's `raw_velocity`, the same f32 operations, in half precision.
        raw[i] = pack_raw((xo - prev[i].xyz) * (1.0 / state.dt), density[i]);
    }
}

@compute @workgroup_size(256)
fn pbf_correct(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= cell_start[P.num_cells] {
        return;
    }
    let xi = pos[i].xyz;
    let li = pos_lambda[i].w;
    store_corrected(i, xi, li, correction_sums(i, xi, li, 0u, 1u));
}

// The same correction with LANES invocations a particle (pbf_density.wgsl's
// `pbf_density_lanes`), for small particle counts; the first lane adds the partial sums in
// lane order.
var<workgroup> part_dx: array<vec3<f32>, 256>;
var<workgroup> part_own: array<vec3<f32>, 256>;

@compute @workgroup_size(256)
fn pbf_correct_lanes(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let id = lane_id(wid, nwg, lid);
    let valid = id.i < cell_start[P.num_cells];
    var c = Correction(vec3<f32>(0.0), vec3<f32>(0.0));
    var xi = vec3<f32>(0.0);
    var li = 0.0;
    if valid {
        xi = pos[id.i].xyz;
        li = pos_lambda[id.i].w;
        c = correction_sums(id.i, xi, li, id.part, LANES);
    }
    part_dx[lid] = c.dx;
    part_own[lid] = c.own;
    workgroupBarrier();
    if valid && id.part == 0u {
        for (var q = 1u; q < LANES; q++) {
            c.dx += part_dx[id.lp + q * PER_LANE_GROUP];
            c.own += part_own[id.lp + q * PER_LANE_GROUP];
        }
        store_corrected(id.i, xi, li, c);
    }
}
