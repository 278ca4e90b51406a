// Writes each node's vertices (interpolated position, normal -grad phi) at its scanned vertex
// offset and each cell's triangles at its scanned triangle offset. A triangle corner on edge
// (owner node, axis) is vertex voff[owner] + rank of axis among the owner's crossed edges, so
// cells sharing an edge share its vertex. Writes past the capacities are skipped (reported by
// surface_finish). A frame whose totals do not fit writes nothing, so the buffers keep the last
// mesh that fitted (and the draw arguments still draw it). Vertices are clamped into the
// domain (the field's padding would put the mesh up to a cell past the walls).
// CPU twin: `surface::cpu::marching_cubes`.

@group(1) @binding(0) var<uniform> S: SurfaceParams;
@group(1) @binding(1) var<storage, read> st: SurfaceState;
@group(1) @binding(2) var<storage, read> phi: array<f32>;
@group(1) @binding(3) var<storage, read> table: array<u32>;
@group(1) @binding(4) var<storage, read> voff: array<u32>;
@group(1) @binding(5) var<storage, read> toff: array<u32>;
@group(1) @binding(6) var<storage, read_write> vertices: array<vec4<f32>>;
@group(1) @binding(7) var<storage, read_write> indices: array<u32>;

fn crossed(c: vec3<u32>, a: u32) -> bool {
    var d = c;
    d[a] += 1u;
    if d[a] >= st.dims[a] {
        return false;
    }
    return (phi[node_id(c, st.dims)] > S.iso) != (phi[node_id(d, st.dims)] > S.iso);
}

fn gradient(c: vec3<u32>) -> vec3<f32> {
    var g = vec3<f32>(0.0);
    for (var a = 0u; a < 3u; a++) {
        var lo = c;
        var hi = c;
        lo[a] = max(c[a], 1u) - 1u;
        hi[a] = min(c[a] + 1u, st.dims[a] - 1u);
        let span = f32(max(hi[a] - lo[a], 1u));
        g[a] = (phi[node_id(hi, st.dims)] - phi[node_id(lo, st.dims)]) / span;
    }
    return g;
}

@compute @workgroup_size(256)
fn surface_emit(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let n = linear_id(wid, nwg, lid);
    if n >= st.node_count || voff[S.max_nodes] > S.max_vertices || toff[S.max_nodes] > S.max_triangles {
        return;
    }
    let c = node_coords(n, st.dims);
    var v = voff[n];
    for (var a = 0u; a < 3u; a++) {
        if !crossed(c, a) {
            continue;
        }
        var d = c;
        d[a] += 1u;
        let pa = phi[n];
        let t = clamp((S.iso - pa) / (phi[node_id(d, st.dims)] - pa), 0.0, 1.0);
        var x = st.origin + vec3<f32>(c) * S.cell;
        x[a] += S.cell * t;
        let g = mix(gradient(c), gradient(d), t);
        let len = length(g);
        let nrm = select(vec3<f32>(0.0), -g / len, len > 0.0);
        if v < S.max_vertices {
            vertices[2u * v] = vec4<f32>(clamp(x, S.clip_min, S.clip_max), 1.0);
            vertices[2u * v + 1u] = vec4<f32>(nrm, 0.0);
        }
        v += 1u;
    }
    if c.x + 1u >= st.dims.x || c.y + 1u >= st.dims.y || c.z + 1u >= st.dims.z {
        return;
    }
    var case_ = 0u;
    for (var k = 0u; k < 8u; k++) {
        let o = vec3<u32>(k & 1u, (k >> 1u) & 1u, (k >> 2u) & 1u);
        if phi[node_id(c + o, st.dims)] > S.iso {
            case_ |= 1u << k;
        }
    }
    var t = toff[n];
    for (var k = 0u; k < MC_ROW; k += 3u) {
        if table[case_ * MC_ROW + k] == 255u {
            break;
        }
        if t < S.max_triangles {
            for (var q = 0u; q < 3u; q++) {
                indices[3u * t + q] = edge_vertex(c, table[case_ * MC_ROW + k + q]);
            }
        }
        t += 1u;
    }
}

// Vertex index of cube edge e of the cell at c (edge numbering: surface/tables.rs).
fn edge_vertex(c: vec3<u32>, e: u32) -> u32 {
    let axis = e / 4u;
    let o = e % 4u;
    var off = vec3<u32>(0u);
    var b0 = 1u;
    var b1 = 2u;
    if axis == 1u {
        b0 = 0u;
    } else if axis == 2u {
        b0 = 0u;
        b1 = 1u;
    }
    off[b0] = o & 1u;
    off[b1] = (o >> 1u) & 1u;
    let owner = c + off;
    var rank = 0u;
    for (var b = 0u; b < axis; b++) {
        if crossed(owner, b) {
            rank += 1u;
        }
    }
    return voff[node_id(owner, st.dims)] + rank;
}
