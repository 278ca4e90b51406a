// The renderer's prelude: the per-frame globals (mirrored by `render::Globals`), group 0
// binding 0 of both render pipelines.

struct Globals {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    light_dir: vec4<f32>,     // towards the light
    shallow: vec4<f32>,       // water colour at zero thickness
    deep: vec4<f32>,          // water colour at large thickness
    near_far: vec4<f32>,      // near, far, absorption (1/m), unused
}

@group(0) @binding(0) var<uniform> G: Globals;
