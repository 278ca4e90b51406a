// One invocation: the sorted arrays now hold cell_start[num_cells] particles, none flagged.

@group(0) @binding(0) var<storage, read_write> state: SimState;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;

@compute @workgroup_size(1)
fn grid_commit() {
    atomicStore(&state.count, cell_start[arrayLength(&cell_start) - 1u]);
    atomicStore(&state.pending, 0u);
}
