// Water queries, one workgroup per query (kind in q.w):
// - column (x, z) = q.xz: over the alive particles within r = h/2 of the vertical line,
//   top = max y + s/2, depth = max y - min y + s, and their count (0: dry);
// - point q.xyz: the volume fraction phi = sum_j (m / rho_j) W_poly6 and the Shepard-
//   normalised velocity sum_j (m / rho_j) v_j W / phi (m/s).
// Rows of the x-fastest grid, as the density pass walks them; the grid is the last substep's.
// CPU twins: `queries::column`, `queries::point`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<uniform> Q: QueryFrame;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> density: array<f32>;
@group(0) @binding(6) var<storage, read> queries: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> answers: array<vec4<f32>>;

var<workgroup> part: array<vec4<f32>, 256>;

fn volume(j: u32) -> f32 {
    let rho = density[j];
    return P.mass / select(P.rest_density, rho, rho > 0.5 * P.rest_density);
}

@compute @workgroup_size(256)
fn query(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let qi = wid.x + wid.y * nwg.x;
    if qi >= Q.count {
        return;
    }
    let q = queries[qi];
    let column = q.w == QUERY_COLUMN;
    let spacing = Q.spacing;
    var acc = vec4<f32>(-BIG, -BIG, 0.0, 0.0);
    if !column {
        acc = vec4<f32>(0.0);
    }
    let c = cell_coords(q.xyz, P);
    if column {
        let r2 = 0.25 * P.h2;
        for (var row = lid; row < 3u * P.dims.y; row += WG) {
            let cc = vec3<u32>(c.x, row / 3u, c.z);
            let rr = row_cells(cc, 0, i32(row % 3u) - 1, P);
            if rr.x == rr.y {
                continue;
            }
            for (var j = cell_start[rr.x]; j < cell_start[rr.y]; j++) {
                let x = pos[j];
                let d = x.xz - q.xz;
                if x.w == FLAG_ALIVE && dot(d, d) < r2 {
                    acc = vec4<f32>(max(acc.x, x.y), max(acc.y, -x.y), acc.z + 1.0, 0.0);
                }
            }
        }
    } else if lid < 9u {
        let rr = row_near(q.xyz, c, i32(lid % 3u) - 1, i32(lid / 3u) - 1, P);
        if rr.x != rr.y {
            for (var j = cell_start[rr.x]; j < cell_start[rr.y]; j++) {
                let x = pos[j];
                let d = q.xyz - x.xyz;
                let r2 = dot(d, d);
                if x.w == FLAG_ALIVE && r2 < P.h2 {
                    let w = P.h2 - r2;
                    let wv = volume(j) * P.poly6 * w * w * w;
                    acc += vec4<f32>(wv * vel[j].xyz, wv);
                }
            }
        }
    }
    part[lid] = acc;
    workgroupBarrier();
    for (var s = WG / 2u; s > 0u; s /= 2u) {
        if lid < s {
            let a = part[lid];
            let b = part[lid + s];
            if column {
                part[lid] = vec4<f32>(max(a.x, b.x), max(a.y, b.y), a.z + b.z, 0.0);
            } else {
                part[lid] = a + b;
            }
        }
        workgroupBarrier();
    }
    if lid == 0u {
        let t = part[0];
        if column {
            if t.z > 0.0 {
                answers[qi] = vec4<f32>(t.x + 0.5 * spacing, t.x + t.y + spacing, t.z, 1.0);
            } else {
                answers[qi] = vec4<f32>(0.0);
            }
        } else {
            var v = vec3<f32>(0.0);
            if t.w > 1e-6 {
                v = t.xyz / t.w;
            }
            answers[qi] = vec4<f32>(v, t.w);
        }
    }
}
