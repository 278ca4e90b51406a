// Symplectic Euler and the domain walls (paper: D = B + c ((C - B) . n) n, c = 1 + e):
//   v += a dt, x += v dt; closed face: x_n pushed back by c * penetration, v_n -> -e v_n if
//   moving in; open face: flagged escaped. Non-finite state is flagged. Reduces max |v| and
//   the deepest penetration before the response. CPU twin: `sph::muller2003::integrate`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read_write> state: SimState;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> accel: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> prev: array<vec4<f32>>;

var<workgroup> wg_vmax: atomic<u32>;
var<workgroup> wg_pen: atomic<u32>;

@compute @workgroup_size(256)
fn integrate_pass(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    var vmax = 0.0;
    var pen = 0.0;
    if i < cell_start[P.num_cells] && pos[i].w == FLAG_ALIVE {
        let dt = state.dt;
        prev[i] = vec4<f32>(pos[i].xyz, 0.0);
        var v = vel[i].xyz + accel[i].xyz * dt;
        var x = pos[i].xyz + v * dt;
        var escaped = false;
        let e = P.restitution;
        for (var a = 0u; a < 3u; a++) {
            let lo = P.domain_min[a];
            let hi = P.domain_max[a];
            if x[a] < lo {
                if (P.open_mask & (1u << (2u * a))) != 0u {
                    escaped = true;
                } else {
                    let p = lo - x[a];
                    pen = max(pen, p);
                    x[a] = min(x[a] + (1.0 + e) * p, hi);
                    if v[a] < 0.0 {
                        v[a] *= -e;
                    }
                }
            } else if x[a] > hi {
                if (P.open_mask & (1u << (2u * a + 1u))) != 0u {
                    escaped = true;
                } else {
                    let p = x[a] - hi;
                    pen = max(pen, p);
                    x[a] = max(x[a] - (1.0 + e) * p, lo);
                    if v[a] > 0.0 {
                        v[a] *= -e;
                    }
                }
            }
        }
        var flag = FLAG_ALIVE;
        if !(finite3(x) && finite3(v)) {
            flag = FLAG_NON_FINITE;
            atomicAdd(&state.removed_non_finite, 1u);
            atomicAdd(&state.pending, 1u);
        } else if escaped {
            flag = FLAG_ESCAPED;
            atomicAdd(&state.removed_escaped, 1u);
            atomicAdd(&state.pending, 1u);
        } else {
            vmax = length(v);
        }
        pos[i] = vec4<f32>(x, flag);
        vel[i] = vec4<f32>(v, 0.0);
    }
    atomicMax(&wg_vmax, bitcast<u32>(vmax));
    atomicMax(&wg_pen, bitcast<u32>(pen));
    workgroupBarrier();
    if lid == 0u {
        atomicMax(&state.v_max, atomicLoad(&wg_vmax));
        atomicMax(&state.penetration, atomicLoad(&wg_pen));
    }
}
