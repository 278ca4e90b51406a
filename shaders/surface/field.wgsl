// Volume-fraction field at every node: phi(x) = sum_j V_j W_poly6(|x - x_j|, h), with
// V_j = (m / rho_j) b(rho_j / rho0), gathered through the SPH neighbour grid (no float atomics);
// particles spawned since the last density pass (rho = 0) are left out. b fattens sparse
// particles (streams, sheets, drops) so that they stay above the iso-level: 1 above
// rho / rho0 = SPARSE_HI, SPARSE_BOOST below SPARSE_LO, smooth between. CPU twin:
// `surface::cpu::field`.

const SPARSE_HI: f32 = 0.6;
const SPARSE_LO: f32 = 0.3;
const SPARSE_BOOST: f32 = 4.0;

fn sparse_boost(rho: f32) -> f32 {
    let t = clamp((rho / P.rest_density - SPARSE_HI) / (SPARSE_LO - SPARSE_HI), 0.0, 1.0);
    return 1.0 + (SPARSE_BOOST - 1.0) * t * t * (3.0 - 2.0 * t);
}

// Groups: 0 the fluid's read-only view (`fluid/view.wgsl`), 1 this pass's own.
@group(1) @binding(0) var<uniform> S: SurfaceParams;
@group(1) @binding(1) var<storage, read> st: SurfaceState;
@group(1) @binding(2) var<storage, read_write> phi: array<f32>;

@compute @workgroup_size(256)
fn surface_field(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    // One workgroup per 8 x 8 x 4 brick of nodes.
    let brick = wid.y * nwg.x + wid.x;
    let bricks = (st.dims + vec3<u32>(7u, 7u, 3u)) / vec3<u32>(8u, 8u, 4u);
    if brick >= bricks.x * bricks.y * bricks.z {
        return;
    }
    let bc = vec3<u32>(brick % bricks.x, (brick / bricks.x) % bricks.y, brick / (bricks.x * bricks.y));
    let nc = bc * vec3<u32>(8u, 8u, 4u) + vec3<u32>(lid % 8u, (lid / 8u) % 8u, lid / 64u);
    if any(nc >= st.dims) {
        return;
    }
    let n = node_id(nc, st.dims);
    let q = st.origin + vec3<f32>(nc) * S.cell;
    let c = cell_coords(q, P);
    var sum = 0.0;
    // Whole rows, not the fluid sweeps' `row_near`: a workgroup's 8 x 8 x 4 nodes span the
    // cells about them, so a subgroup would run the union of its nodes' cuts, and the cut's
    // arithmetic made this pass slower (H100, BENCHMARKS.md run 45: 1.29 -> 1.40 ms at 1M).
    for (var dz = -1; dz <= 1; dz++) {
        for (var dy = -1; dy <= 1; dy++) {
            let r = row_cells(c, dy, dz, P);
            if r.x == r.y {
                continue;
            }
            let b = cell_start[r.y];
            for (var j = cell_start[r.x]; j < b; j++) {
                let d = q - pos[j].xyz;
                let r2 = dot(d, d);
                let rho = density[j];
                if r2 < P.h2 && rho > 0.0 {
                    let w = P.h2 - r2;
                    sum += w * w * w * sparse_boost(rho) / rho;
                }
            }
        }
    }
    phi[n] = P.mass * P.poly6 * sum;
}
