// The fluid's read-only view (group 0, `fluid::FluidView`) for passes of other modules that
// only read the particles (the surface): sorted positions, densities and the cell starts of
// the neighbour grid, at the array holding the latest data.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> density: array<f32>;
