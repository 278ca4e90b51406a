// Fixed colliders (the heightmap's ground layer) as a virtual fluid at rest density, like the
// closed domain walls (src/sph/walls.rs): without it water resting on terrain or on a fixed
// box has half a kernel of neighbours there, carries no pressure and clumps onto the surface.
// The ground under a particle is taken as the plane through the texel's height with the
// texel's normal n, at distance d = gap |n_y| (gap the vertical gap). Texels steeper than
// MIN_NY, and ground lying on a closed domain floor (already a wall), are left to the contact
// pass and the wall terms.
// - ground_density (after density): rho += rho0 prod_walls (1 - Phi_w) Phi(d), so walls and
//   ground together count rho0 (1 - prod (1 - Phi)) as at a domain corner;
// - ground_forces (after forces): a += (p rho0 / rho^2) (-dPhi/dd) n;
// - ground_constraint (PBF, after each iteration's density): the same density, and its
//   gradient d C / d x = prod_walls (1 - Phi_w) dPhi/dd n (1/m) into the constraint terms
//   (`accel` holds them under PBF, see fluid/pbf_density.wgsl).
// Fixed colliders receive no impulses, so nothing is summed. CPU twin: `coupling::support`.

// Groups: 0 the fluid (`fluid/access.wgsl`), 1 the heightmap (`heightmap/sample.wgsl`).

@compute @workgroup_size(256)
fn ground_density(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if !alive(i) {
        return;
    }
    let x = pos[i].xyz;
    let g = ground_plane(x, occupancy_of(x));
    if g.w >= P.h {
        return;
    }
    density[i] += P.rest_density * (1.0 - wall_terms(x, P).w) * boundary_fraction(g.w, P);
}

@compute @workgroup_size(256)
fn ground_forces(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if !alive(i) {
        return;
    }
    let x = pos[i].xyz;
    let g = ground_plane(x, occupancy_of(x));
    if g.w >= P.h {
        return;
    }
    let rho = density[i];
    let scale = pressure(rho, P) * P.rest_density / (rho * rho);
    let a = accel[i].xyz + scale * boundary_slope(g.w, P) * g.xyz;
    accel[i] = vec4<f32>(a, 0.0);
    if finite3(a) {
        atomicMax(&state.a_max, bitcast<u32>(length(a)));
    }
}

@compute @workgroup_size(256)
fn ground_constraint(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if alive(i) {
        let x = pos[i].xyz;
        add_ground_constraint(i, x, occupancy_of(x));
    }
}
