// PBF density constraint (Macklin and Müller 2013), one sweep over the neighbour list of
// pbf_neighbours.wgsl at the current positions x* (pairs that left h since the list was made
// drop out by the r < h test):
//   rho_i = m sum_j W_poly6(r) + rho0 Phi_walls (kg/m^3), j = i included;
//   grad_i = d C_i / d x_i = (m / rho0) sum_j grad W_spiky(x_i - x_j) - sum_walls Phi'(d) n (1/m);
//   others_i = sum_{j != i} |(m / rho0) grad W_spiky|^2 (1/m^2);
// stored as density, neighbours and terms = (grad, others). lambda_i follows from these
// (pbf_correct.wgsl), so a solid's share can be added in between (coupling/ground_support).
// CPU twin: `sph::pbf2013::constraint_terms`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> density: array<f32>;
@group(0) @binding(4) var<storage, read_write> neighbours: array<u32>;
@group(0) @binding(5) var<storage, read_write> terms: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> list: array<u32>;
@group(0) @binding(7) var<storage, read> list_count: array<u32>;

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
    let scale = P.mass / P.rest_density;
    // The particle itself: W_poly6(0).
    var sum = P.h2 * P.h2 * P.h2;
    var count = 1u;
    var grad = vec3<f32>(0.0);
    var others = 0.0;
    let n = min(list_count[i], P.list_len);
    for (var k = 0u; k < n; k++) {
        let j = list[k * P.list_stride + i];
        let d = xi - pos[j].xyz;
        let r2 = dot(d, d);
        if r2 < P.h2 {
            let w = P.h2 - r2;
            sum += w * w * w;
            count += 1u;
            let g = pbf_grad(i, j, d, r2, P) * scale;
            grad += g;
            others += dot(g, g);
        }
    }
    let walls = wall_terms(xi, P);
    density[i] = P.mass * P.poly6 * sum + P.rest_density * walls.w;
    neighbours[i] = count;
    terms[i] = vec4<f32>(grad - walls.xyz, others);
}
