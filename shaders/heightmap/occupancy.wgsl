// What each texel of the heightmap holds, built after the layer passes of a frame: bit k
// (k < H.slots) where moving slot k's top has an owner, GROUND_BIT where the ground has a
// surface (a height at or above NO_SURFACE_BELOW). The passes that sample the layers read it
// first (sample.wgsl's `occupancy_of`) and skip the layers the texel has nothing in. CPU twin:
// `heightmap::occupancy`. After grid.wgsl.

@group(0) @binding(0) var<uniform> H: HeightmapGrid;
@group(0) @binding(1) var ground: texture_2d<f32>;
@group(0) @binding(2) var tops: texture_2d_array<u32>;
@group(0) @binding(3) var occupied: texture_storage_2d<r32uint, write>;

@compute @workgroup_size(16, 16)
fn heightmap_occupancy(@builtin(global_invocation_id) g: vec3<u32>) {
    if g.x >= H.res.x || g.y >= H.res.y {
        return;
    }
    let t = vec2<i32>(g.xy);
    var bits = select(0u, GROUND_BIT, textureLoad(ground, t, 0).w >= NO_SURFACE_BELOW);
    for (var k = 0u; k < min(H.slots, MOVING_SLOTS); k++) {
        if textureLoad(tops, t, k, 0).x != 0u {
            bits |= 1u << k;
        }
    }
    textureStore(occupied, t, vec4<u32>(bits, 0u, 0u, 0u));
}
