// The fluid's prelude: GPU structs (mirrored by `src/fluid/buffers.rs`), constants and pure
// helpers of the solver, for its own passes and for the modules that read its particles
// (the surface, the coupling). Bindings are declared by each pass file, or by `view.wgsl` /
// `access.wgsl` for passes of other modules.

const SKIP: u32 = 0xffffffffu;
const FLAG_ALIVE: f32 = 0.0;
const FLAG_ESCAPED: f32 = 1.0;
const FLAG_NON_FINITE: f32 = 2.0;
const FLAG_DRAINED: f32 = 3.0;
const SINK_SPHERE: u32 = 1u;
const QUERY_COLUMN: f32 = 1.0;
const BIG: f32 = 1.0e30;
const COINCIDENT_DIR: vec3<f32> = vec3<f32>(0.48, 0.6, 0.64);
// The split entry points take several invocations a particle: PBF's list sweeps' `_lanes`
// LANES, PER_LANE_GROUP particles a workgroup (`fluid::passes::pbf`), lane l over list
// entries l, l + LANES, ...; WCSPH's neighbour sweeps' `_split` (density.wgsl, forces.wgsl)
// ROWS, PER_ROW_GROUP particles a workgroup (`fluid::passes::rows`), one per neighbour row
// in the visiting order.
const LANES: u32 = 4u;
const PER_LANE_GROUP: u32 = 64u;
const ROWS: u32 = 9u;
const PER_ROW_GROUP: u32 = 28u;

// Invocation `lid` of workgroup `wid` of a split entry point: its particle i, its part (the
// lane or the row it takes) and the particle's place lp in the workgroup.
struct SplitId {
    i: u32,
    part: u32,
    lp: u32,
}

// Lanes lane-major: the lanes' partial sums sit at lp + q PER_LANE_GROUP, so a subgroup
// reads consecutive particles' list entries.
fn lane_id(wid: vec3<u32>, nwg: vec3<u32>, lid: u32) -> SplitId {
    let lp = lid % PER_LANE_GROUP;
    return SplitId((wid.y * nwg.x + wid.x) * PER_LANE_GROUP + lp, lid / PER_LANE_GROUP, lp);
}

// Rows particle-major: the rows' partial sums sit at lp ROWS + row.
fn row_id(wid: vec3<u32>, nwg: vec3<u32>, lid: u32) -> SplitId {
    let lp = lid / ROWS;
    return SplitId((wid.y * nwg.x + wid.x) * PER_ROW_GROUP + lp, lid % ROWS, lp);
}

// Cells of neighbour row `row` (0..ROWS, dz outer, dy inner, as the whole sweeps visit them)
// about x in cell c: `row_near` at dy = row % 3 - 1, dz = row / 3 - 1.
fn row_of(x: vec3<f32>, c: vec3<u32>, row: u32, sp: SimParams) -> vec2<u32> {
    return row_near(x, c, i32(row % 3u) - 1, i32(row / 3u) - 1, sp);
}

// Simulation constants, SI units (uniform, written once).
struct SimParams {
    domain_min: vec3<f32>,
    h: f32,                 // support radius (m)
    domain_max: vec3<f32>,
    mass: f32,              // particle mass (kg)
    gravity: vec3<f32>,     // m/s^2
    rest_density: f32,      // kg/m^3
    dims: vec3<u32>,        // grid cells per axis
    num_cells: u32,
    inv_cell: f32,          // 1 / cell size (1/m), y and z
    stiffness: f32,         // k of p = k (rho - rho0) (m^2/s^2)
    viscosity: f32,         // mu (Pa s)
    restitution: f32,       // wall restitution e
    poly6: f32,             // 315 / (64 pi h^9)
    spiky_grad: f32,        // 45 / (pi h^6)
    visc_lap: f32,          // 45 / (pi h^6)
    h2: f32,                // h^2
    open_mask: u32,         // bit 2a: face -a open, bit 2a+1: face +a open
    courant: f32,           // lambda
    sound_speed: f32,       // c = sqrt(k)
    coincident: f32,        // below this distance a pair pushes along COINCIDENT_DIR (m)
    negative_scale: f32,    // scale of negative pressures (0: clamped, 1: as is)
    max_debt: f32,          // most simulated time carried into the next frame (s)
    solver: u32,            // 0 Müller 2003 (WCSPH), 1 position based (PBF)
    pbf_eps: f32,           // PBF: relaxation epsilon of lambda (1/m^2)
    scorr_k: f32,           // PBF: s_corr's k over the rest gradient sum S0 (m^2)
    scorr_n: u32,           // PBF: s_corr's exponent n (pbf_correct compiles it in: SCORR_N)
    scorr_inv: f32,         // PBF: 1 / (h^2 - dq^2) (1/m^2)
    xsph: f32,              // PBF: XSPH viscosity c
    omega: f32,             // PBF: over-relaxation of the correction
    pbf_reach: f32,         // PBF: most a particle may move in one substep (m)
    pbf_substeps: u32,      // PBF: substeps per frame asked for
    wall_friction: f32,     // PBF: friction rate k of the closed walls (1/s)
    boundary_shift: f32,    // virtual fluid begins this far in front of every boundary face (m)
    pbf_cap_reach: f32,     // PBF: most a substep's corrections may move a particle (m)
    list_len: u32,          // PBF: entries of each particle's neighbour list
    list_stride: u32,       // PBF: the lists' stride (capacity), in chunks (`list_word`)
    pbf_max_speed: f32,     // PBF: speed limit of the final velocities (m/s; f32 max: none)
    split_x: u32,           // grid cells per cell size in x, k
    inv_cell_x: f32,        // k / cell size (1/m), x
    list_reach: u32,        // PBF: a list is packed where its candidates lie this close in index (`list_packs`)
}

// Per-step request (uniform, written by each step call).
struct FrameParams {
    dt: f32,                // frame dt (adaptive) or the substep dt (fixed)
    substeps: u32,          // substeps encoded for this frame
    serial: u32,            // changes every step call
    mode: u32,              // 0 adaptive, 1 fixed
}

// GPU-side counters and reductions (storage, read_write).
struct SimState {
    count: atomic<u32>,             // entries in the current particle arrays
    pending: atomic<u32>,           // of which flagged for removal at the next grid build
    removed_non_finite: atomic<u32>,
    removed_escaped: atomic<u32>,
    v_max: atomic<u32>,        // max |v| of this substep (f32 bits, >= 0)
    a_max: atomic<u32>,        // max |a| of this substep
    penetration: atomic<u32>,  // deepest wall penetration this step (m)
    substeps_left: u32,
    dt: f32,                        // current substep (s)
    remaining: f32,                 // simulated time still owed (s)
    v_max_prev: f32,
    a_max_prev: f32,
    serial: u32,
    substeps_lo: u32,
    substeps_hi: u32,
    drained_new: atomic<u32>,       // removed by sinks since the last emit_reserve
    emitted_lo: u32,                // particles emitted by faucets since creation (64 bits)
    emitted_hi: u32,
    drained_lo: u32,                // particles removed by sinks since creation (64 bits)
    drained_hi: u32,
    paused: u32,                    // faucets that did not fit in the capacity last frame
    v_cap: f32,                     // PBF: most speed a substep's corrections may add (m/s)
    max_neighbours: atomic<u32>,    // PBF: most neighbours within h (self excluded) this frame
    scorr_scale: f32,               // PBF: s_corr's weight this substep, min(dt / nominal, 1)^2
}

// Water queries of one frame (uniform, written when they change).
struct QueryFrame {
    count: u32,                     // queries in use
    spacing: f32,                   // rest spacing s (m)
    _q0: u32,
    _q1: u32,
}

// Faucets and sinks of one frame (uniform, written by each step call).
struct EmitFrame {
    faucets: u32,                   // faucet records in use
    requested: u32,                 // particles all faucets ask for this frame
    sinks: u32,                     // sink records in use
    _e0: u32,
}

// One faucet's emission this frame (`sources::Faucet`, storage).
struct FaucetGpu {
    origin: vec3<f32>,              // nozzle centre (m)
    speed: f32,                     // exit speed u (m/s)
    dir: vec3<f32>,                 // unit exit direction
    age0: f32,                      // age of the newest layer (s)
    period: f32,                    // time between layers T (s)
    layers: u32,                    // layers this frame
    lattice_start: u32,             // first of its lattice offsets
    lattice_len: u32,               // lattice points per layer
    request_start: u32,             // its first particle among the frame's request
    id_base: u32,                   // id of its first particle this frame
    _f0: u32,
    _f1: u32,
}

// A sink (`sources::Sink`, storage): box a.xyz..b.xyz, or sphere centre a.xyz radius a.w.
struct SinkGpu {
    kind: u32,                      // 0 box, SINK_SPHERE
    _k0: u32,
    _k1: u32,
    _k2: u32,
    a: vec4<f32>,
    b: vec4<f32>,
}

// Exponent bits all set: inf or NaN. WGSL may assume NaN never occurs, so test the bits.
fn finite3(v: vec3<f32>) -> bool {
    let e = bitcast<vec3<u32>>(v) & vec3<u32>(0x7f800000u);
    return all(e != vec3<u32>(0x7f800000u));
}

fn cell_coords(p: vec3<f32>, sp: SimParams) -> vec3<u32> {
    let g = floor((p - sp.domain_min) * vec3<f32>(sp.inv_cell_x, sp.inv_cell, sp.inv_cell));
    return vec3<u32>(clamp(g, vec3<f32>(0.0), vec3<f32>(sp.dims - vec3<u32>(1u))));
}

fn cell_index(c: vec3<u32>, sp: SimParams) -> u32 {
    return c.x + sp.dims.x * (c.y + sp.dims.y * c.z);
}

// A particle's cell in the grid's count (grid_count, and pbf_predict which counts at x*): SKIP
// for one that is not alive, NON_FINITE_CELL for one whose x or v is not finite (the caller
// quarantines it: counted in state.removed_non_finite, left out of the sorted arrays).
const NON_FINITE_CELL: u32 = 0xfffffffeu;
fn grid_cell_of(x: vec4<f32>, v: vec3<f32>, sp: SimParams) -> u32 {
    if x.w != FLAG_ALIVE {
        return SKIP;
    }
    if !(finite3(x.xyz) && finite3(v)) {
        return NON_FINITE_CELL;
    }
    return cell_index(cell_coords(x.xyz, sp), sp);
}

// Cells [first, end) of the x-row through cell c offset by (dy, dz): the 2k + 1 cells
// x-k..x+k (k = split_x cells a cell size in x: (2 + 1/k) h of the row), contiguous in
// x-fastest order. Empty when the row is off the grid.
fn row_cells(c: vec3<u32>, dy: i32, dz: i32, sp: SimParams) -> vec2<u32> {
    let y = i32(c.y) + dy;
    let z = i32(c.z) + dz;
    if y < 0 || z < 0 || y >= i32(sp.dims.y) || z >= i32(sp.dims.z) {
        return vec2<u32>(0u, 0u);
    }
    let row = sp.dims.x * (u32(y) + sp.dims.y * u32(z));
    let x0 = max(c.x, sp.split_x) - sp.split_x;
    let x1 = min(c.x + sp.split_x, sp.dims.x - 1u);
    return vec2<u32>(row + x0, row + x1 + 1u);
}

// Slack of `row_near` (cells): a thousandth of a cell for the pair distance's rounding and a
// few ulps of the largest cell coordinate for the cells', so that the trim never drops a pair
// closer than h.
fn near_slack(sp: SimParams) -> f32 {
    return 1e-3 + 4e-7 * f32(max(sp.dims.x, max(sp.dims.y, sp.dims.z)));
}

// Gap (cells) from grid coordinate g, in cell c, to the slab of the row offset by d: 0 for
// d = 0.
fn slab_gap(g: f32, c: u32, d: i32) -> f32 {
    if d > 0 {
        return f32(i32(c) + d) - g;
    }
    if d < 0 {
        return g - f32(i32(c) + d + 1);
    }
    return 0.0;
}

// The cells of `row_cells(c, dy, dz)` that can hold a particle within h of x (in cell c):
// none when the row's y-z slab lies h or more from x (distance e), else those overlapping
// [x - r, x + r] in x with r = sqrt(h^2 - e^2), both with `near_slack` cells to spare. The
// same pairs in the same order as the whole row, from about a quarter fewer candidates (the
// 3 x 3 rows cut to the cells the sphere of radius h touches: 22.5 -> 16.5 h^3 at k = 2).
// Positions outside the grid count as on its border (as `cell_coords` clamps them). CPU
// twin: `sph::grid::GridSpec::row_near`.
fn row_near(x: vec3<f32>, c: vec3<u32>, dy: i32, dz: i32, sp: SimParams) -> vec2<u32> {
    let whole = row_cells(c, dy, dz, sp);
    if whole.x == whole.y {
        return whole;
    }
    let scale = vec3<f32>(sp.inv_cell_x, sp.inv_cell, sp.inv_cell);
    let g = clamp((x - sp.domain_min) * scale, vec3<f32>(0.0), vec3<f32>(sp.dims));
    let slack = near_slack(sp);
    let ey = max(slab_gap(g.y, c.y, dy) - slack, 0.0) / sp.inv_cell;
    let ez = max(slab_gap(g.z, c.z, dz) - slack, 0.0) / sp.inv_cell;
    let rest = sp.h2 - ey * ey - ez * ez;
    if rest <= 0.0 {
        return vec2<u32>(0u, 0u);
    }
    // The whole row trimmed to [x - r, x + r]; its first cell (x = 0) is a multiple of dims.x.
    let reach = sqrt(rest) * sp.inv_cell_x + slack;
    let row = i32(whole.x - whole.x % sp.dims.x);
    let first = max(i32(floor(g.x - reach)) + row, i32(whole.x));
    let end = min(i32(floor(g.x + reach)) + row + 1, i32(whole.y));
    if end <= first {
        return vec2<u32>(0u, 0u);
    }
    return vec2<u32>(u32(first), u32(end));
}

// Equation of state p = k (rho - rho0), negative part scaled (Pa).
fn pressure(rho: f32, sp: SimParams) -> f32 {
    let q = sp.stiffness * (rho - sp.rest_density);
    return select(q, q * sp.negative_scale, q < 0.0);
}

// Closed walls as a virtual fluid at rest density (CPU twin and derivation: src/sph/walls.rs).
// Phi(d): share of the poly6 kernel behind a wall at distance d (d < 0, a particle behind the
// plane: Phi(0) = 1/2, the contact pass's to resolve).
fn wall_density_fraction(sd: f32, h: f32) -> f32 {
    let d = max(sd, 0.0);
    if d >= h {
        return 0.0;
    }
    let t = d / h;
    let t2 = t * t;
    let t3 = t2 * t;
    let f = t3 / 3.0 - 3.0 * t3 * t2 / 5.0 + 3.0 * t3 * t2 * t2 / 7.0 - t3 * t3 * t3 / 9.0;
    let w = 1.0 - t2;
    return 315.0 / 32.0 * (16.0 / 315.0 - f - t * w * w * w * w / 8.0);
}

// -dPhi/dd = 315 / (256 h) (1 - t^2)^4 (1/m), at d = 0 for d < 0.
fn wall_density_slope(sd: f32, h: f32) -> f32 {
    let d = max(sd, 0.0);
    if d >= h {
        return 0.0;
    }
    let t = d / h;
    let w = 1.0 - t * t;
    return 315.0 / (256.0 * h) * w * w * w * w;
}

// Phi(d - shift) and -dPhi/dd there: the terms of a fixed boundary's face at distance d (the
// closed walls, the ground), their virtual fluid beginning sp.boundary_shift in front of the
// face (`sph::walls::boundary_fraction`; moving bodies' faces take Phi(d)).
fn boundary_fraction(d: f32, sp: SimParams) -> f32 {
    return wall_density_fraction(d - sp.boundary_shift, sp.h);
}

fn boundary_slope(d: f32, sp: SimParams) -> f32 {
    return wall_density_slope(d - sp.boundary_shift, sp.h);
}

// Over closed faces within h: (sum -dPhi/dd n, 1 - prod (1 - Phi)).
fn wall_terms(x: vec3<f32>, sp: SimParams) -> vec4<f32> {
    var inside = 1.0;
    var g = vec3<f32>(0.0);
    for (var a = 0u; a < 3u; a++) {
        var n = vec3<f32>(0.0);
        n[a] = 1.0;
        if (sp.open_mask & (1u << (2u * a))) == 0u {
            let d = x[a] - sp.domain_min[a];
            if d < sp.h {
                inside *= 1.0 - boundary_fraction(d, sp);
                g += boundary_slope(d, sp) * n;
            }
        }
        if (sp.open_mask & (1u << (2u * a + 1u))) == 0u {
            let d = sp.domain_max[a] - x[a];
            if d < sp.h {
                inside *= 1.0 - boundary_fraction(d, sp);
                g -= boundary_slope(d, sp) * n;
            }
        }
    }
    return vec4<f32>(g, 1.0 - inside);
}

// PBF wall friction: v_t <- v_t max(0, 1 - k Phi(d) dt) along each closed wall within h
// (`sph::walls::wall_friction`).
fn wall_friction(x: vec3<f32>, v: vec3<f32>, sp: SimParams, dt: f32) -> vec3<f32> {
    var out = v;
    for (var a = 0u; a < 3u; a++) {
        for (var side = 0u; side < 2u; side++) {
            if (sp.open_mask & (1u << (2u * a + side))) != 0u {
                continue;
            }
            var n = vec3<f32>(0.0);
            n[a] = select(1.0, -1.0, side == 1u);
            let d = select(x[a] - sp.domain_min[a], sp.domain_max[a] - x[a], side == 1u);
            if d < sp.h {
                let normal = dot(out, n) * n;
                let keep = max(1.0 - sp.wall_friction * boundary_fraction(d, sp) * dt, 0.0);
                out = normal + (out - normal) * keep;
            }
        }
    }
    return out;
}

// PBF: grad W_spiky(x_i - x_j) (1/m^4) for r^2 = |d|^2 < h^2, along d / r, or along
// +-COINCIDENT_DIR by sorted order when the two coincide (as the Müller 2003 forces).
fn pbf_grad(i: u32, j: u32, d: vec3<f32>, r2: f32, sp: SimParams) -> vec3<f32> {
    let r = sqrt(r2);
    var r_hat = select(-COINCIDENT_DIR, COINCIDENT_DIR, i > j);
    if r > sp.coincident {
        r_hat = d / r;
    }
    let hr = sp.h - r;
    return (-sp.spiky_grad * hr * hr) * r_hat;
}

// PBF: the constraint multiplier lambda_i = -C_i / (|grad_i|^2 + others_i + epsilon) (m^2),
// C_i = max(rho_i / rho0 - 1, 0), from the density and the constraint terms t = (grad, others)
// (pbf_density.wgsl; after a solid's share, coupling/prelude.wgsl and body_support.wgsl).
fn pbf_lambda_of(rho: f32, t: vec4<f32>, sp: SimParams) -> f32 {
    let c = max(rho / sp.rest_density - 1.0, 0.0);
    return -c / (dot(t.xyz, t.xyz) + t.w + sp.pbf_eps);
}

// PBF neighbour lists: the word of entry k of particle i, and how many of a particle's `count`
// neighbours its list kept. The lists are interleaved by chunks of c = 2^LIST_SHIFT entries
// (`sph::pbf2013::list_shift`, a pipeline constant of the passes that read or write the
// lists, so the index is a constant shift): chunk k / c of particle i is the c words at
// ((k / c) stride + i) c, so the readers of entry k for consecutive particles read
// consecutive chunks, and the listing, whose invocations are each at an entry of their own,
// writes c entries into one piece of a line instead of c lines. c = 4 from 400k particles
// (1M: 6 % off the frame, BENCHMARKS.md run 36), 1 below (where the spread lines cost more).
override LIST_SHIFT: u32 = 0u;
fn list_word(i: u32, k: u32, sp: SimParams) -> u32 {
    return (((k >> LIST_SHIFT) * sp.list_stride + i) << LIST_SHIFT)
        + (k & ((1u << LIST_SHIFT) - 1u));
}

// A particle's list is packed (LIST_PACKED set in its count word) where every candidate of
// its listing lies within sp.list_reach of it in the sorted order: entry k is then j - i as a
// 16-bit two's complement in the low (k even) or high (k odd) half of word k / 2, else j in
// word k. The readers (six sweeps a substep) take a packed list a word, two entries, at a
// time, and the listing writes half the words. The candidates span about three z-slabs of the grid's cells (h thick), so lists
// pack where a slab holds up to about 32k particles (the 4M pool's 8.7 m x 0.4 m at h = 4 cm
// holds 18k); a particle in a larger slab keeps whole words. CPU twin of the decoding:
// `sph::pbf2013::list_entry`; `BENCHMARKS.md` run 53.
const LIST_PACKED: u32 = 0x80000000u;
// Whether lists may pack (`sph::pbf2013::ListLayout`): where they may not, the listing and the
// readers compile to whole words alone.
override LIST_PACK: bool = false;

// The neighbours the listing found for a particle, from its count word.
fn list_total(count: u32) -> u32 {
    return count & ~LIST_PACKED;
}

fn list_kept(count: u32, sp: SimParams) -> u32 {
    return min(list_total(count), sp.list_len);
}

// Whether the readers take a list two entries a word (a packed list): lane `first` of `step`
// then takes words first, first + step, ..., entries 2 first and 2 first + 1, ...
fn list_by_words(count: u32) -> bool {
    return LIST_PACK && (count & LIST_PACKED) != 0u;
}

// The neighbours of particle i in a packed list's word: entries 2w and 2w + 1 (the second i
// itself where the list ends at 2w: its half is 0).
fn packed_pair(i: u32, word: u32) -> vec2<u32> {
    let lo = bitcast<i32>(word << 16u) >> 16u;
    let hi = bitcast<i32>(word) >> 16u;
    return vec2<u32>(u32(i32(i) + lo), u32(i32(i) + hi));
}

// x moved back inside the closed faces of the domain (m).
fn clamp_to_walls(x: vec3<f32>, sp: SimParams) -> vec3<f32> {
    var y = x;
    for (var a = 0u; a < 3u; a++) {
        if (sp.open_mask & (1u << (2u * a))) == 0u {
            y[a] = max(y[a], sp.domain_min[a]);
        }
        if (sp.open_mask & (1u << (2u * a + 1u))) == 0u {
            y[a] = min(y[a], sp.domain_max[a]);
        }
    }
    return y;
}

// A raw velocity v (m/s) and density rho (kg/m^3) in half precision, two to a word (the `raw`
// array of pbf_correct.wgsl and pbf_velocity.wgsl): XSPH weighs its neighbours' velocity
// differences by c m / rho_j W, so their relative error of 2^-11 moves v_i by about c 2^-11
// |v_j - v_i|, while the neighbour loads shrink from 32 bytes to 24 (halves hold up to
// 65504: m/s and kg/m^3 far past any water's). CPU twin: `sph::pbf2013::half_raw`.
fn pack_raw(v: vec3<f32>, rho: f32) -> vec2<u32> {
    return vec2<u32>(pack2x16float(v.xy), pack2x16float(vec2<f32>(v.z, rho)));
}

fn unpack_raw(q: vec2<u32>) -> vec4<f32> {
    return vec4<f32>(unpack2x16float(q.x), unpack2x16float(q.y));
}
