// One invocation: the field grid around the bounds, padded by h + cell and snapped to the
// global lattice of pitch `cell`; indirect dispatch arguments over its nodes (and its bricks). A grid larger
// than the capacity is reported (overflow bit 0) and skipped this frame.
// CPU twin: `surface::FieldGrid::around`.

// Groups: 0 the fluid's read-only view (`fluid/view.wgsl`), 1 this pass's own.
@group(1) @binding(0) var<uniform> S: SurfaceParams;
@group(1) @binding(1) var<storage, read> bounds: array<u32, 6>;
@group(1) @binding(2) var<storage, read_write> st: SurfaceState;
@group(1) @binding(3) var<storage, read_write> dispatch: array<u32, 6>;

@compute @workgroup_size(1)
fn surface_plan() {
    let lo = vec3<f32>(ordered_to_float(bounds[0]), ordered_to_float(bounds[1]), ordered_to_float(bounds[2]));
    let hi = vec3<f32>(ordered_to_float(bounds[3]), ordered_to_float(bounds[4]), ordered_to_float(bounds[5]));
    st.overflow = 0u;
    st.node_count = 0u;
    st.needed_nodes = 0u;
    st.dims = vec3<u32>(0u);
    if bounds[0] <= bounds[3] {
        let pad = P.h + S.cell;
        let origin = floor((lo - pad) / S.cell) * S.cell;
        let n = vec3<u32>(ceil((hi + pad - origin) / S.cell) + 1.0);
        let total = f32(n.x) * f32(n.y) * f32(n.z);
        st.origin = origin;
        if total > f32(S.max_nodes) {
            st.overflow = 1u;
            st.needed_nodes = u32(min(total, 4.0e9));
        } else {
            st.dims = n;
            st.node_count = n.x * n.y * n.z;
            st.needed_nodes = st.node_count;
        }
    }
    let groups = (st.node_count + WG - 1u) / WG;
    let x = min(groups, 65535u);
    dispatch[0] = x;
    dispatch[1] = select(1u, (groups + x - 1u) / x, x > 0u);
    dispatch[2] = 1u;
    // The field pass runs one workgroup per 8 x 8 x 4 brick of nodes, so that a workgroup's
    // nodes share their SPH neighbour cells in cache.
    let bricks = (st.dims + vec3<u32>(7u, 7u, 3u)) / vec3<u32>(8u, 8u, 4u);
    let nb = bricks.x * bricks.y * bricks.z;
    let bx = min(nb, 65535u);
    dispatch[3] = bx;
    dispatch[4] = select(1u, (nb + bx - 1u) / bx, bx > 0u);
    dispatch[5] = 1u;
}
