// The fluid's read-write view (group 0, `fluid::FluidView`) for the passes of other modules
// that act on the particles inside a substep (the coupling's solids terms and contacts), at
// the array holding the latest data. All storage is read_write, as the layout declares it.
// `pos_lambda` (PBF; one element under WCSPH) holds x*_i and, in w, lambda_i, what the correction
// will use: a pass that adds
// to a particle's density and constraint terms writes it again from them (prelude
// `pbf_lambda_of`), so no lambda pass runs between the solids' terms and the correction.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read_write> state: SimState;
@group(0) @binding(2) var<storage, read_write> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> prev: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> density: array<f32>;
@group(0) @binding(7) var<storage, read_write> accel: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> pos_lambda: array<vec4<f32>>;
