// Density (Müller 2003): rho_i = m sum_j W_poly6(|x_i - x_j|, h), j = i included, over the
// 27 neighbour cells, plus the closed walls' share rho0 Phi(d); also the neighbour count. CPU twin: `sph::muller2003::density`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> density: array<f32>;
@group(0) @binding(4) var<storage, read_write> neighbours: array<u32>;

// Over one row of cells [rr.x, rr.y): (sum of (h^2 - r^2)^3, neighbour count) for r < h.
fn row_density(xi: vec3<f32>, rr: vec2<u32>) -> vec2<f32> {
    var sum = 0.0;
    var count = 0.0;
    if rr.x == rr.y {
        return vec2<f32>(0.0);
    }
    let b = cell_start[rr.y];
    for (var j = cell_start[rr.x]; j < b; j++) {
        let d = xi - pos[j].xyz;
        let r2 = dot(d, d);
        if r2 < P.h2 {
            let w = P.h2 - r2;
            sum += w * w * w;
            count += 1.0;
        }
    }
    return vec2<f32>(sum, count);
}

@compute @workgroup_size(256)
fn density_pass(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= cell_start[P.num_cells] {
        return;
    }
    let xi = pos[i].xyz;
    let c = cell_coords(xi, P);
    var acc = vec2<f32>(0.0);
    for (var dz = -1; dz <= 1; dz++) {
        for (var dy = -1; dy <= 1; dy++) {
            acc += row_density(xi, row_near(xi, c, dy, dz, P));
        }
    }
    let sum = acc.x;
    let count = u32(acc.y);
    density[i] = P.mass * P.poly6 * sum + P.rest_density * wall_terms(xi, P).w;
    neighbours[i] = count;
}

// The same sum with nine invocations per particle, one per (dy, dz) row of neighbour cells,
// added in the same row order: more parallelism for small particle counts, where one
// invocation per particle leaves the GPU mostly idle and each waits on its own loads.
var<workgroup> part_sum: array<f32, 256>;
var<workgroup> part_cnt: array<u32, 256>;

@compute @workgroup_size(256)
fn density_split(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let id = row_id(wid, nwg, lid);
    let i = id.i;
    let r = id.part;
    let valid = id.lp < PER_ROW_GROUP && i < cell_start[P.num_cells];
    var sum = 0.0;
    var count = 0u;
    var xi = vec3<f32>(0.0);
    if valid {
        xi = pos[i].xyz;
        let acc = row_density(xi, row_of(xi, cell_coords(xi, P), r, P));
        sum = acc.x;
        count = u32(acc.y);
    }
    part_sum[lid] = sum;
    part_cnt[lid] = count;
    workgroupBarrier();
    if valid && r == 0u {
        var s = 0.0;
        var k = 0u;
        for (var q = 0u; q < ROWS; q++) {
            s += part_sum[lid + q];
            k += part_cnt[lid + q];
        }
        density[i] = P.mass * P.poly6 * s + P.rest_density * wall_terms(xi, P).w;
        neighbours[i] = k;
    }
}
