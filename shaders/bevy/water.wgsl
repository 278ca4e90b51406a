// The water surface drawn inside bevy's transparent 3D phase, straight from GpuSurface's
// vertex buffer (position.xyz, 1; normal.xyz, 0: 32 bytes a vertex, world space, metres).
// Colour: a body colour mixed toward the sky by Schlick's Fresnel term
// F = F0 + (1 - F0) (1 - n.v)^5 with F0 = 0.02 (water's, n = 1.33), plus a Blinn-Phong glint;
// alpha grows with F. Output is linear: bevy's target (HDR or sRGB) does the rest.

#import bevy_render::view::View

@group(0) @binding(0) var<uniform> view: View;

// The volume's look (the Rust mirror is `WaterLookUniform` in src/bevy/render.rs).
struct Look {
    // Linear RGB and the alpha seen head-on.
    color: vec4<f32>,
    // Linear RGB of the sky reflected at grazing angles.
    sky: vec4<f32>,
    // Direction toward the light (unit), w unused.
    light: vec4<f32>,
}

@group(1) @binding(0) var<uniform> look: Look;

struct VertexIn {
    @location(0) pos: vec4<f32>,
    @location(1) normal: vec4<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

@vertex
fn vertex(v: VertexIn) -> VertexOut {
    var o: VertexOut;
    o.clip = view.clip_from_world * vec4<f32>(v.pos.xyz, 1.0);
    o.world = v.pos.xyz;
    o.normal = v.normal.xyz;
    return o;
}

@fragment
fn fragment(i: VertexOut) -> @location(0) vec4<f32> {
    let v = normalize(view.world_position - i.world);
    var n = normalize(i.normal);
    if dot(n, v) < 0.0 {
        n = -n;
    }
    let fresnel = 0.02 + 0.98 * pow(1.0 - max(dot(n, v), 0.0), 5.0);
    let h = normalize(look.light.xyz + v);
    let glint = pow(max(dot(n, h), 0.0), 96.0);
    let rgb = mix(look.color.rgb, look.sky.rgb, fresnel) + vec3<f32>(glint);
    let alpha = clamp(look.color.a + fresnel, 0.0, 1.0);
    return vec4<f32>(rgb, alpha);
}
