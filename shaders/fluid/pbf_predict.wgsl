// PBF predict (Macklin and Müller 2013): v* = v + dt g, x* = x + dt v* (m/s, m), with no wall
// response yet (the iterations clamp); the start x goes to `start` in this unsorted order, and
// the grid carries it into sorted order (`grid_rank_carry`) as `prev`, the start A of each
// particle's segment A -> B for the contact search. The same invocation does the grid's count
// at x* (grid.wgsl's `grid_count`, one dispatch fewer a substep), so the grid that follows
// goes on from its scan. CPU twin: `sph::pbf2013::predict`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read_write> state: SimState;
@group(0) @binding(2) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> start: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> cellrank: array<vec2<u32>>;
@group(0) @binding(7) var<uniform> F: FrameParams;

// The substep's dt by the plan's rule (plan_rule.wgsl: the grid's rank commits it) and the
// particle count, read from the state once a workgroup.
var<workgroup> wg_dt: f32;
var<workgroup> wg_count: u32;

@compute @workgroup_size(256)
fn pbf_predict(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    if lid == 0u {
        wg_dt = planned_dt();
        wg_count = atomicLoad(&state.count);
    }
    let dt = workgroupUniformLoad(&wg_dt);
    let count = workgroupUniformLoad(&wg_count);
    let i = linear_id(wid, nwg, lid);
    if i >= arrayLength(&cellrank) {
        return;
    }
    var c = SKIP;
    if i < count && pos[i].w == FLAG_ALIVE {
        let x = pos[i].xyz;
        let v = vel[i].xyz + dt * P.gravity;
        let xs = vec4<f32>(x + dt * v, FLAG_ALIVE);
        start[i] = vec4<f32>(x, 0.0);
        pos[i] = xs;
        vel[i] = vec4<f32>(v, 0.0);
        c = grid_cell_of(xs, v, P);
    }
    // grid.wgsl's `count_in_cell` over this pass's bindings.
    if c == NON_FINITE_CELL {
        atomicAdd(&state.removed_non_finite, 1u);
    }
    if c >= NON_FINITE_CELL {
        cellrank[i] = vec2<u32>(SKIP, 0u);
    } else {
        cellrank[i] = vec2<u32>(c, atomicAdd(&cell_count[c], 1u));
    }
}
