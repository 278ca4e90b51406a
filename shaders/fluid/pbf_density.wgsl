// PBF density constraint (Macklin and Müller 2013), one sweep over the neighbours at the
// current positions x*:
//   rho_i = m sum_j W_poly6(r) + rho0 Phi_walls (kg/m^3), j = i included;
//   grad_i = d C_i / d x_i = (m / rho0) sum_j grad W_spiky(x_i - x_j) - sum_walls Phi'(d) n (1/m);
//   others_i = sum_{j != i} |(m / rho0) grad W_spiky|^2 (1/m^2);
// stored as density, neighbours and terms = (grad, others), with lambda_i from them (prelude
// `pbf_lambda_of`) stored beside x*_i, (x*_i, lambda_i), so that the correction takes a
// neighbour's position and multiplier in one load: no pass runs between the density and the
// correction. A coupling pass
// that adds the solids' share to a particle's terms (coupling/ground_support.wgsl,
// body_support.wgsl) writes that particle's lambda again from them.
// Two entry points: `pbf_density_listing`, the first sweep after the grid, visits the 27
// cells' candidates and writes the substep's neighbour lists as it goes (the sorted j != i
// with r < h, entry k of particle i at list[list_word(i, k)]; the first P.list_len kept,
// the full count stored, the frame's largest in state.max_neighbours); `pbf_density`, every
// later sweep, sums over those lists (pairs that left h since drop out by the r < h test), as
// pbf_correct and pbf_velocity do. CPU twins: `sph::pbf2013::constraint_terms`,
// `neighbour_lists`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> density: array<f32>;
@group(0) @binding(4) var<storage, read_write> neighbours: array<u32>;
@group(0) @binding(5) var<storage, read_write> terms: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> list: array<u32>;
@group(0) @binding(7) var<storage, read_write> list_count: array<u32>;
@group(0) @binding(8) var<storage, read_write> state: SimState;
@group(0) @binding(9) var<storage, read_write> pos_lambda: array<vec4<f32>>;

// The sums of particle i: poly6 (without its factor), neighbours within h (itself included),
// the constraint gradient over the neighbours and its squares.
struct Sums {
    w: f32,
    count: u32,
    grad: vec3<f32>,
    others: f32,
}

// The particle itself: W_poly6(0) and one neighbour.
fn own_sums() -> Sums {
    return Sums(P.h2 * P.h2 * P.h2, 1u, vec3<f32>(0.0), 0.0);
}

// Neighbour j != i at d = x_i - x_j, r^2 = |d|^2 < h^2.
fn add_pair(s: ptr<function, Sums>, i: u32, j: u32, d: vec3<f32>, r2: f32) {
    let w = P.h2 - r2;
    (*s).w += w * w * w;
    (*s).count += 1u;
    let g = pbf_grad(i, j, d, r2, P) * (P.mass / P.rest_density);
    (*s).grad += g;
    (*s).others += dot(g, g);
}

fn store(i: u32, xi: vec3<f32>, s: Sums) {
    let walls = wall_terms(xi, P);
    let rho = P.mass * P.poly6 * s.w + P.rest_density * walls.w;
    let t = vec4<f32>(s.grad - walls.xyz, s.others);
    density[i] = rho;
    neighbours[i] = s.count;
    terms[i] = t;
    pos_lambda[i] = vec4<f32>(xi, pbf_lambda_of(rho, t, P));
}

// Candidate j at d = x_i - x_j of the listing sweep: within h (and not i), it is entry n of
// i's list (kept while n < P.list_len, as is its share of the sums) and n counts it.
fn list_candidate(s: ptr<function, Sums>, n: ptr<function, u32>, i: u32, j: u32, d: vec3<f32>) {
    let r2 = dot(d, d);
    if r2 < P.h2 && j != i {
        if *n < P.list_len {
            list[list_word(i, *n, P)] = j;
            add_pair(s, i, j, d, r2);
        }
        *n += 1u;
    }
}

var<workgroup> wg_most: atomic<u32>;

@compute @workgroup_size(256)
fn pbf_density_listing(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    var n = 0u;
    if i < cell_start[P.num_cells] {
        let xi = pos[i].xyz;
        let c = cell_coords(xi, P);
        var s = own_sums();
        for (var dz = -1; dz <= 1; dz++) {
            for (var dy = -1; dy <= 1; dy++) {
                let rr = row_near(xi, c, dy, dz, P);
                if rr.x == rr.y {
                    continue;
                }
                let b = cell_start[rr.y];
                for (var j = cell_start[rr.x]; j < b; j++) {
                    list_candidate(&s, &n, i, j, xi - pos[j].xyz);
                }
            }
        }
        list_count[i] = n;
        store(i, xi, s);
    }
    atomicMax(&wg_most, n);
    workgroupBarrier();
    if lid == 0u {
        atomicMax(&state.max_neighbours, atomicLoad(&wg_most));
    }
}

@compute @workgroup_size(256)
fn pbf_density(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= cell_start[P.num_cells] {
        return;
    }
    let xi = pos[i].xyz;
    store(i, xi, list_sums(own_sums(), i, xi, 0u, 1u));
}

// `s` plus the pairs within h of particle i over list entries first, first + step, ...: two
// entries a round, both neighbours loaded before either is added, added in order.
fn list_sums(s0: Sums, i: u32, xi: vec3<f32>, first: u32, step: u32) -> Sums {
    var s = s0;
    let n = list_kept(list_count[i], P);
    for (var k = first; k < n; k += 2u * step) {
        let second = k + step < n;
        let ja = list[list_word(i, k, P)];
        let jb = list[list_word(i, select(k, k + step, second), P)];
        let da = xi - pos[ja].xyz;
        let db = xi - pos[jb].xyz;
        let ra = dot(da, da);
        if ra < P.h2 {
            add_pair(&s, i, ja, da, ra);
        }
        let rb = dot(db, db);
        if second && rb < P.h2 {
            add_pair(&s, i, jb, db, rb);
        }
    }
    return s;
}

// The later sweeps with LANES invocations a particle, for small particle counts, where one
// invocation a particle leaves the GPU mostly idle, each waiting on its own loads (as
// density.wgsl's `density_split`): lane l (invocations l PER_LANE_GROUP ..) takes list entries
// l, l + LANES, ..., so a subgroup reads consecutive particles' entries. The lanes' partial
// sums go through workgroup memory and the first lane adds them in lane order: deterministic,
// and the sums of `pbf_density` up to rounding.
var<workgroup> part_w: array<f32, 256>;
var<workgroup> part_g: array<vec4<f32>, 256>;
var<workgroup> part_n: array<u32, 256>;

@compute @workgroup_size(256)
fn pbf_density_lanes(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let id = lane_id(wid, nwg, lid);
    let valid = id.i < cell_start[P.num_cells];
    var xi = vec3<f32>(0.0);
    var s = Sums(0.0, 0u, vec3<f32>(0.0), 0.0);
    if valid {
        xi = pos[id.i].xyz;
        s = list_sums(s, id.i, xi, id.part, LANES);
    }
    part_w[lid] = s.w;
    part_g[lid] = vec4<f32>(s.grad, s.others);
    part_n[lid] = s.count;
    workgroupBarrier();
    if valid && id.part == 0u {
        var t = own_sums();
        for (var q = 0u; q < LANES; q++) {
            let l = id.lp + q * PER_LANE_GROUP;
            t.w += part_w[l];
            t.grad += part_g[l].xyz;
            t.others += part_g[l].w;
            t.count += part_n[l];
        }
        store(id.i, xi, t);
    }
}
