// servocell: the one surface shader of the renderer (src/render).
//
// Vertices are in a model frame; `draw.view_from_model` maps them to the view camera's
// OpenCV optical frame (x right, y down, z forward) and `frame.clip_from_view` is the
// exact pinhole clip matrix of src/render/projection.rs.
//
// Materials (draw.params.x; each has its fragment entry point below):
//   0  plain Lambertian surface
//   1  planar board in z = 0 of the model frame, carrying analytic anti-aliased dots:
//      each dot is its exact image ellipse (src/render/dot_image.rs, written every
//      frame), its coverage a box filter one pixel wide across the edge from the
//      first-order signed distance −f/|∇f| (no MSAA, no screen-space derivatives), or
//      for a sliver thinner than a pixel the pixel's area inside the ellipse sampled
//      n × n; the dot flagged as marker is painted in draw.mark_colour
//   2  solid of revolution about the model z axis with painted bands (circles of
//      constant z) and a reference mark (a disc about a 3D point)
//   3  unlit colour (lines of the world view)

struct Frame {
    clip_from_view: mat4x4<f32>,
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
    // x: material, y: number of dots, z: number of bands, w: 1 / cos(Δ/2) of a lathe's azimuth steps Δ.
    params: vec4<f32>,
    // (z, half width, largest distance from the axis, 0) of each band, model frame.
    bands: array<vec4<f32>, 8>,
    // Reference mark: the points within w of the segment from mark.xyz to
    // mark_end.xyz (model frame); w = 0: none.
    mark: vec4<f32>,
    mark_end: vec4<f32>,
};

const MAX_DOTS: u32 = 256u;
// Lines per pixel of the sliver coverage (SLIVER_SAMPLES of src/render/dot_image.rs).
const SLIVER_SAMPLES: u32 = 8u;

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> draw: Draw;
// Written every frame, for dot i: [i] its screen box (u0, v0, u1, v1) in pixels;
// [256 + i] its image ellipse's centre and A00, A01; [512 + i] A11, the weight of the
// sliver coverage and the marker flag. Inside: (p − c)ᵀ A (p − c) < 1.
@group(1) @binding(1) var<uniform> dots: array<vec4<f32>, 768>;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) model_pos: vec3<f32>,
    @location(1) view_pos: vec3<f32>,
    @location(2) view_normal: vec3<f32>,
    @location(3) model_normal: vec3<f32>,
    // From the camera centre to the vertex, in the model frame (affine in the position,
    // so interpolated exactly).
    @location(4) model_ray: vec3<f32>,
};

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>) -> VsOut {
    var out: VsOut;
    let vp = draw.view_from_model * vec4<f32>(position, 1.0);
    out.clip = frame.clip_from_view * vp;
    out.model_pos = position;
    out.view_pos = vp.xyz;
    out.view_normal = (draw.view_from_model * vec4<f32>(normal, 0.0)).xyz;
    out.model_normal = normal;
    let m = draw.view_from_model;
    out.model_ray = vec3<f32>(dot(m[0].xyz, vp.xyz), dot(m[1].xyz, vp.xyz), dot(m[2].xyz, vp.xyz));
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
// at the pixel `frag`. `slivers` (a constant at each call, so that the compiler drops
// the sliver coverage where it is false: a software rasterizer would otherwise run it
// under a mask for every pixel) takes the sliver coverage of the dots weighted for it.
fn dot_coverage(frag: vec2<f32>, slivers: bool) -> vec2<f32> {
    let count = min(u32(draw.params.y), MAX_DOTS);
    // Pixel centres at integer coordinates: framebuffer (i + 0.5) is pixel i.
    let pix = frag - vec2<f32>(0.5, 0.5);
    var cov = vec2<f32>(0.0, 0.0);
    for (var i = 0u; i < count; i = i + 1u) {
        let b = dots[i];
        if (pix.x < b.x || pix.x > b.z || pix.y < b.y || pix.y > b.w) {
            continue;
        }
        let e0 = dots[MAX_DOTS + i];
        let e1 = dots[2u * MAX_DOTS + i];
        let d = pix - e0.xy;
        let ad = vec2<f32>(e0.z * d.x + e0.w * d.y, e0.w * d.x + e1.x * d.y);
        let f = dot(d, ad) - 1.0;
        // First-order signed distance (pixels, > 0 inside); f is convex, so it never
        // exceeds the true distance: below −√2/2 the pixel is wholly outside.
        let sd = -f / max(2.0 * length(ad), 1e-20);
        if (sd < -0.75) {
            continue;
        }
        var c = clamp(0.5 + sd, 0.0, 1.0);
        if (slivers && e1.y > 0.0) {
            // A sliver: the pixel's area inside the ellipse by the midpoint rule over
            // SLIVER_SAMPLES lines along the sliver, each line's chord exact (see
            // src/render/dot_image.rs), blended with the first-order coverage by e1.y.
            let along_x = e1.x >= e0.z;
            var area = 0.0;
            for (var k = 0u; k < SLIVER_SAMPLES; k = k + 1u) {
                let s = (f32(k) + 0.5) / f32(SLIVER_SAMPLES) - 0.5;
                // On the line at `along` (pixels from the centre, the sampled
                // coordinate) the ellipse is qa t² + 2 qb t + qc < 0 in the other
                // coordinate t; `across` is the pixel's centre in t.
                var qa = e0.z;
                var qs = e1.x;
                var across = d.x;
                var along = d.y + s;
                if (along_x) {
                    qa = e1.x;
                    qs = e0.z;
                    across = d.y;
                    along = d.x + s;
                }
                let qb = e0.w * along;
                let qc = qs * along * along - 1.0;
                let disc = qb * qb - qa * qc;
                if (disc > 0.0) {
                    let r = sqrt(disc);
                    let lo = (-qb - r) / qa - across;
                    let hi = (-qb + r) / qa - across;
                    area = area + max(0.0, min(hi, 0.5) - max(lo, -0.5));
                }
            }
            c = mix(c, area / f32(SLIVER_SAMPLES), e1.y);
        }
        if (e1.z > 0.5) {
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

// Material 1: the planar board with its dots; `fs_board_slivers` when a dot of the
// frame is a sliver.
fn board(in: VsOut, slivers: bool) -> vec4<f32> {
    var colour = draw.base_colour.rgb;
    let c = dot_coverage(in.clip.xy, slivers);
    colour = mix(colour, draw.paint_colour.rgb, c.x);
    colour = mix(colour, draw.mark_colour.rgb, c.y);
    return lit(colour, in);
}

@fragment
fn fs_board(in: VsOut) -> @location(0) vec4<f32> {
    return board(in, false);
}

@fragment
fn fs_board_slivers(in: VsOut) -> @location(0) vec4<f32> {
    return board(in, true);
}

// The point of the true surface of revolution that the pixel sees. The lathe's facets
// (azimuth steps of Δ; draw.params.w = 1 / cos(Δ/2)) are chords of it: at height z a facet is the
// chord between the surface's points at the azimuths of its two edges, at ρ(z) cos(Δ/2)
// from the axis along its middle azimuth u (the horizontal part of the facet plane's
// normal, from the screen derivatives of `p`), so the surface above `p` is at
// ρ(z) = |p_xy · u| / cos(Δ/2), and `p` lies up to 7.5·10⁻⁵ ρ inside it with 256 steps
// (0.002 px at 0.7 m: a band's edge imaged that much inside its circle). One Newton
// step along the viewing ray from the camera centre onto the cone
// ρ = ρ(z_p) + b (z − z_p) (b = dρ/dz of the profile segment, from the normal) lands
// on the surface to second order in that sag. Flat caps (no radial normal) are exact
// already; the step is bounded where the ray grazes.
fn lathe_surface_point(
    p: vec3<f32>,
    n: vec3<f32>,
    d: vec3<f32>,
    dpx: vec3<f32>,
    dpy: vec3<f32>,
) -> vec3<f32> {
    let facet = cross(dpx, dpy).xy;
    let u = facet / max(length(facet), 1e-30);
    let rho = max(length(p.xy), 1e-12);
    // draw.params.w: 1 / cos(Δ/2).
    let sag = max(abs(dot(p.xy, u)) * draw.params.w - rho, 0.0);
    let nr = length(n.xy);
    let b = -n.z / max(nr, 1e-6);
    // f(s) = |x(s)_xy| − ρ_surface(z(s)) along x(s) = p + (s − 1) d: f(1) = −sag, and
    // f'(1) = (p_xy · d_xy) / ρ − b d_z.
    let slope = min(dot(p.xy, d.xy) / rho - b * d.z, -1e-12);
    let step = max(sag / slope, -20.0 * sag / max(length(d), 1e-12));
    return p + select(0.0, step, nr > 1e-3) * d;
}

// Material 2: the solid of revolution with its bands and reference mark.
@fragment
fn fs_lathe(in: VsOut) -> @location(0) vec4<f32> {
    let p = lathe_surface_point(
        in.model_pos,
        in.model_normal,
        in.model_ray,
        dpdxFine(in.model_pos),
        dpdyFine(in.model_pos),
    );
    // Distance from the axis (for the discs on flat caps).
    let rho = length(p.xy);
    let radial = p.xy / max(rho, 1e-20);
    // The screen derivatives of the surface point, exact at the pixel's centre: the ray
    // of unit depth r = Rᵀ K⁻¹ (u, v, 1) is affine in the pixel, so its fine derivatives
    // are exact, and on the tangent plane (normal N) through p = eye + z r the hit point
    // moves by z (r_u − (N · r_u) / (N · r) r). (The derivatives of p itself are one-pixel
    // differences: on a curved or foreshortened surface they are off by half the second
    // derivative, alternately in the two pixels of a quad, a pixel-grid pattern of up to
    // 0.005 px in the edges' positions.)
    let r = in.model_ray / in.view_pos.z;
    let rx = dpdxFine(r);
    let ry = dpdyFine(r);
    let profile = normalize(vec2<f32>(length(in.model_normal.xy), in.model_normal.z));
    let normal = vec3<f32>(radial * profile.x, profile.y);
    let nr = dot(normal, r);
    let facing = select(nr, -1e-6, abs(nr) < 1e-6);
    let dpx = in.view_pos.z * (rx - dot(normal, rx) / facing * r);
    let dpy = in.view_pos.z * (ry - dot(normal, ry) / facing * r);
    var colour = draw.base_colour.rgb;
    let zgrad = max(length(vec2<f32>(dpx.z, dpy.z)), 1e-20);
    let rgrad = max(length(vec2<f32>(dot(radial, dpx.xy), dot(radial, dpy.xy))), 1e-20);
    var c = 0.0;
    let nb = min(u32(draw.params.z), 8u);
    for (var k = 0u; k < nb; k = k + 1u) {
        let b = draw.bands[k];
        let sd = (b.y - abs(p.z - b.x)) / zgrad;
        let sr = (b.z - rho) / rgrad;
        c = max(c, clamp(0.5 + sd, 0.0, 1.0) * clamp(0.5 + sr, 0.0, 1.0));
    }
    colour = mix(colour, draw.paint_colour.rgb, c);
    if (draw.mark.w > 0.0) {
        // Closest point of the segment, then the distance to it.
        let axis = draw.mark_end.xyz - draw.mark.xyz;
        let len2 = dot(axis, axis);
        var s = 0.0;
        if (len2 > 0.0) {
            s = clamp(dot(p - draw.mark.xyz, axis) / len2, 0.0, 1.0);
        }
        let d = p - (draw.mark.xyz + s * axis);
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
