// Friction of the water on moving bodies, as at the closed walls (the fluid prelude's
// `wall_friction`): a particle that sees a body's face as virtual fluid (prelude `body_face`:
// within h above its top or below its bottom, at distance d along the face's normal n,
// weighted by the footprint cover c) loses, per substep, a share of its velocity relative to
// the body at the face point x - d n, along the face:
//   v_t <- v_t max(0, 1 - k c Phi(d) dt)              (k = C.friction in 1/s, dt the substep)
// slot by slot, and the body receives the opposite momentum, J = -m dv (N s), at the face
// point, summed as the contact pass sums (its contact count untouched). Without it nothing
// but pressure couples a body to the water beside it: a floating plate drifted sideways, rocked
// and spun freely. Run after the contact pass, or in it (contact.wgsl's `contact_friction`):
// the per-particle step is the coupling prelude's `add_body_friction`. CPU twin:
// `coupling::friction::body_friction`.

// Groups: 0 the fluid (`fluid/access.wgsl`), 1 the heightmap, 2 the coupling's bodies.

@compute @workgroup_size(256)
fn body_friction(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if alive(i) {
        add_body_friction(i);
    }
}
