// PBF neighbour lists, once per substep after the grid: the sorted indices j != i with
// |x*_i - x*_j| < h at the predicted positions, in the grid's visiting order (3 x 3 rows of
// 3 cells), entry k of particle i at list[k list_stride + i] (consecutive particles read
// consecutive words). The substep's density, correction and velocity passes sum over these
// instead of the 27 cells' ~200 candidates. Keeps the first P.list_len; the count stored is
// the full one (readers take the min); the frame's largest count goes to
// state.max_neighbours. CPU twin: `sph::pbf2013::neighbour_lists`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read_write> state: SimState;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> list: array<u32>;
@group(0) @binding(5) var<storage, read_write> list_count: array<u32>;

var<workgroup> wg_most: atomic<u32>;

@compute @workgroup_size(256)
fn pbf_neighbours(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    var n = 0u;
    if i < cell_start[P.num_cells] {
        let xi = pos[i].xyz;
        let c = cell_coords(xi, P);
        for (var dz = -1; dz <= 1; dz++) {
            for (var dy = -1; dy <= 1; dy++) {
                let rr = row_cells(c, dy, dz, P);
                if rr.x == rr.y {
                    continue;
                }
                let b = cell_start[rr.y];
                for (var j = cell_start[rr.x]; j < b; j++) {
                    let d = xi - pos[j].xyz;
                    if dot(d, d) < P.h2 && j != i {
                        if n < P.list_len {
                            list[n * P.list_stride + i] = j;
                        }
                        n += 1u;
                    }
                }
            }
        }
        list_count[i] = n;
    }
    atomicMax(&wg_most, n);
    workgroupBarrier();
    if lid == 0u {
        atomicMax(&state.max_neighbours, atomicLoad(&wg_most));
    }
}
