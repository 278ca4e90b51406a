// Structs shared by the coupling passes (contact, ground_support, body_update); mirrored by
// `src/coupling/contact.rs`.

struct ContactParams {
    min_xz: vec2<f32>,
    texel: vec2<f32>,
    res: vec2<u32>,
    restitution: f32,
    skin: f32,
    mass: f32,
    scale: f32,          // fixed-point units per N s
    bisect: u32,
    max_steps: u32,
    radius: f32,         // particle radius kept off moving bodies (m)
    _p0: f32,
    _p1: f32,
    _p2: f32,
}

struct Body {
    linvel: vec4<f32>,
    angvel: vec4<f32>,
    com: vec4<f32>,
    inv_mass: vec4<f32>,
    inv_inertia_a: vec4<f32>,
    inv_inertia_b: vec4<f32>,
    gravity: vec4<f32>,       // acceleration the body has besides the water (m/s^2)
    offset: vec4<f32>,        // displacement since the frame's heightmap (m)
}
