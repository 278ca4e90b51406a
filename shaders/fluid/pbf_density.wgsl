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
// with r < h, entry k of particle i at list[list_word(i, k)], or packed two to a word where
// they fit (prelude `LIST_PACKED`); the first P.list_len kept,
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

// Whether particle i in cell c packs its list (prelude `LIST_PACKED`): every candidate of its
// rows lies in the cells from (c.x - k, c.y - 1, c.z - 1) to (c.x + k, c.y + 1, c.z + 1),
// which are consecutive in the sorted order, so within [lo, hi) of their starts.
fn list_packs(i: u32, c: vec3<u32>) -> bool {
    let k = P.split_x;
    let low = vec3<u32>(max(c.x, k) - k, max(c.y, 1u) - 1u, max(c.z, 1u) - 1u);
    let high = min(c + vec3<u32>(k, 1u, 1u), P.dims - vec3<u32>(1u));
    let lo = cell_start[cell_index(low, P)];
    let hi = cell_start[cell_index(high, P) + 1u];
    // i outside [lo, hi) wraps to a large difference: whole words.
    return i - lo <= P.list_reach && hi - i <= P.list_reach;
}

// The listing's state: the neighbours found, and a packed list's entry waiting for its word's
// other half.
struct Listing {
    n: u32,
    half: u32,
}

// Candidate j at d = x_i - x_j of the listing sweep: within h (and not i), it is entry n of
// i's list (kept while n < P.list_len, as is its share of the sums) and n counts it.
fn list_candidate(s: ptr<function, Sums>, l: ptr<function, Listing>, packed: bool, i: u32, j: u32, d: vec3<f32>) {
    let r2 = dot(d, d);
    if r2 < P.h2 && j != i {
        let n = (*l).n;
        if n < P.list_len {
            if !packed {
                list[list_word(i, n, P)] = j;
            } else if (n & 1u) == 0u {
                (*l).half = (j - i) & 0xffffu;
            } else {
                list[list_word(i, n >> 1u, P)] = (*l).half | ((j - i) << 16u);
            }
            add_pair(s, i, j, d, r2);
        }
        (*l).n = n + 1u;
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
    var l = Listing(0u, 0u);
    if i < cell_start[P.num_cells] {
        let xi = pos[i].xyz;
        let c = cell_coords(xi, P);
        let packed = LIST_PACK && list_packs(i, c);
        var s = own_sums();
        for (var dz = -1; dz <= 1; dz++) {
            for (var dy = -1; dy <= 1; dy++) {
                let rr = row_near(xi, c, dy, dz, P);
                if rr.x == rr.y {
                    continue;
                }
                let b = cell_start[rr.y];
                var j = cell_start[rr.x];
                // Four candidates a round, all loaded before any is listed (in order, so the
                // lists and sums are those of one a round, bit for bit).
                for (; j + 3u < b; j += 4u) {
                    let xa = pos[j].xyz;
                    let xb = pos[j + 1u].xyz;
                    let xc = pos[j + 2u].xyz;
                    let xd = pos[j + 3u].xyz;
                    list_candidate(&s, &l, packed, i, j, xi - xa);
                    list_candidate(&s, &l, packed, i, j + 1u, xi - xb);
                    list_candidate(&s, &l, packed, i, j + 2u, xi - xc);
                    list_candidate(&s, &l, packed, i, j + 3u, xi - xd);
                }
                for (; j < b; j++) {
                    list_candidate(&s, &l, packed, i, j, xi - pos[j].xyz);
                }
            }
        }
        let kept = min(l.n, P.list_len);
        if packed && (kept & 1u) == 1u {
            list[list_word(i, kept >> 1u, P)] = l.half;
        }
        list_count[i] = l.n | select(0u, LIST_PACKED, packed);
        store(i, xi, s);
    }
    let n = l.n;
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
// entries a round (a packed list's word, or two words), both neighbours loaded before either
// is added, added in order.
fn list_sums(s0: Sums, i: u32, xi: vec3<f32>, first: u32, step: u32) -> Sums {
    var s = s0;
    let cw = list_count[i];
    let n = list_kept(cw, P);
    if list_by_words(cw) {
        for (var w = first; 2u * w < n; w += step) {
            let j = packed_pair(i, list[list_word(i, w, P)]);
            list_round(&s, i, xi, j.x, j.y, 2u * w + 1u < n);
        }
        return s;
    }
    for (var k = first; k < n; k += 2u * step) {
        let second = k + step < n;
        let ja = list[list_word(i, k, P)];
        let jb = list[list_word(i, select(k, k + step, second), P)];
        list_round(&s, i, xi, ja, jb, second);
    }
    return s;
}

// One round of `list_sums`: neighbours ja and (if `second`) jb.
fn list_round(s: ptr<function, Sums>, i: u32, xi: vec3<f32>, ja: u32, jb: u32, second: bool) {
    let da = xi - pos[ja].xyz;
    let db = xi - pos[jb].xyz;
    let ra = dot(da, da);
    if ra < P.h2 {
        add_pair(s, i, ja, da, ra);
    }
    let rb = dot(db, db);
    if second && rb < P.h2 {
        add_pair(s, i, jb, db, rb);
    }
}

// The later sweeps with LANES invocations a particle, for small particle counts, where one
// invocation a particle leaves the GPU mostly idle, each waiting on its own loads (as
// density.wgsl's `density_split`): lane l (invocations l PER_LANE_GROUP ..) takes list entries
// l, l + LANES, ... (a packed list's words l, l + LANES, ...: entries 2l, 2l + 1, ...), so a
// subgroup reads consecutive particles' entries. The lanes' partial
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
