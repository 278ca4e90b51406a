// Per node: how many of its edges along +x, +y, +z cross the iso-level (the vertices it owns)
// and, where it is a cell's lowest corner, how many triangles that cell's case emits.
// CPU twin: `surface::cpu::marching_cubes`.

@group(1) @binding(0) var<uniform> S: SurfaceParams;
@group(1) @binding(1) var<storage, read> st: SurfaceState;
@group(1) @binding(2) var<storage, read> phi: array<f32>;
@group(1) @binding(3) var<storage, read> table: array<u32>;
@group(1) @binding(4) var<storage, read_write> vcount: array<u32>;
@group(1) @binding(5) var<storage, read_write> tcount: array<u32>;

@compute @workgroup_size(256)
fn surface_classify(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let n = linear_id(wid, nwg, lid);
    if n >= st.node_count {
        return;
    }
    let c = node_coords(n, st.dims);
    let inside = phi[n] > S.iso;
    var verts = 0u;
    var is_cell = true;
    for (var a = 0u; a < 3u; a++) {
        var d = c;
        d[a] += 1u;
        if d[a] >= st.dims[a] {
            is_cell = false;
            continue;
        }
        if (phi[node_id(d, st.dims)] > S.iso) != inside {
            verts += 1u;
        }
    }
    vcount[n] = verts;
    var tris = 0u;
    if is_cell {
        let case_ = cell_case(c);
        for (var k = 0u; k < MC_ROW; k += 3u) {
            if table[case_ * MC_ROW + k] != 255u {
                tris += 1u;
            }
        }
    }
    tcount[n] = tris;
}

fn cell_case(c: vec3<u32>) -> u32 {
    var case_ = 0u;
    for (var k = 0u; k < 8u; k++) {
        let o = vec3<u32>(k & 1u, (k >> 1u) & 1u, (k >> 2u) & 1u);
        if phi[node_id(c + o, st.dims)] > S.iso {
            case_ |= 1u << k;
        }
    }
    return case_;
}
