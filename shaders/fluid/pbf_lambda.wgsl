// PBF constraint multiplier (Macklin and Müller 2013) again, after a coupling added the solids'
// share to the terms of pbf_density.wgsl (which writes lambda from its own terms; prelude
// `pbf_lambda_of`):
//   lambda_i = -C_i / (|grad_i|^2 + others_i + epsilon) (m^2), C_i = max(rho_i / rho0 - 1, 0),
// so that pbf_correct.wgsl reads one number per neighbour instead of recomputing it from five.
// CPU twin: the lambda of `sph::pbf2013::corrections` (`tests/pbf_gpu.rs` reads the corrected
// positions back).

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> density: array<f32>;
@group(0) @binding(3) var<storage, read> terms: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> lambda: array<f32>;

@compute @workgroup_size(256)
fn pbf_lambda(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if i >= cell_start[P.num_cells] {
        return;
    }
    lambda[i] = pbf_lambda_of(density[i], terms[i], P);
}
