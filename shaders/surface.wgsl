// servocell: the one surface shader of the renderer (src/render).
//
// Vertices are in a model frame; `draw.view_from_model` maps them to the view camera's
// OpenCV optical frame (x right, y down, z forward) and `frame.clip_from_view` is the
// exact pinhole clip matrix of src/render/projection.rs.
//
// Materials (draw.params.x; each has its fragment entry point below):
//   0  plain Lambertian surface
//   1  planar board in z = 0 of the model frame, carrying analytic anti-aliased dots:
//      each pixel's ray is intersected with the board plane exactly, and each dot's
//      coverage is a box filter of width one pixel across its edge, using the exact
//      Jacobian of the pixel → plane map (no MSAA, no screen-space derivatives); the
//      dot flagged as marker (w = 1) is painted in draw.mark_colour
//   2  solid of revolution about the model z axis with painted bands (circles of
//      constant z) and a reference mark (a disc about a 3D point)
//   3  unlit colour (lines of the world view)

struct Frame {
    clip_from_view: mat4x4<f32>,
    // Upper-left 3x3 (by columns) = K^-1 of the view camera.
    k_inv: mat4x4<f32>,
    // Direction the light travels, in the view frame.
    light_dir: vec4<f32>,
    // x: ambient, y: diffuse.
    light: vec4<f32>,
};

struct Draw {
    view_from_model: mat4x4<f32>,
    base_colour: vec4<f32>,
    paint_colour: vec4<f32>,
    mark_colour: vec4<f32>,
    // x: material, y: number of dots, z: number of bands.
    params: vec4<f32>,
    // (z, half width, 0, 0) of each band, model frame.
    bands: array<vec4<f32>, 8>,
    // Reference mark: centre xyz (model frame), radius w (0: none).
    mark: vec4<f32>,
};

const MAX_DOTS: u32 = 256u;

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> draw: Draw;
// [0, 256): (x, y, radius, marker flag) of each dot, board plane coordinates;
// [256, 512): each dot's screen box (u0, v0, u1, v1) in pixels, written every frame.
@group(1) @binding(1) var<uniform> dots: array<vec4<f32>, 512>;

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

// Two-sided Lambertian factor: the normal is turned towards the viewer.
fn lambert(view_normal: vec3<f32>, view_pos: vec3<f32>) -> f32 {
    var n = normalize(view_normal);
    if (dot(n, view_pos) > 0.0) {
        n = -n;
    }
    let to_light = -normalize(frame.light_dir.xyz);
    return frame.light.x + frame.light.y * max(dot(n, to_light), 0.0);
}

// Coverage (0..1) of the union of the board's plain dots (x) and of its marker dot (y)
// at the pixel `frag`.
fn dot_coverage(frag: vec2<f32>) -> vec2<f32> {
    let count = min(u32(draw.params.y), MAX_DOTS);
    // Pixel centres at integer coordinates: framebuffer (i + 0.5) is pixel i.
    let pix = frag - vec2<f32>(0.5, 0.5);
    // Most of the board is far from every dot: test the dots' screen boxes first.
    var near_one = false;
    for (var i = 0u; i < count; i = i + 1u) {
        let b = dots[MAX_DOTS + i];
        if (pix.x >= b.x && pix.x <= b.z && pix.y >= b.y && pix.y <= b.w) {
            near_one = true;
            break;
        }
    }
    if (!near_one) {
        return vec2<f32>(0.0, 0.0);
    }
    let kinv = mat3x3<f32>(frame.k_inv[0].xyz, frame.k_inv[1].xyz, frame.k_inv[2].xyz);
    // Pixel centres at integer coordinates: framebuffer (i + 0.5) is pixel i.
    let m = kinv * vec3<f32>(frag.x - 0.5, frag.y - 0.5, 1.0);
    let mu = kinv[0];
    let mv = kinv[1];
    let r1 = draw.view_from_model[0].xyz;
    let r2 = draw.view_from_model[1].xyz;
    let n = draw.view_from_model[2].xyz;
    let t = draw.view_from_model[3].xyz;
    let nm = dot(n, m);
    let lam = dot(n, t) / nm;
    let p = lam * m - t;
    let q = vec2<f32>(dot(r1, p), dot(r2, p));
    // d(plane point)/du and /dv.
    let dpu = lam * (mu - m * (dot(n, mu) / nm));
    let dpv = lam * (mv - m * (dot(n, mv) / nm));
    let qu = vec2<f32>(dot(r1, dpu), dot(r2, dpu));
    let qv = vec2<f32>(dot(r1, dpv), dot(r2, dpv));
    var cov = vec2<f32>(0.0, 0.0);
    for (var i = 0u; i < count; i = i + 1u) {
        let b = dots[MAX_DOTS + i];
        if (pix.x < b.x || pix.x > b.z || pix.y < b.y || pix.y > b.w) {
            continue;
        }
        let d = q - dots[i].xy;
        let g = length(d);
        let radius = dots[i].z;
        // Far from this dot: skip the gradient.
        if (g > 2.0 * radius + 4.0 * (length(qu) + length(qv))) {
            continue;
        }
        let dir = d / max(g, 1e-20);
        let grad = length(vec2<f32>(dot(dir, qu), dot(dir, qv)));
        let sd = (radius - g) / max(grad, 1e-20);
        let c = clamp(0.5 + sd, 0.0, 1.0);
        if (dots[i].w > 0.5) {
            cov.y = max(cov.y, c);
        } else {
            cov.x = max(cov.x, c);
        }
    }
    return cov;
}

fn lit(colour: vec3<f32>, in: VsOut) -> vec4<f32> {
    let shade = lambert(in.view_normal, in.view_pos);
    return vec4<f32>(clamp(colour * shade, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
}

// One entry point per material (each draw uses the pipeline of its own): a software
// rasterizer runs every branch of a shader under a mask, so a single shader with a
// branch per material would make every board pixel pay for the lathe's bands.

// Material 0: plain Lambertian surface.
@fragment
fn fs_plain(in: VsOut) -> @location(0) vec4<f32> {
    return lit(draw.base_colour.rgb, in);
}

// Material 1: the planar board with its dots.
@fragment
fn fs_board(in: VsOut) -> @location(0) vec4<f32> {
    var colour = draw.base_colour.rgb;
    let c = dot_coverage(in.clip.xy);
    colour = mix(colour, draw.paint_colour.rgb, c.x);
    colour = mix(colour, draw.mark_colour.rgb, c.y);
    return lit(colour, in);
}

// Material 2: the solid of revolution with its bands and reference mark.
@fragment
fn fs_lathe(in: VsOut) -> @location(0) vec4<f32> {
    let dzx = dpdxFine(in.model_pos.z);
    let dzy = dpdyFine(in.model_pos.z);
    let dpx = dpdxFine(in.model_pos);
    let dpy = dpdyFine(in.model_pos);
    var colour = draw.base_colour.rgb;
    let zgrad = max(length(vec2<f32>(dzx, dzy)), 1e-20);
    var c = 0.0;
    let nb = min(u32(draw.params.z), 8u);
    for (var k = 0u; k < nb; k = k + 1u) {
        let b = draw.bands[k];
        let sd = (b.y - abs(in.model_pos.z - b.x)) / zgrad;
        c = max(c, clamp(0.5 + sd, 0.0, 1.0));
    }
    colour = mix(colour, draw.paint_colour.rgb, c);
    if (draw.mark.w > 0.0) {
        let d = in.model_pos - draw.mark.xyz;
        let g = length(d);
        let dir = d / max(g, 1e-20);
        let grad = max(length(vec2<f32>(dot(dir, dpx), dot(dir, dpy))), 1e-20);
        let cm = clamp(0.5 + (draw.mark.w - g) / grad, 0.0, 1.0);
        colour = mix(colour, draw.mark_colour.rgb, cm);
    }
    return lit(colour, in);
}

// Material 3: unlit colour (lines of the world view).
@fragment
fn fs_unlit(in: VsOut) -> @location(0) vec4<f32> {
    return vec4<f32>(draw.base_colour.rgb, 1.0);
}
