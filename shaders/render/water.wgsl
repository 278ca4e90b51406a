// Water mesh: Fresnel reflection of a sky colour (Schlick), Blinn-Phong specular, and a depth
// tint from the water thickness in front of the solids (their depth, copied before this pass).

// After `render/prelude.wgsl` (Globals, G).
@group(0) @binding(1) var solid_depth: texture_depth_2d;

struct WaterIn {
    @location(0) pos: vec4<f32>,
    @location(1) normal: vec4<f32>,
}

struct WaterOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

@vertex
fn water_vs(v: WaterIn) -> WaterOut {
    var o: WaterOut;
    o.clip = G.view_proj * vec4<f32>(v.pos.xyz, 1.0);
    o.world = v.pos.xyz;
    o.normal = v.normal.xyz;
    return o;
}

fn linear_depth(d: f32) -> f32 {
    let n = G.near_far.x;
    let f = G.near_far.y;
    return n * f / (f - d * (f - n));
}

@fragment
fn water_fs(i: WaterOut) -> @location(0) vec4<f32> {
    let v = normalize(G.eye.xyz - i.world);
    var n = normalize(i.normal);
    if dot(n, v) < 0.0 {
        n = -n;
    }
    let fresnel = 0.02 + 0.98 * pow(1.0 - max(dot(n, v), 0.0), 5.0);
    let hv = normalize(G.light_dir.xyz + v);
    let spec = pow(max(dot(n, hv), 0.0), 96.0);
    let behind = linear_depth(textureLoad(solid_depth, vec2<i32>(i.clip.xy), 0));
    let thickness = max(behind - linear_depth(i.clip.z), 0.0);
    let tint = 1.0 - exp(-G.near_far.z * thickness);
    let body = mix(G.shallow.rgb, G.deep.rgb, tint);
    let sky = vec3<f32>(0.75, 0.85, 0.95);
    let rgb = mix(body, sky, fresnel) + vec3<f32>(spec);
    let alpha = clamp(0.55 + 0.4 * tint + fresnel, 0.0, 1.0);
    return vec4<f32>(rgb, alpha);
}
