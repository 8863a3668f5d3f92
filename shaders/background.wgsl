// The background of a tracked region (src/render/background.rs): the colour and the far
// depth that the pass's clear writes over a whole frame, written only where the region's
// scissor lets it.

struct Background {
    colour: vec4<f32>,
};

@group(0) @binding(0) var<uniform> background: Background;

// One triangle over the whole viewport: (-1, -1), (3, -1), (-1, 3).
@vertex
fn vs_background(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 0.5, 1.0);
}

struct BackgroundOut {
    @location(0) colour: vec4<f32>,
    // The clear's depth, exactly (not an interpolated one).
    @builtin(frag_depth) depth: f32,
};

@fragment
fn fs_background() -> BackgroundOut {
    var out: BackgroundOut;
    out.colour = background.colour;
    out.depth = 1.0;
    return out;
}
