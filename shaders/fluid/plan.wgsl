// Substep planning (one invocation): reads the previous substep's v_max / a_max, picks
// dt_sub = min(lambda h / (c + v_max), 0.25 sqrt(h / a_max), remaining / substeps_left)
// (adaptive; under PBF min(remaining / substeps_left, reach / (v_max + |g| dt)), the speed
// rule the CPU planned the count with) or the requested dt (fixed). The time a frame could not cover is carried into the
// next, at most P.max_debt of it (a hitch is dropped, not paid back over seconds).
// CPU twin: `sph::timestep` + `CpuFluid::step`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<uniform> F: FrameParams;
@group(0) @binding(2) var<storage, read_write> state: SimState;

@compute @workgroup_size(1)
fn plan() {
    let v = bitcast<f32>(atomicExchange(&state.v_max, 0u));
    let a = bitcast<f32>(atomicExchange(&state.a_max, 0u));
    state.v_max_prev = v;
    state.a_max_prev = a;
    if F.serial != state.serial {
        state.serial = F.serial;
        state.substeps_left = F.substeps;
        atomicStore(&state.penetration, 0u);
        atomicStore(&state.max_neighbours, 0u);
        if F.mode == 0u {
            state.remaining = min(state.remaining, P.max_debt) + F.dt;
        }
    }
    var dt = F.dt;
    if F.mode == 0u {
        let left = max(state.substeps_left, 1u);
        dt = state.remaining / f32(left);
        if P.solver == 0u {
            let courant = P.courant * P.h / (P.sound_speed + v);
            let force = select(BIG, 0.25 * sqrt(P.h / a), a > 0.0);
            dt = min(min(courant, force), dt);
        } else {
            // The speed rule: (v_max + |g| dt) dt <= reach.
            let v_est = v + length(P.gravity) * dt;
            if v_est > 0.0 {
                dt = min(dt, P.pbf_reach / v_est);
            }
        }
        state.remaining = max(state.remaining - dt, 0.0);
    }
    state.substeps_left = max(state.substeps_left, 1u) - 1u;
    state.dt = dt;
    // PBF: the speed a substep's corrections may add is what moving `cap_reach` in a substep of
    // the frame's nominal length gives, whatever the substep's length (see pbf_velocity.wgsl).
    var nominal = F.dt;
    if F.mode == 0u {
        nominal = F.dt / f32(max(P.pbf_substeps, 1u));
    }
    state.v_cap = P.pbf_cap_reach / nominal;
    // s_corr moves particles the same distance a substep whatever its length: in a substep the
    // speed rule shortened it is weighed by (dt / nominal)^2, the same pressure as at the
    // nominal substep (pbf_correct.wgsl; CPU twin `sph::pbf2013::scorr_scale`).
    let short = min(dt / nominal, 1.0);
    state.scorr_scale = short * short;
    state.substeps_lo += 1u;
    if state.substeps_lo == 0u {
        state.substeps_hi += 1u;
    }
}
