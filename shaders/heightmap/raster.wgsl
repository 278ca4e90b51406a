// Heightmap rasterizer (paper: render the world top-down into a height map + normal map).
// Orthographic over the domain's XZ footprint; the depth test keeps the highest surface
// (mode 0: ground, 1: moving bodies' tops) or the lowest (mode 2: moving bodies' bottoms).
// Out: rgba = (world normal oriented up (0, 1) or down (2), world height), owner = body id + 1.

struct RasterParams {
    min_xz: vec2<f32>,   // domain min x, z (m)
    inv_size: vec2<f32>, // 1 / domain extent in x, z
    y_lo: f32,           // depth range, wider than the domain
    y_hi: f32,
    mode: u32,
    _p: u32,
}

@group(0) @binding(0) var<uniform> R: RasterParams;

// Per instance (`heightmap::raster::Instance`): the model matrix, the owner and the range
// of the solid's mesh in `meshes` (first vertex, vertex count). A draw call runs the same
// vertex count for all its instances (`heightmap::passes`): vertices past an instance's own
// count are put outside the clip volume, so their triangles are clipped whole.
struct VIn {
    @builtin(vertex_index) vertex: u32,
    @location(2) m0: vec4<f32>,
    @location(3) m1: vec4<f32>,
    @location(4) m2: vec4<f32>,
    @location(5) m3: vec4<f32>,
    @location(6) owner: u32,
    @location(7) mesh: vec2<u32>,
}

// Every solid's triangle list in its local frame, 6 floats a vertex: position (m), normal.
@group(1) @binding(0) var<storage, read> meshes: array<f32>;

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) y: f32,
    @location(1) @interpolate(flat) normal: vec3<f32>,
    @location(2) @interpolate(flat) owner: u32,
}

@vertex
fn raster_vs(v: VIn) -> VOut {
    var o: VOut;
    if v.vertex >= v.mesh.y {
        o.clip = vec4<f32>(2.0, 2.0, 2.0, 1.0);
        o.y = 0.0;
        o.normal = vec3<f32>(0.0, 1.0, 0.0);
        o.owner = 0u;
        return o;
    }
    let k = 6u * (v.mesh.x + v.vertex);
    let pos = vec3<f32>(meshes[k], meshes[k + 1u], meshes[k + 2u]);
    let normal = vec3<f32>(meshes[k + 3u], meshes[k + 4u], meshes[k + 5u]);
    let m = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    let w = (m * vec4<f32>(pos, 1.0)).xyz;
    let uv = (w.xz - R.min_xz) * R.inv_size; // 0..1
    let t = (w.y - R.y_lo) / (R.y_hi - R.y_lo);
    // Row 0 of the image is min z: NDC y = 1 - 2 v.
    o.clip = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, select(1.0 - t, t, R.mode == 2u), 1.0);
    o.y = w.y;
    o.normal = normalize((m * vec4<f32>(normal, 0.0)).xyz);
    o.owner = v.owner;
    return o;
}

struct FOut {
    @location(0) surface: vec4<f32>,
    @location(1) owner: u32,
}

@fragment
fn raster_fs(i: VOut) -> FOut {
    var n = i.normal;
    if (R.mode == 2u) != (n.y < 0.0) {
        n = -n;
    }
    var o: FOut;
    o.surface = vec4<f32>(n, i.y);
    o.owner = i.owner;
    return o;
}
