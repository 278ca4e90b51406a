// Clears one heightmap layer's slots before its render passes draw into them (loaded, not
// cleared): surface = (0, 0, 0, empty), owner = 0, texel by texel. A render pass's clear goes
// through the raster units, which an H100 has few of (0.29 ms for a 1024^2 Rgba32Float
// clear, `benches/layers.rs`); this is a storage write. Workgroup z is the slot.
// CPU twin: the empty texels of `heightmap::cpu_heightmap` (NO_SURFACE / NO_BOTTOM, owner 0).

struct ClearParams {
    empty: f32, // height of an empty texel: NO_SURFACE (ground, top) or NO_BOTTOM (bottom)
    _p0: u32,
    _p1: u32,
    _p2: u32,
}

@group(0) @binding(0) var<uniform> C: ClearParams;
@group(0) @binding(1) var surface: texture_storage_2d_array<rgba32float, write>;
@group(0) @binding(2) var owner: texture_storage_2d_array<r32uint, write>;

@compute @workgroup_size(16, 16)
fn heightmap_clear(@builtin(global_invocation_id) g: vec3<u32>) {
    let size = textureDimensions(surface);
    if g.x >= size.x || g.y >= size.y {
        return;
    }
    textureStore(surface, g.xy, g.z, vec4<f32>(0.0, 0.0, 0.0, C.empty));
    textureStore(owner, g.xy, g.z, vec4<u32>(0u));
}
