// Bounds of the alive particles (atomic min / max of order-preserving float bits).
// CPU twin: the fold in `surface::cpu::extract`.

// Groups: 0 the fluid's read-only view (`fluid/view.wgsl`), 1 this pass's own.
@group(1) @binding(0) var<storage, read_write> bounds: array<atomic<u32>, 6>;

var<workgroup> wg: array<atomic<u32>, 6>;

@compute @workgroup_size(256)
fn surface_bounds(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    if lid < 3u {
        atomicStore(&wg[lid], 0xffffffffu);
    }
    workgroupBarrier();
    let i = linear_id(wid, nwg, lid);
    if i < cell_start[P.num_cells] && pos[i].w == FLAG_ALIVE {
        let x = pos[i].xyz;
        for (var a = 0u; a < 3u; a++) {
            let o = float_to_ordered(x[a]);
            atomicMin(&wg[a], o);
            atomicMax(&wg[a + 3u], o);
        }
    }
    workgroupBarrier();
    if lid < 3u {
        atomicMin(&bounds[lid], atomicLoad(&wg[lid]));
        atomicMax(&bounds[lid + 3u], atomicLoad(&wg[lid + 3u]));
    }
}
