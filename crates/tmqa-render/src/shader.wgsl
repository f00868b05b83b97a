// Lambertian shading of a textured, optionally vertex-coloured, mesh (tmqa-render). The
// numbers are tmqa-conditions's; the MODE_* constants are put before this source from
// tmqa-render's Mode.

struct Frame {
    clip_from_object: mat4x4<f32>,
    view_from_object: mat4x4<f32>,
    // Direction towards the light, camera space.
    light_direction: vec4<f32>,
    // x: ambient, y: diffuse, z: mode (one of the MODE_* constants).
    params: vec4<f32>,
};

struct MaterialParams {
    // Linear RGB Kd, used when the material has no texture.
    diffuse: vec4<f32>,
    // x: 1 when the texture holds the albedo; y: 1 when the vertex colours multiply it.
    flags: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> material: MaterialParams;
@group(1) @binding(1) var albedo_texture: texture_2d<f32>;
@group(1) @binding(2) var albedo_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) colour: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) view_position: vec3<f32>,
    @location(1) view_normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) colour: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.clip_from_object * vec4<f32>(v.position, 1.0);
    out.view_position = (frame.view_from_object * vec4<f32>(v.position, 1.0)).xyz;
    // The object transform is a similarity, so it maps normals like directions.
    out.view_normal = (frame.view_from_object * vec4<f32>(v.normal, 0.0)).xyz;
    // OBJ's v runs up the image, texture rows run down.
    out.uv = vec2<f32>(v.uv.x, 1.0 - v.uv.y);
    out.colour = v.colour;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    // Sampled before any branch: implicit derivatives need uniform control flow.
    let texel = textureSample(albedo_texture, albedo_sampler, in.uv).rgb;
    let mode = u32(frame.params.z + 0.5);
    if mode == MODE_MASK {
        return vec4<f32>(1.0, 1.0, 1.0, 1.0);
    }
    var albedo = material.diffuse.rgb;
    if material.flags.x > 0.5 {
        albedo = texel;
    }
    // glTF 2.0 section 3.9.2: the base colour times COLOR_0, in linear light.
    if material.flags.y > 0.5 {
        albedo = albedo * in.colour;
    }
    if mode == MODE_ALBEDO {
        return vec4<f32>(albedo, 1.0);
    }
    if mode == MODE_SHADING {
        albedo = vec3<f32>(1.0, 1.0, 1.0);
    }
    var n = normalize(in.view_normal);
    // Two-sided lighting: scans are often open or inconsistently wound.
    if dot(n, -in.view_position) < 0.0 {
        n = -n;
    }
    let lambert = max(dot(n, frame.light_direction.xyz), 0.0);
    return vec4<f32>(albedo * (frame.params.x + frame.params.y * lambert), 1.0);
}
