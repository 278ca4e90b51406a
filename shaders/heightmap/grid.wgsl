// The heightmap's grid and constants, for every shader that reads the layers: the passes that
// sample them (sample.wgsl) and the occupancy's (occupancy.wgsl).

struct HeightmapGrid {
    min_xz: vec2<f32>,   // domain min x, z (m)
    texel: vec2<f32>,    // texel size in x, z (m)
    res: vec2<u32>,      // texels in x, z
    slots: u32,          // moving slots in use this frame (array layers of the moving layers)
    _h1: u32,
}

// Height of an empty ground or top texel is below this.
const NO_SURFACE_BELOW: f32 = -1.0e29;

// Array layers of the moving layers (`heightmap::MOVING_SLOTS`); H.slots of them are in use.
const MOVING_SLOTS: u32 = 4u;

// The occupancy's bit for a ground texel with a surface (`heightmap::GROUND_BIT`); bit k < MOVING_SLOTS
// is slot k's, set where its top has an owner.
const GROUND_BIT: u32 = 16u;
// The slots' bits of an occupancy.
const SLOT_BITS: u32 = GROUND_BIT - 1u;
