// Start of every cascata compute shader (`gpu::PRELUDE`): the workgroup size and the linear
// index of a dispatch spread over a 2-D grid of workgroups (`gpu::dispatch_grid`), and the
// order-preserving float <-> u32 map for atomic min / max. No physics: each module adds its
// own prelude.

const WG: u32 = 256u;

fn linear_id(wid: vec3<u32>, nwg: vec3<u32>, lid: u32) -> u32 {
    return (wid.y * nwg.x + wid.x) * WG + lid;
}

// Order-preserving map of f32 to u32, for atomicMin / atomicMax on floats.
fn float_to_ordered(f: f32) -> u32 {
    let b = bitcast<u32>(f);
    return select(b | 0x80000000u, ~b, (b & 0x80000000u) != 0u);
}

fn ordered_to_float(u: u32) -> f32 {
    return bitcast<f32>(select(~u, u & 0x7fffffffu, (u & 0x80000000u) != 0u));
}
