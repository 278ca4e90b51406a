// The surface's prelude: its GPU structs (mirrored by `src/surface/stages.rs`) and grid
// helpers. Surface passes read the fluid through its read-only view (group 0, `fluid/view.wgsl`)
// and declare their own bindings in group 1.

// Surface settings (uniform).
struct SurfaceParams {
    clip_min: vec3<f32>,    // vertices are clamped into [clip_min, clip_max]: the domain (m)
    cell: f32,              // field node pitch (m)
    clip_max: vec3<f32>,
    iso: f32,               // iso-level of the volume-fraction field
    max_nodes: u32,         // capacity of the field grid
    max_vertices: u32,
    max_triangles: u32,
    _s0: u32,
}

// Surface grid and counts of this frame (storage).
struct SurfaceState {
    origin: vec3<f32>,      // node (0, 0, 0) (m)
    node_count: u32,
    dims: vec3<u32>,        // nodes per axis
    overflow: u32,          // bit 0 nodes, bit 1 vertices, bit 2 triangles
    vertices: u32,          // vertices this frame needs
    triangles: u32,         // triangles this frame needs
    needed_nodes: u32,
    _pad: u32,
}

fn node_coords(n: u32, dims: vec3<u32>) -> vec3<u32> {
    return vec3<u32>(n % dims.x, (n / dims.x) % dims.y, n / (dims.x * dims.y));
}

fn node_id(c: vec3<u32>, dims: vec3<u32>) -> u32 {
    return c.x + dims.x * (c.y + dims.y * c.z);
}
const MC_ROW: u32 = 18u;
