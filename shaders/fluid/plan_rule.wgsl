// The substep plan's rule (plan.wgsl's header gives it), for the shaders that plan: plan.wgsl,
// and under PBF pbf_predict.wgsl (which takes the dt) and grid_rank.wgsl (which commits it).
// Each declares P (SimParams), F (FrameParams) and state (SimState, read-write) itself.

// The substep's dt from the state the last substep left (nothing written): what `commit_plan`
// stores as state.dt. Under PBF each workgroup of pbf_predict.wgsl takes it, and the grid's
// rank (grid_rank.wgsl, `grid_rank_carry`) commits the plan: the one-invocation dispatch of
// `plan` is left out of the substep. Reads the P, F and state of the shader it is part of.
fn planned_dt() -> f32 {
    let v = bitcast<f32>(atomicLoad(&state.v_max));
    var remaining = state.remaining;
    var left = state.substeps_left;
    if F.serial != state.serial {
        left = F.substeps;
        remaining = frame_owed(remaining);
    }
    return plan_dt(v, bitcast<f32>(atomicLoad(&state.a_max)), remaining, left);
}

// The time owed at a frame's start (s): the debt carried in, at most P.max_debt of it (a hitch
// is dropped, not paid back over seconds), plus the frame's dt (adaptive); `remaining` as it is
// under fixed steps.
fn frame_owed(remaining: f32) -> f32 {
    if F.mode == 0u {
        return min(remaining, P.max_debt) + F.dt;
    }
    return remaining;
}

// dt of a substep with v_max v, a_max a, `remaining` time owed and `left` substeps left.
fn plan_dt(v: f32, a: f32, remaining: f32, left: u32) -> f32 {
    var dt = F.dt;
    if F.mode == 0u {
        dt = remaining / f32(max(left, 1u));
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
    }
    return dt;
}

// The plan: the substep's dt and what follows from it into the state, the reductions taken.
fn commit_plan() {
    let v = bitcast<f32>(atomicExchange(&state.v_max, 0u));
    let a = bitcast<f32>(atomicExchange(&state.a_max, 0u));
    state.v_max_prev = v;
    state.a_max_prev = a;
    if F.serial != state.serial {
        state.serial = F.serial;
        state.substeps_left = F.substeps;
        atomicStore(&state.penetration, 0u);
        atomicStore(&state.max_neighbours, 0u);
        state.remaining = frame_owed(state.remaining);
    }
    let dt = plan_dt(v, a, state.remaining, state.substeps_left);
    if F.mode == 0u {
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
