//! Generates the shipped textures of natural planar targets (thesis §6.2.3) into
//! `assets/textures/` (or the folder given as the first argument), procedurally and
//! deterministically (seeded):
//!
//! - `poster.png`: a poster / book-cover layout — a colour-field composition of
//!   rectangles, discs and triangles, a block-letter title and lines of "words";
//! - `cobbles.png`: a photograph-like surface — cobblestones (Voronoi cells with
//!   mortar joints), each shaded and grained with fractal value noise.
//!
//! `cargo run --example make_textures`
//!
//! Values are linear 8-bit intensities (the renderer's convention).

use std::path::PathBuf;

use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const WIDTH: u32 = 800;
const HEIGHT: u32 = 600;

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("assets/textures"));
    std::fs::create_dir_all(&dir).expect("the output folder");
    for (name, image) in [("poster.png", poster()), ("cobbles.png", cobbles())] {
        let path = dir.join(name);
        image.save(&path).expect("the texture file");
        println!("{}", path.display());
    }
}

/// Fill the pixels of `img` for which `inside(x, y)` holds (pixel centres) with `c`.
fn fill(img: &mut RgbImage, c: [u8; 3], bbox: [f64; 4], inside: impl Fn(f64, f64) -> bool) {
    let x0 = bbox[0].floor().max(0.0) as u32;
    let y0 = bbox[1].floor().max(0.0) as u32;
    let x1 = (bbox[2].ceil().max(0.0) as u32).min(img.width());
    let y1 = (bbox[3].ceil().max(0.0) as u32).min(img.height());
    for y in y0..y1 {
        for x in x0..x1 {
            if inside(x as f64, y as f64) {
                img.put_pixel(x, y, Rgb(c));
            }
        }
    }
}

fn rect(img: &mut RgbImage, c: [u8; 3], x: f64, y: f64, w: f64, h: f64) {
    fill(img, c, [x, y, x + w, y + h], |px, py| {
        px >= x && px < x + w && py >= y && py < y + h
    });
}

fn disc(img: &mut RgbImage, c: [u8; 3], cx: f64, cy: f64, r: f64) {
    fill(img, c, [cx - r, cy - r, cx + r, cy + r], |px, py| {
        (px - cx).powi(2) + (py - cy).powi(2) < r * r
    });
}

fn triangle(img: &mut RgbImage, c: [u8; 3], p: [[f64; 2]; 3]) {
    let edge = |a: [f64; 2], b: [f64; 2], x: f64, y: f64| {
        (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
    };
    let xs = p.map(|q| q[0]);
    let ys = p.map(|q| q[1]);
    let bbox = [
        xs.iter().cloned().fold(f64::INFINITY, f64::min),
        ys.iter().cloned().fold(f64::INFINITY, f64::min),
        xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    ];
    fill(img, c, bbox, |x, y| {
        let e = [
            edge(p[0], p[1], x, y),
            edge(p[1], p[2], x, y),
            edge(p[2], p[0], x, y),
        ];
        e.iter().all(|&v| v >= 0.0) || e.iter().all(|&v| v <= 0.0)
    });
}

/// A 5 × 7 block font of the letters the poster's title uses.
fn glyph(ch: char) -> [&'static str; 7] {
    match ch {
        'S' => [
            ".####", "#....", "#....", ".###.", "....#", "....#", "####.",
        ],
        'E' => [
            "#####", "#....", "#....", "####.", "#....", "#....", "#####",
        ],
        'R' => [
            "####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#",
        ],
        'V' => [
            "#...#", "#...#", "#...#", "#...#", ".#.#.", ".#.#.", "..#..",
        ],
        'O' => [
            ".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###.",
        ],
        'C' => [
            ".####", "#....", "#....", "#....", "#....", "#....", ".####",
        ],
        'L' => [
            "#....", "#....", "#....", "#....", "#....", "#....", "#####",
        ],
        _ => [
            ".....", ".....", ".....", ".....", ".....", ".....", ".....",
        ],
    }
}

/// The poster: a colour-field composition, a title and text lines.
fn poster() -> RgbImage {
    let mut rng = ChaCha8Rng::seed_from_u64(62);
    let mut img = RgbImage::from_fn(WIDTH, HEIGHT, |_, y| {
        let v = (225.0 - 40.0 * y as f64 / HEIGHT as f64) as u8;
        Rgb([v, v - 10, v - 25])
    });
    let palette: [[u8; 3]; 7] = [
        [200, 40, 30],
        [30, 60, 150],
        [240, 200, 40],
        [20, 20, 25],
        [60, 140, 80],
        [250, 250, 245],
        [120, 70, 150],
    ];
    // Colour fields: rectangles of the palette on a coarse grid, some split.
    for _ in 0..26 {
        let w = rng.random_range(40.0..200.0);
        let h = rng.random_range(30.0..170.0);
        let x = rng.random_range(0.0..WIDTH as f64 - w);
        let y = rng.random_range(150.0..HEIGHT as f64 - h);
        let c = palette[rng.random_range(0..palette.len())];
        rect(&mut img, c, x.round(), y.round(), w.round(), h.round());
        // A frame of another colour inside some of them.
        if rng.random_bool(0.4) {
            let c2 = palette[rng.random_range(0..palette.len())];
            let m = rng.random_range(6.0..16.0f64);
            rect(
                &mut img,
                c2,
                (x + m).round(),
                (y + m).round(),
                (w - 2.0 * m).max(4.0).round(),
                (h - 2.0 * m).max(4.0).round(),
            );
        }
    }
    for _ in 0..10 {
        let r = rng.random_range(12.0..60.0);
        let c = palette[rng.random_range(0..palette.len())];
        disc(
            &mut img,
            c,
            rng.random_range(r..WIDTH as f64 - r),
            rng.random_range(150.0 + r..HEIGHT as f64 - r),
            r,
        );
    }
    for _ in 0..8 {
        let c = palette[rng.random_range(0..palette.len())];
        let x = rng.random_range(40.0..WIDTH as f64 - 40.0);
        let y = rng.random_range(190.0..HEIGHT as f64 - 40.0);
        let s = rng.random_range(20.0..60.0);
        triangle(
            &mut img,
            c,
            [[x, y - s], [x + s, y + s * 0.7], [x - s * 0.8, y + s * 0.6]],
        );
    }
    // The title in block letters.
    let title = "SERVO CELL";
    let cell = 8.0;
    let mut x = 40.0;
    for ch in title.chars() {
        for (row, line) in glyph(ch).iter().enumerate() {
            for (col, b) in line.chars().enumerate() {
                if b == '#' {
                    rect(
                        &mut img,
                        [25, 25, 35],
                        x + col as f64 * cell,
                        30.0 + row as f64 * cell,
                        cell,
                        cell,
                    );
                }
            }
        }
        x += 6.0 * cell;
    }
    // Lines of "words" under the title and in a white text box.
    let words =
        |img: &mut RgbImage, x0: f64, x1: f64, y0: f64, lines: usize, rng: &mut ChaCha8Rng| {
            for l in 0..lines {
                let y = y0 + l as f64 * 14.0;
                let mut x = x0;
                while x < x1 - 20.0 {
                    let w = rng.random_range(10.0..46.0f64).min(x1 - x);
                    rect(img, [40, 40, 50], x.round(), y, w.round(), 7.0);
                    x += w + rng.random_range(6.0..10.0);
                }
            }
        };
    words(&mut img, 40.0, 560.0, 118.0, 2, &mut rng);
    rect(&mut img, [250, 250, 245], 560.0, 20.0, 220.0, 120.0);
    words(&mut img, 572.0, 770.0, 32.0, 7, &mut rng);
    img
}

/// Value noise on a lattice of `cell` pixels, bilinear with a smoothstep (seeded table).
struct ValueNoise {
    table: Vec<f64>,
    n: usize,
}

impl ValueNoise {
    fn new(rng: &mut ChaCha8Rng) -> Self {
        let n = 256;
        ValueNoise {
            table: (0..n * n).map(|_| rng.random_range(-1.0..1.0)).collect(),
            n,
        }
    }

    fn at(&self, x: f64, y: f64) -> f64 {
        let (xi, yi) = (x.floor(), y.floor());
        let (fx, fy) = (x - xi, y - yi);
        let s = |t: f64| t * t * (3.0 - 2.0 * t);
        let g = |i: i64, j: i64| {
            let n = self.n as i64;
            self.table[(i.rem_euclid(n) * n + j.rem_euclid(n)) as usize]
        };
        let (i, j) = (xi as i64, yi as i64);
        let a = g(i, j) + s(fx) * (g(i + 1, j) - g(i, j));
        let b = g(i, j + 1) + s(fx) * (g(i + 1, j + 1) - g(i, j + 1));
        a + s(fy) * (b - a)
    }

    /// Fractal sum of `octaves` octaves from a lattice of `cell` pixels.
    fn fbm(&self, x: f64, y: f64, cell: f64, octaves: u32) -> f64 {
        let (mut sum, mut amp, mut f) = (0.0, 0.5, 1.0 / cell);
        for o in 0..octaves {
            sum += amp * self.at(x * f + 17.0 * o as f64, y * f + 31.0 * o as f64);
            amp *= 0.5;
            f *= 2.0;
        }
        sum
    }
}

/// The cobblestones: jittered-grid Voronoi cells, mortar where the two nearest
/// centres are about equally near, each stone its own tone, shading and grain.
fn cobbles() -> RgbImage {
    let mut rng = ChaCha8Rng::seed_from_u64(623);
    let noise = ValueNoise::new(&mut rng);
    let pitch = 46.0;
    let (gw, gh) = (
        (WIDTH as f64 / pitch) as i64 + 2,
        (HEIGHT as f64 / pitch) as i64 + 2,
    );
    let mut centres = Vec::new();
    let mut tones = Vec::new();
    for j in -1..gh {
        for i in -1..gw {
            let x = (i as f64 + rng.random_range(0.15..0.85)) * pitch;
            let y = (j as f64 + rng.random_range(0.15..0.85)) * pitch;
            centres.push([x, y]);
            let base = rng.random_range(0.35..0.9);
            let warm = rng.random_range(-0.08..0.08);
            tones.push([base + warm, base, base - warm]);
        }
    }
    RgbImage::from_fn(WIDTH, HEIGHT, |x, y| {
        let (xf, yf) = (x as f64, y as f64);
        let (mut d1, mut d2, mut k1) = (f64::INFINITY, f64::INFINITY, 0);
        for (k, c) in centres.iter().enumerate() {
            let d = ((xf - c[0]).powi(2) + (yf - c[1]).powi(2)).sqrt();
            if d < d1 {
                d2 = d1;
                d1 = d;
                k1 = k;
            } else if d < d2 {
                d2 = d;
            }
        }
        // The joint: half the difference of the two nearest distances, a few pixels
        // wide, its width varied by the noise.
        let joint = 0.5 * (d2 - d1);
        let width = 3.0 + 2.0 * noise.fbm(xf, yf, 40.0, 2);
        let stone = ((joint - width) / 2.0).clamp(0.0, 1.0);
        // Each stone domed: lighter towards its centre, lit from the top left.
        let c = centres[k1];
        let dome = 1.0 - 0.35 * (d1 / pitch).min(1.0) - 0.15 * ((xf - c[0]) + (yf - c[1])) / pitch;
        let grain = 1.0 + 0.35 * noise.fbm(xf, yf, 9.0, 4);
        let mortar = 0.18 + 0.1 * noise.fbm(xf + 500.0, yf, 6.0, 3);
        let t = tones[k1];
        let px = |ch: usize| {
            let v = stone * t[ch] * dome * grain + (1.0 - stone) * mortar;
            (v.clamp(0.0, 1.0) * 255.0).round() as u8
        };
        Rgb([px(0), px(1), px(2)])
    })
}
