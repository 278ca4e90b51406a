// Solids (colliders, bodies, the domain floor): Lambert + ambient.

// After `render/prelude.wgsl` (Globals, G).

struct SolidIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
}

struct SolidOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
}

@vertex
fn solid_vs(v: SolidIn) -> SolidOut {
    var o: SolidOut;
    o.clip = G.view_proj * vec4<f32>(v.pos, 1.0);
    o.normal = v.normal;
    o.color = v.color;
    return o;
}

@fragment
fn solid_fs(i: SolidOut) -> @location(0) vec4<f32> {
    let n = normalize(i.normal);
    let diffuse = abs(dot(n, G.light_dir.xyz));
    return vec4<f32>(i.color.rgb * (0.25 + 0.75 * diffuse), 1.0);
}
