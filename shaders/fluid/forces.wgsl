// Forces (Müller 2003): a_i = g + (f_pressure + f_viscosity) / rho_i with
//   f_pressure  = -sum_j m (p_i + p_j) / (2 rho_j) grad W_spiky(x_i - x_j),  p = k (rho - rho0)
//   f_viscosity =  mu sum_j m (v_j - v_i) / rho_j lap W_visc(|x_i - x_j|)
// plus the closed walls' (p_i rho0 / rho_i^2) (-dPhi/dd) n, and the substep's max |a|. CPU twin: `sph::muller2003::accelerations`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read_write> state: SimState;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> density: array<f32>;
@group(0) @binding(6) var<storage, read_write> accel: array<vec4<f32>>;

var<workgroup> wg_amax: atomic<u32>;

// Sum over the particles j != i of one row of cells [rr.x, rr.y) of the pair terms
//   m (p_i + p_j) / (2 rho_j) (-grad W_spiky) + mu m (v_j - v_i) / rho_j lap W_visc.
fn row_force(i: u32, xi: vec3<f32>, vi: vec3<f32>, pi: f32, rr: vec2<u32>) -> vec3<f32> {
    var f = vec3<f32>(0.0);
    if rr.x == rr.y {
        return f;
    }
    let b = cell_start[rr.y];
    for (var j = cell_start[rr.x]; j < b; j++) {
        let d = xi - pos[j].xyz;
        let r2 = dot(d, d);
        if r2 < P.h2 && j != i {
            let rl = sqrt(r2);
            let hr = P.h - rl;
            let rhoj = density[j];
            let pj = pressure(rhoj, P);
            var r_hat = select(-COINCIDENT_DIR, COINCIDENT_DIR, i > j);
            if rl > P.coincident {
                r_hat = d / rl;
            }
            f += (P.mass * (pi + pj) / (2.0 * rhoj) * P.spiky_grad * hr * hr) * r_hat;
            f += (P.viscosity * P.mass / rhoj * P.visc_lap * hr) * (vel[j].xyz - vi);
        }
    }
    return f;
}

@compute @workgroup_size(256)
fn forces_pass(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    var amax = 0.0;
    if i < cell_start[P.num_cells] {
        let xi = pos[i].xyz;
        let vi = vel[i].xyz;
        let rhoi = density[i];
        let pi = pressure(rhoi, P);
        let c = cell_coords(xi, P);
        var f = vec3<f32>(0.0);
        for (var dz = -1; dz <= 1; dz++) {
            for (var dy = -1; dy <= 1; dy++) {
                f += row_force(i, xi, vi, pi, row_near(xi, c, dy, dz, P));
            }
        }
        let a = P.gravity + f / rhoi + wall_terms(xi, P).xyz * (pi * P.rest_density / (rhoi * rhoi));
        accel[i] = vec4<f32>(a, 0.0);
        if finite3(a) {
            amax = length(a);
        }
    }
    atomicMax(&wg_amax, bitcast<u32>(amax));
    workgroupBarrier();
    if lid == 0u {
        atomicMax(&state.a_max, atomicLoad(&wg_amax));
    }
}

// The same force with nine invocations per particle (one per neighbour row), see
// density_split.
var<workgroup> part_f: array<vec3<f32>, 256>;

@compute @workgroup_size(256)
fn forces_split(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let id = row_id(wid, nwg, lid);
    let i = id.i;
    let r = id.part;
    let valid = id.lp < PER_ROW_GROUP && i < cell_start[P.num_cells];
    var f = vec3<f32>(0.0);
    var xi = vec3<f32>(0.0);
    var rhoi = 1.0;
    var pi = 0.0;
    if valid {
        xi = pos[i].xyz;
        let vi = vel[i].xyz;
        rhoi = density[i];
        pi = pressure(rhoi, P);
        f = row_force(i, xi, vi, pi, row_of(xi, cell_coords(xi, P), r, P));
    }
    part_f[lid] = f;
    workgroupBarrier();
    var amax = 0.0;
    if valid && r == 0u {
        var s = vec3<f32>(0.0);
        for (var q = 0u; q < ROWS; q++) {
            s += part_f[lid + q];
        }
        let a = P.gravity + s / rhoi + wall_terms(xi, P).xyz * (pi * P.rest_density / (rhoi * rhoi));
        accel[i] = vec4<f32>(a, 0.0);
        if finite3(a) {
            amax = length(a);
        }
    }
    atomicMax(&wg_amax, bitcast<u32>(amax));
    workgroupBarrier();
    if lid == 0u {
        atomicMax(&state.a_max, atomicLoad(&wg_amax));
    }
}
