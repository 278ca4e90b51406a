// Moving bodies as a virtual fluid under PBF, as the ground is (ground_support.wgsl) and the
// closed walls are (src/sph/walls.rs): a particle within h of a body's top (above it) or
// bottom (below it) in its own texel column, in any slot, sees the body's face as the plane
// through it with the texel's unit normal n (into the water), at distance d = gap |n_y| from
// the face itself (prelude `body_face`; C.radius, the gap the contact pass keeps, 0 by
// default under PBF, is not part of the body). The virtual fluid begins C.body_shift behind
// the face (`FluidParams::body_shift`, a quarter spacing by default): Phi(d + shift), so that
// the water meets the face and the body displaces its own volume. Texels steeper than MIN_NY
// are left to the contact pass. The plane stands for the body only where the body covers the kernel's reach:
// near the rim of its footprint (where air or free water lies beyond the face) it is weighted
// by the cover c (prelude `footprint_cover`; without it the rim of a flat box counted water
// where there is none, and a 500 kg/m^3 box floated at 70 % of its draft). Run after each
// iteration's density and ground terms, last before the correction:
//   rho_i += rho0 s c Phi(d + shift),    grad_i += -s c (-dPhi/dd)(d + shift) n    (kg/m^3, 1/m)
// with s = prod (1 - Phi) over the walls, the ground and the slots before it (a corner counts
// the space behind each solid once). lambda_i then is what pbf_correct will use,
//   lambda_i = -max(rho_i / rho0 - 1, 0) / (|grad_i|^2 + others_i + epsilon),
// and the part of the correction this body causes, dx_b = omega lambda_i grad_b (along n, off
// the body), moves the particle's momentum by m dx_b / dt over the substep. The body receives
// the opposite, J = -m dx_b / dt (N s), at the face point x - d n, summed as the contact pass
// sums but in sums of their own (64-bit fixed point, words SUPPORT_SUMS..; the particle counted
// in the body's support count, word 13, which body_update.wgsl weighs as water the body meets).
// The body takes its share s of J (body_update.wgsl) and the water keeps s of its push,
// x_prev += (1 - s) dx_b, as in an inelastic collision of the body with the water it meets:
// momentum is conserved. The water also takes its share of the body's weight, s g dt a term
// (x_prev -= s g dt^2 C.support_share), as the contact pass's water does: the body update
// gives the body s g dt of it. (With the water keeping its whole push, as before, a free
// 500 kg/m^3 box stirred the water it floated on to 0.10 m/s and read mean |v_y| 0.024 m/s;
// README, limits of the coupling.) The water's pressure on a body
// arrives every iteration as it does on a wall, including its part along a tilted face, which
// the contact pass alone (stopping only the velocity into the face) loses: a ball of
// 800 kg/m^3 sank to the floor without this. CPU twin: `coupling::support::body_terms`.

// `solids_constraint` is the ground's terms (prelude `add_ground_constraint`, the stage
// ground_constraint of ground_support.wgsl) and then these, in one pass, for a frame with both
// fixed solids and moving bodies: each thread reads and writes only its own particle's terms,
// so the one pass gives what the two give, bit for bit, one dispatch (and one sweep over the
// particles) fewer per iteration.

// Groups: 0 the fluid (`fluid/access.wgsl`), 1 the heightmap, 2 the coupling's bodies.

@compute @workgroup_size(256)
fn body_constraint(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if alive(i) {
        let x = pos[i].xyz;
        add_body_constraint(i, x, occupancy_of(x));
    }
}

@compute @workgroup_size(256)
fn solids_constraint(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if alive(i) {
        let x = pos[i].xyz;
        let occ = occupancy_of(x);
        add_ground_constraint(i, x, occ);
        add_body_constraint(i, x, occ);
    }
}

// The moving bodies' share of live particle i (at x, occupancy `occ`) in its terms, and their
// impulses.
fn add_body_constraint(i: u32, x: vec3<f32>, occ: u32) {
    if (occ & SLOT_BITS) == 0u {
        return;
    }
    // The walls' and the ground's share, the density and the terms: read at the first body
    // face within h (most particles have none: they leave at the occupancy, or after one
    // texel read for each slot with a body at their texel).
    var share = -1.0;
    var rho = 0.0;
    var t = vec4<f32>(0.0);
    var grads: array<vec4<f32>, MOVING_SLOTS>;   // per slot: the body's gradient, d
    var owners: array<u32, MOVING_SLOTS>;
    var normals: array<vec3<f32>, MOVING_SLOTS>;
    var near = false;
    for (var k = 0u; k < min(H.slots, MOVING_SLOTS); k++) {
        owners[k] = 0u;
        let m = moving_in(x, k, occ);
        let face = body_face(x, m);
        if face.w >= P.h {
            continue;
        }
        let n = face.xyz;
        let d = face.w;
        if share < 0.0 {
            share = 1.0 - wall_terms(x, P).w;
            let g = ground_plane(x, occ);
            if g.w < P.h {
                share *= 1.0 - boundary_fraction(g.w, P);
            }
            rho = density[i];
            t = accel[i];
        }
        let cover = footprint_cover(x - m.off, k, m.owner);
        let phi = cover * wall_density_fraction(d + C.body_shift, P.h);
        let gb = -share * cover * wall_density_slope(d + C.body_shift, P.h) * n;
        rho += P.rest_density * share * phi;
        t = vec4<f32>(t.xyz + gb, t.w);
        share *= 1.0 - phi;
        owners[k] = m.owner;
        grads[k] = vec4<f32>(gb, d);
        normals[k] = n;
        near = true;
    }
    if !near {
        return;
    }
    density[i] = rho;
    accel[i] = t;
    let lambda_i = pbf_lambda_of(rho, t, P);
    pos_lambda[i].w = lambda_i;
    if lambda_i == 0.0 {
        return;
    }
    var back = vec3<f32>(0.0);
    for (var k = 0u; k < min(H.slots, MOVING_SLOTS); k++) {
        let owner = owners[k];
        if owner == 0u {
            continue;
        }
        let dxb = P.omega * lambda_i * grads[k].xyz;
        let j = -C.mass * dxb / state.dt; // on the body (N s)
        if !finite3(j) {
            continue;
        }
        let cpt = x - grads[k].w * normals[k];
        add_support_impulse(owner, j, cross(cpt - centre_of(bodies[owner - 1u]), j));
        atomicAdd(&accum[(owner - 1u) * WORDS_PER_BODY + SUPPORT_WORD], 1u);
        let s = water_share(owner);
        back += (1.0 - s) * dxb
            - s * bodies[owner - 1u].gravity.xyz * (state.dt * state.dt * C.support_share);
    }
    // The water keeps its share s of the push (the velocity update's v = (x* - x_prev) / dt
    // reads x_prev moved by (1 - s) dx_b) and takes s g dt of the body's weight a term.
    prev[i] = vec4<f32>(prev[i].xyz + back, prev[i].w);
}
