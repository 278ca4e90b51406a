// PBF: x*_i = corrected_i for every particle i, the positions an odd count of Jacobi
// iterations left in the scratch array (pbf_correct.wgsl writes to the other of the particle
// and scratch arrays, so the iterations alternate) back into the particle array, where a stage
// other than the velocity update follows the iterations (pbf_velocity.wgsl writes them home
// itself). A dispatch inside the frame's compute pass rather than a buffer copy, which would
// end the pass (about 50 us of CPU a copy on an H200). CPU twin: the corrected positions of
// `sph::pbf2013::corrections` (`tests/pbf_gpu.rs` reads them back after the whole stage).

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> corrected: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> pos: array<vec4<f32>>;

@compute @workgroup_size(256)
fn pbf_commit(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= cell_start[P.num_cells] {
        return;
    }
    pos[i] = corrected[i];
}
