//! Corner features of natural targets (thesis §4.1.1: "a corner detector such as
//! Harris"; §6.2.3): the Shi–Tomasi response — the smaller eigenvalue of the gradient's
//! structure tensor over a window — its local maxima above a fraction of the strongest,
//! taken strongest first at least a minimum distance apart (so that they spread over the
//! target), each refined to sub-pixel accuracy by Förstner's estimate: the point `q`
//! that the lines through the window's pixels `p` along their edges (normal the
//! gradient `g`) meet best, `(Σ w g gᵀ) q = Σ w g gᵀ p`, iterated on a window that
//! follows `q`.

use image::GrayImage;
use nalgebra::{Matrix2, Vector2};

/// How corners are extracted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CornerSettings {
    /// The most corners returned (the strongest).
    pub max_corners: usize,
    /// A corner's response must reach this fraction of the strongest response.
    pub quality: f64,
    /// Two corners are at least this far apart (px).
    pub min_distance_px: f64,
    /// Half size of the structure tensor's window (px): a `2 h + 1` square.
    pub block_half: u32,
    /// Corners this close to the image border (px) are not taken.
    pub border_px: u32,
    /// Half size of the sub-pixel refinement's window (px).
    pub refine_half: i32,
}

impl Default for CornerSettings {
    fn default() -> Self {
        CornerSettings {
            max_corners: 50,
            quality: 0.01,
            min_distance_px: 10.0,
            block_half: 2,
            border_px: 8,
            refine_half: 5,
        }
    }
}

/// One corner: its sub-pixel position (pixel centres at integers) and its Shi–Tomasi
/// response (grey levels² per pixel of the window).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    pub position: Vector2<f64>,
    pub response: f64,
}

/// The image's gradients by Scharr's 3 × 3 kernels, the most isotropic of that size
/// (levels per pixel; 0 on the border).
pub(crate) struct Gradients {
    pub width: usize,
    pub height: usize,
    pub gx: Vec<f32>,
    pub gy: Vec<f32>,
}

impl Gradients {
    pub fn of(image: &GrayImage) -> Gradients {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let px = image.as_raw();
        let mut gx = vec![0.0f32; w * h];
        let mut gy = vec![0.0f32; w * h];
        for y in 1..h.saturating_sub(1) {
            for x in 1..w - 1 {
                let i = y * w + x;
                let v = |j: usize| px[j] as f32;
                gx[i] = (3.0 * (v(i - w + 1) - v(i - w - 1))
                    + 10.0 * (v(i + 1) - v(i - 1))
                    + 3.0 * (v(i + w + 1) - v(i + w - 1)))
                    / 32.0;
                gy[i] = (3.0 * (v(i + w - 1) - v(i - w - 1))
                    + 10.0 * (v(i + w) - v(i - w))
                    + 3.0 * (v(i + w + 1) - v(i - w + 1)))
                    / 32.0;
            }
        }
        Gradients {
            width: w,
            height: h,
            gx,
            gy,
        }
    }
}

/// The Shi–Tomasi response of every pixel (row-major): the smaller eigenvalue of the
/// structure tensor summed over the `(2 h + 1)²` window, divided by its area.
pub fn shi_tomasi_response(image: &GrayImage, block_half: u32) -> Vec<f64> {
    let g = Gradients::of(image);
    let (w, h) = (g.width, g.height);
    // Integral images of gx², gx gy, gy² (one extra row and column of zeros).
    let stride = w + 1;
    let mut sums = [
        vec![0.0f64; stride * (h + 1)],
        vec![0.0f64; stride * (h + 1)],
        vec![0.0f64; stride * (h + 1)],
    ];
    for y in 0..h {
        let mut row = [0.0f64; 3];
        for x in 0..w {
            let (a, b) = (g.gx[y * w + x] as f64, g.gy[y * w + x] as f64);
            row[0] += a * a;
            row[1] += a * b;
            row[2] += b * b;
            for k in 0..3 {
                sums[k][(y + 1) * stride + x + 1] = sums[k][y * stride + x + 1] + row[k];
            }
        }
    }
    let r = block_half as usize;
    let area = ((2 * r + 1) * (2 * r + 1)) as f64;
    let mut out = vec![0.0; w * h];
    for y in r..h.saturating_sub(r) {
        for x in r..w.saturating_sub(r) {
            let (x0, y0, x1, y1) = (x - r, y - r, x + r + 1, y + r + 1);
            let s = |k: usize| {
                let t = &sums[k];
                t[y1 * stride + x1] - t[y0 * stride + x1] - t[y1 * stride + x0]
                    + t[y0 * stride + x0]
            };
            let (a, b, c) = (s(0) / area, s(1) / area, s(2) / area);
            out[y * w + x] = 0.5 * (a + c) - (0.25 * (a - c) * (a - c) + b * b).sqrt();
        }
    }
    out
}

/// The corners of `image` (strongest first), sub-pixel refined.
pub fn detect_corners(image: &GrayImage, settings: &CornerSettings) -> Vec<Corner> {
    let response = shi_tomasi_response(image, settings.block_half);
    let (w, h) = (image.width() as usize, image.height() as usize);
    let best = response.iter().cloned().fold(0.0, f64::max);
    if best <= 0.0 {
        return Vec::new();
    }
    let floor = settings.quality * best;
    let b = (settings.border_px as usize).max(settings.block_half as usize + 1);
    // Local maxima of the 3 × 3 neighbourhood above the floor.
    let mut candidates = Vec::new();
    for y in b..h.saturating_sub(b) {
        for x in b..w.saturating_sub(b) {
            let v = response[y * w + x];
            if v < floor {
                continue;
            }
            let is_max = (-1i64..=1).all(|dy| {
                (-1i64..=1).all(|dx| {
                    let j = ((y as i64 + dy) as usize) * w + (x as i64 + dx) as usize;
                    // Ties broken by position, so a plateau keeps one maximum.
                    (dx == 0 && dy == 0)
                        || response[j] < v
                        || (response[j] == v && (dy, dx) > (0, 0))
                })
            });
            if is_max {
                candidates.push((v, x, y));
            }
        }
    }
    candidates.sort_by(|a, b| b.0.total_cmp(&a.0).then((a.2, a.1).cmp(&(b.2, b.1))));
    let gradients = Gradients::of(image);
    let min_d2 = settings.min_distance_px * settings.min_distance_px;
    let mut corners: Vec<Corner> = Vec::new();
    for (v, x, y) in candidates {
        if corners.len() >= settings.max_corners {
            break;
        }
        let p = Vector2::new(x as f64, y as f64);
        if corners
            .iter()
            .any(|c| (c.position - p).norm_squared() < min_d2)
        {
            continue;
        }
        let q = refine_corner(&gradients, p, settings.refine_half);
        corners.push(Corner {
            position: q,
            response: v,
        });
    }
    corners
}

/// The half size (px) of the square about the estimate left out of the refinement.
const ZERO_ZONE_PX: f64 = 2.0;

/// Förstner's sub-pixel corner from `start`: `q = (Σ w g gᵀ)⁻¹ Σ w g gᵀ p` over the
/// pixels `p` of a `2 half + 1` window about `q`, iterated until `q` moves less than
/// 0.005 px (at most 20 times); `start` when the system is singular or `q` leaves the
/// window. The weights are `w = 1 / |g|`: each edge pixel's line weighted by its
/// gradient's magnitude, not its square, which places an anti-aliased step edge where
/// its coverage puts it; the pixels within 2 px of `q`, where the gradient
/// turns round the vertex and its lines miss it, are left out (OpenCV's "zero zone").
pub(crate) fn refine_corner(g: &Gradients, start: Vector2<f64>, half: i32) -> Vector2<f64> {
    let mut q = start;
    for _ in 0..20 {
        let (cx, cy) = (q.x.round() as i64, q.y.round() as i64);
        let mut a = Matrix2::zeros();
        let mut rhs = Vector2::zeros();
        for dy in -half..=half {
            for dx in -half..=half {
                let (x, y) = (cx + dx as i64, cy + dy as i64);
                if x < 1 || y < 1 || x >= g.width as i64 - 1 || y >= g.height as i64 - 1 {
                    continue;
                }
                let i = y as usize * g.width + x as usize;
                let gv = Vector2::new(g.gx[i] as f64, g.gy[i] as f64);
                let p = Vector2::new(x as f64, y as f64);
                let norm = gv.norm();
                if norm == 0.0 || (p - q).amax() <= ZERO_ZONE_PX {
                    continue;
                }
                let ggt = gv * gv.transpose() / norm;
                a += ggt;
                rhs += ggt * p;
            }
        }
        let Some(next) = a.try_inverse().map(|inv| inv * rhs) else {
            return start;
        };
        if !(next - start).iter().all(|v| v.abs() <= half as f64) {
            return start;
        }
        let moved = (next - q).norm();
        q = next;
        if moved < 0.005 {
            break;
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Squares of side `s` turned by `angle` about their centres, dark on light, each
    /// pixel's value its area coverage sampled 16 × 16; returns the image and the
    /// squares' vertices.
    fn squares(angle: f64) -> (GrayImage, Vec<Vector2<f64>>) {
        let centres = [
            [120.3, 110.7],
            [300.6, 140.2],
            [480.1, 120.9],
            [200.8, 330.4],
            [420.5, 350.6],
        ];
        let s = 60.0;
        let (c, sn) = (angle.cos(), angle.sin());
        let inside = |x: f64, y: f64| {
            centres.iter().any(|k| {
                let (dx, dy) = (x - k[0], y - k[1]);
                let (u, v) = (c * dx + sn * dy, -sn * dx + c * dy);
                u.abs() < 0.5 * s && v.abs() < 0.5 * s
            })
        };
        let n = 16;
        let image = GrayImage::from_fn(640, 480, |x, y| {
            let mut cover = 0;
            for j in 0..n {
                for i in 0..n {
                    let px = x as f64 - 0.5 + (i as f64 + 0.5) / n as f64;
                    let py = y as f64 - 0.5 + (j as f64 + 0.5) / n as f64;
                    cover += inside(px, py) as u32;
                }
            }
            let f = cover as f64 / (n * n) as f64;
            image::Luma([(220.0 - 180.0 * f).round() as u8])
        });
        let mut vertices = Vec::new();
        for k in centres {
            for (u, v) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let (u, v) = (0.5 * s * u, 0.5 * s * v);
                vertices.push(Vector2::new(k[0] + c * u - sn * v, k[1] + sn * u + c * v));
            }
        }
        (image, vertices)
    }

    #[test]
    fn the_corners_of_turned_squares_are_found_to_a_tenth_of_a_pixel() {
        for angle in [0.0f64, 0.35, 0.8] {
            let (image, vertices) = squares(angle);
            let corners = detect_corners(&image, &CornerSettings::default());
            let mut worst = 0.0f64;
            for v in &vertices {
                let d = corners
                    .iter()
                    .map(|c| (c.position - v).norm())
                    .fold(f64::INFINITY, f64::min);
                worst = worst.max(d);
            }
            eprintln!("angle {angle}: worst corner {worst:.3} px off");
            assert!(worst < 0.1, "angle {angle}: worst corner {worst:.3} px off");
            // Nothing but the squares' vertices.
            for c in &corners {
                let d = vertices
                    .iter()
                    .map(|v| (c.position - v).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(d < 0.5, "angle {angle}: a corner at {:?}", c.position);
            }
        }
    }

    #[test]
    fn corners_keep_their_distance_and_number() {
        let (image, _) = squares(0.35);
        let s = CornerSettings {
            max_corners: 7,
            min_distance_px: 70.0,
            ..CornerSettings::default()
        };
        let corners = detect_corners(&image, &s);
        assert_eq!(corners.len(), 7);
        for (i, a) in corners.iter().enumerate() {
            for b in &corners[i + 1..] {
                assert!((a.position - b.position).norm() >= 69.0);
            }
        }
        assert!(corners.windows(2).all(|w| w[0].response >= w[1].response));
    }

    #[test]
    fn a_flat_image_has_no_corners() {
        let image = GrayImage::from_pixel(64, 48, image::Luma([90]));
        assert!(detect_corners(&image, &CornerSettings::default()).is_empty());
    }
}
