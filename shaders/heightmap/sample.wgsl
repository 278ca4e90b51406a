// The heightmap's group (group 1, `heightmap::HeightmapRaster::group`) for compute passes that
// read the layers, and the texel lookup (after grid.wgsl). CPU twin: `heightmap::cpu::Layers`.

@group(1) @binding(0) var<uniform> H: HeightmapGrid;
@group(1) @binding(1) var ground_s: texture_2d<f32>;  // ground: normal, height
@group(1) @binding(2) var top_s: texture_2d_array<f32>;  // moving tops, one layer a slot
@group(1) @binding(3) var bot_s: texture_2d_array<f32>;  // moving bottoms
@group(1) @binding(4) var ground_o: texture_2d<u32>;     // owner (body id + 1) of the ground
@group(1) @binding(5) var top_o: texture_2d_array<u32>;  // owner of the moving layers
@group(1) @binding(6) var occupied: texture_2d<u32>;     // what each texel holds (occupancy.wgsl)

fn texel_of(p: vec3<f32>) -> vec2<i32> {
    let t = floor((p.xz - H.min_xz) / H.texel);
    return vec2<i32>(clamp(t, vec2<f32>(0.0), vec2<f32>(H.res - vec2<u32>(1u))));
}

// What the texel of p holds (`heightmap::occupancy`): GROUND_BIT where the ground has a surface,
// bit k where moving slot k (k < H.slots) has a body. A pass reads it before the layers and
// skips those the texel has nothing in: the layers' texels are 16 and 4 bytes each, a slot
// and a layer apiece, while most particles stand where no solid is.
fn occupancy_of(p: vec3<f32>) -> u32 {
    return textureLoad(occupied, texel_of(p), 0).x;
}
