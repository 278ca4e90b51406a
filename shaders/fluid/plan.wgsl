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
    commit_plan();
}
