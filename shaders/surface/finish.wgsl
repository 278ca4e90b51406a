// One invocation: totals from the scans, overflow flags, and the indexed indirect draw. On
// overflow the draw arguments are left as they were: they still draw the last mesh that fitted,
// which the emit pass left in the buffers (the CPU side grows them for the next frame).

@group(1) @binding(0) var<uniform> S: SurfaceParams;
@group(1) @binding(1) var<storage, read_write> st: SurfaceState;
@group(1) @binding(2) var<storage, read> voff: array<u32>;
@group(1) @binding(3) var<storage, read> toff: array<u32>;
@group(1) @binding(4) var<storage, read_write> draw: array<u32, 5>;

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
    if st.overflow == 0u {
        draw[0] = 3u * t;
    }
    draw[1] = 1u;
    draw[2] = 0u;
    draw[3] = 0u;
    draw[4] = 0u;
}
