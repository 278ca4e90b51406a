// The heightmap's group (group 1, `heightmap::HeightmapRaster::group`) for compute passes that
// read the layers, and the texel lookup. CPU twin: `heightmap::cpu::Layers`.

struct HeightmapGrid {
    min_xz: vec2<f32>,   // domain min x, z (m)
    texel: vec2<f32>,    // texel size in x, z (m)
    res: vec2<u32>,      // texels in x, z
    slots: u32,          // moving slots in use this frame (array layers of the moving layers)
    _h1: u32,
}

@group(1) @binding(0) var<uniform> H: HeightmapGrid;
@group(1) @binding(1) var ground_s: texture_2d<f32>;  // ground: normal, height
@group(1) @binding(2) var top_s: texture_2d_array<f32>;  // moving tops, one layer a slot
@group(1) @binding(3) var bot_s: texture_2d_array<f32>;  // moving bottoms
@group(1) @binding(4) var ground_o: texture_2d<u32>;     // owner (body id + 1) of the ground
@group(1) @binding(5) var top_o: texture_2d_array<u32>;  // owner of the moving layers

// Height of an empty ground or top texel is below this.
const NO_SURFACE_BELOW: f32 = -1.0e29;

fn texel_of(p: vec3<f32>) -> vec2<i32> {
    let t = floor((p.xz - H.min_xz) / H.texel);
    return vec2<i32>(clamp(t, vec2<f32>(0.0), vec2<f32>(H.res - vec2<u32>(1u))));
}
