// Heightmap bindings and helpers shared by the passes that read the layers (contact,
// ground_support): bindings 1 and 6..12 of group 0; each pass declares the others.

@group(0) @binding(1) var<uniform> C: ContactParams;
@group(0) @binding(6) var<storage, read> bodies: array<Body>;
@group(0) @binding(7) var<storage, read_write> accum: array<atomic<u32>>;
@group(0) @binding(8) var ground_s: texture_2d<f32>;
@group(0) @binding(9) var top_s: texture_2d<f32>;
@group(0) @binding(10) var bot_s: texture_2d<f32>;
@group(0) @binding(11) var ground_o: texture_2d<u32>;
@group(0) @binding(12) var top_o: texture_2d<u32>;

fn texel_of(p: vec3<f32>) -> vec2<i32> {
    let t = floor((p.xz - C.min_xz) / C.texel);
    return vec2<i32>(clamp(t, vec2<f32>(0.0), vec2<f32>(C.res - vec2<u32>(1u))));
}

// The moving layers at p as they are now: a body moves on within the frame (its velocity
// changes every substep), so its layers are read at p - offset and raised by offset.y, where
// offset is its displacement since the heightmap was drawn (rotation within a frame is not
// followed). Top and bottom are moved out by the particle radius: a particle stands for a
// cube of water of side s around its centre, so its centre stays s/2 from a body's faces, as
// the walls' virtual fluid keeps it from the domain's. owner 0: no body there.
struct Moving {
    top: vec4<f32>,     // normal, height of the top
    bot: vec4<f32>,     // normal, height of the bottom
    owner: u32,
    off: vec3<f32>,     // the body's offset (texel_of(p - off) is the texel read)
}

fn moving_at(p: vec3<f32>) -> Moving {
    var m = Moving(vec4<f32>(0.0), vec4<f32>(0.0), 0u, vec3<f32>(0.0));
    let first = textureLoad(top_o, texel_of(p), 0).x;
    if first == 0u {
        return m;
    }
    let off = bodies[first - 1u].offset.xyz;
    m.off = off;
    let t = texel_of(p - off);
    m.owner = textureLoad(top_o, t, 0).x;
    m.top = textureLoad(top_s, t, 0) + vec4<f32>(0.0, 0.0, 0.0, off.y + C.radius);
    m.bot = textureLoad(bot_s, t, 0) + vec4<f32>(0.0, 0.0, 0.0, off.y - C.radius);
    return m;
}

// 0: free, 1: below the ground, 2: inside a moving body.
fn solid_at(p: vec3<f32>) -> u32 {
    if p.y < textureLoad(ground_s, texel_of(p), 0).w {
        return 1u;
    }
    let m = moving_at(p);
    if m.owner != 0u && p.y <= m.top.w && p.y >= m.bot.w {
        return 2u;
    }
    return 0u;
}

fn add64(slot: u32, x: f32) {
    let v = i32(clamp(round(x * C.scale), -2147483520.0, 2147483520.0));
    let u = bitcast<u32>(v);
    let old = atomicAdd(&accum[slot], u);
    let carry = select(0u, 1u, old + u < old);
    let hi = select(0u, 0xffffffffu, v < 0) + carry;
    if hi != 0u {
        atomicAdd(&accum[slot + 1u], hi);
    }
}
