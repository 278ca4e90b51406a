// One invocation: totals from the scans, overflow flags, and the indexed indirect draw
// (nothing is drawn on overflow; the CPU side grows the buffers for the next frame).

@group(0) @binding(0) var<uniform> S: SurfaceParams;
@group(0) @binding(1) var<storage, read_write> st: SurfaceState;
@group(0) @binding(2) var<storage, read> voff: array<u32>;
@group(0) @binding(3) var<storage, read> toff: array<u32>;
@group(0) @binding(4) var<storage, read_write> draw: array<u32, 5>;

@compute @workgroup_size(1)
fn surface_finish() {
    let v = voff[S.max_nodes];
    let t = toff[S.max_nodes];
    st.vertices = v;
    st.triangles = t;
    if v > S.max_vertices {
        st.overflow |= 2u;
    }
    if t > S.max_triangles {
        st.overflow |= 4u;
    }
    draw[0] = select(0u, 3u * t, st.overflow == 0u);
    draw[1] = 1u;
    draw[2] = 0u;
    draw[3] = 0u;
    draw[4] = 0u;
}
