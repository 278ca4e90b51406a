// Density (Müller 2003): rho_i = m sum_j W_poly6(|x_i - x_j|, h), j = i included, over the
// 27 neighbour cells, plus the closed walls' share rho0 Phi(d); also the neighbour count. CPU twin: `sph::muller2003::density`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> density: array<f32>;
@group(0) @binding(4) var<storage, read_write> neighbours: array<u32>;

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
    var sum = 0.0;
    var count = 0u;
    for (var dz = -1; dz <= 1; dz++) {
        for (var dy = -1; dy <= 1; dy++) {
            let r = row_cells(c, dy, dz, P);
            if r.x == r.y {
                continue;
            }
            let b = cell_start[r.y];
            for (var j = cell_start[r.x]; j < b; j++) {
                let d = xi - pos[j].xyz;
                let r2 = dot(d, d);
                if r2 < P.h2 {
                    let w = P.h2 - r2;
                    sum += w * w * w;
                    count += 1u;
                }
            }
        }
    }
    density[i] = P.mass * P.poly6 * sum + P.rest_density * wall_terms(xi, P).w;
    neighbours[i] = count;
}
