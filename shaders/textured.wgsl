// servocell: the textured-plane shader of the renderer (src/render/texture.rs).
//
// A rectangle in z = 0 of its model frame carrying an image (a natural planar target,
// thesis §6.2.3), sampled through its mipmap chain with trilinear, anisotropic
// filtering (the screen-space derivatives of the texture coordinates choose the level:
// a texture seen from afar or at a grazing angle is averaged, not aliased). The texel
// (i, j) of a W × H image covers [i, i + 1)/W × [j, j + 1)/H of the texture square, so
// its centre lies at min + ((i + 1/2)/W, (j + 1/2)/H) ⊙ (max − min) in the plane.
//
// Shading: the Lambertian term of shaders/surface.wgsl times the texture and a gain
// (draw.base_colour), plus a Blinn–Phong specular highlight of the directional light
// (draw.surface.x its strength, draw.surface.y its exponent): it moves over the target
// as the camera moves, the "light reflection" of thesis §6.2.

struct Frame {
    clip_from_view: mat4x4<f32>,
    light_dir: vec4<f32>,
    // x: ambient, y: diffuse.
    light: vec4<f32>,
};

// The layout of surface.wgsl's Draw, then the two fields of a textured plane.
struct Draw {
    view_from_model: mat4x4<f32>,
    base_colour: vec4<f32>,
    paint_colour: vec4<f32>,
    mark_colour: vec4<f32>,
    params: vec4<f32>,
    bands: array<vec4<f32>, 8>,
    mark: vec4<f32>,
    mark_end: vec4<f32>,
    // (min.x, min.y, 1 / (max.x − min.x), 1 / (max.y − min.y)) of the rectangle.
    uv: vec4<f32>,
    // x: specular strength, y: specular exponent.
    surface: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> draw: Draw;
@group(2) @binding(0) var picture: texture_2d<f32>;
@group(2) @binding(1) var picture_sampler: sampler;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) model_pos: vec3<f32>,
    @location(1) view_pos: vec3<f32>,
    @location(2) view_normal: vec3<f32>,
};

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>) -> VsOut {
    var out: VsOut;
    let vp = draw.view_from_model * vec4<f32>(position, 1.0);
    out.clip = frame.clip_from_view * vp;
    out.model_pos = position;
    out.view_pos = vp.xyz;
    out.view_normal = (draw.view_from_model * vec4<f32>(normal, 0.0)).xyz;
    return out;
}

@fragment
fn fs_textured(in: VsOut) -> @location(0) vec4<f32> {
    let uv = (in.model_pos.xy - draw.uv.xy) * draw.uv.zw;
    let texel = textureSample(picture, picture_sampler, uv).rgb;
    // Two-sided: the normal turned towards the viewer.
    var n = normalize(in.view_normal);
    if (dot(n, in.view_pos) > 0.0) {
        n = -n;
    }
    let to_light = -normalize(frame.light_dir.xyz);
    let shade = frame.light.x + frame.light.y * max(dot(n, to_light), 0.0);
    var colour = texel * draw.base_colour.rgb * shade;
    if (draw.surface.x > 0.0) {
        let to_eye = -normalize(in.view_pos);
        let h = normalize(to_light + to_eye);
        let s = draw.surface.x * pow(max(dot(n, h), 0.0), draw.surface.y);
        colour = colour + vec3<f32>(s);
    }
    return vec4<f32>(clamp(colour, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
}
