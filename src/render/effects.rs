//! Optional, seeded image effects applied after readback: plumb-bob lens distortion
//! ((2.28)–(2.29)) by rendering an ideal pinhole image with a margin and remapping it,
//! and Gaussian pixel noise.
//!
//! Distortion: each output pixel `p_d` is the image of the normalized point
//! `m = δ⁻¹(K⁻¹ p_d)` (§2.4.4.1), which the ideal camera `K` puts at `K m`; the output
//! takes the bilinear sample of the ideal image there. Straight lines therefore bend as
//! through the real lens, and a point `P` lands where [`Camera::project`] (which applies
//! δ) puts it. The map is computed once per camera.

use image::{GrayImage, RgbImage};
use nalgebra::Vector2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::geometry::{Camera, Intrinsics};

/// The remap of the ideal image into the distorted one.
#[derive(Debug, Clone)]
pub struct DistortionRemap {
    /// The pinhole camera the ideal image is rendered with (principal point shifted by
    /// the margin, image enlarged by it on every side).
    pub ideal: Camera,
    /// For each output pixel (row-major) its position in the ideal image; NaN when the
    /// distortion cannot be inverted there (the background is used).
    map: Vec<[f32; 2]>,
    width: u32,
    height: u32,
}

impl DistortionRemap {
    /// `None` when the camera has no distortion.
    pub fn new(camera: &Camera) -> Option<Self> {
        camera.distortion.as_ref()?;
        let k = camera.intrinsics;
        let (w, h) = (camera.width, camera.height);
        let mut ideal_px = Vec::with_capacity(w as usize * h as usize);
        let (mut lo, mut hi) = (Vector2::repeat(0.0f64), Vector2::repeat(0.0f64));
        for v in 0..h {
            for u in 0..w {
                let p = match camera.pixel_to_normalized(Vector2::new(u as f64, v as f64)) {
                    Ok(m) => Some(k.normalized_to_pixel(m)),
                    Err(_) => None,
                };
                if let Some(p) = p {
                    lo = lo.inf(&p);
                    hi = hi.sup(&p);
                }
                ideal_px.push(p);
            }
        }
        // Margin needed on each side so that every sample falls inside, capped.
        let cap_x = w as f64;
        let cap_y = h as f64;
        let mx = (-lo.x)
            .max(hi.x - (w as f64 - 1.0))
            .clamp(0.0, cap_x)
            .ceil() as u32
            + 2;
        let my = (-lo.y)
            .max(hi.y - (h as f64 - 1.0))
            .clamp(0.0, cap_y)
            .ceil() as u32
            + 2;
        let ideal = Camera {
            intrinsics: Intrinsics {
                cx: k.cx + mx as f64,
                cy: k.cy + my as f64,
                ..k
            },
            width: w + 2 * mx,
            height: h + 2 * my,
            distortion: None,
        };
        let map = ideal_px
            .into_iter()
            .map(|p| match p {
                Some(p) => [(p.x + mx as f64) as f32, (p.y + my as f64) as f32],
                None => [f32::NAN, f32::NAN],
            })
            .collect();
        Some(DistortionRemap {
            ideal,
            map,
            width: w,
            height: h,
        })
    }

    /// Resample `src` (rendered with [`Self::ideal`]) into `dst` (the camera's size).
    pub fn apply(&self, src: &RgbImage, background: [u8; 3], dst: &mut RgbImage) {
        debug_assert_eq!(dst.dimensions(), (self.width, self.height));
        let (sw, sh) = (src.width() as i64, src.height() as i64);
        let s: &[u8] = src;
        let d: &mut [u8] = dst;
        for (i, out) in d.chunks_exact_mut(3).enumerate() {
            let [x, y] = self.map[i];
            if !(x.is_finite() && y.is_finite()) {
                out.copy_from_slice(&background);
                continue;
            }
            let (x0, y0) = (x.floor() as i64, y.floor() as i64);
            if x0 < 0 || y0 < 0 || x0 + 1 >= sw || y0 + 1 >= sh {
                out.copy_from_slice(&background);
                continue;
            }
            let (fx, fy) = (x - x0 as f32, y - y0 as f32);
            let at = |xx: i64, yy: i64, c: usize| s[((yy * sw + xx) * 3) as usize + c] as f32;
            for (c, o) in out.iter_mut().enumerate() {
                let top = at(x0, y0, c) * (1.0 - fx) + at(x0 + 1, y0, c) * fx;
                let bot = at(x0, y0 + 1, c) * (1.0 - fx) + at(x0 + 1, y0 + 1, c) * fx;
                *o = (top * (1.0 - fy) + bot * fy).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}

/// Zero-mean Gaussian noise on every pixel value (8-bit levels), seeded.
#[derive(Debug, Clone)]
pub struct PixelNoise {
    normal: Normal<f32>,
    rng: ChaCha8Rng,
}

impl PixelNoise {
    /// `None` when `sigma_levels` is 0.
    pub fn new(sigma_levels: f64, seed: u64) -> Option<Self> {
        if sigma_levels <= 0.0 {
            return None;
        }
        Some(PixelNoise {
            normal: Normal::new(0.0, sigma_levels as f32).ok()?,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    fn apply(&mut self, data: &mut [u8]) {
        for v in data {
            let n = self.normal.sample(&mut self.rng);
            *v = (*v as f32 + n).round().clamp(0.0, 255.0) as u8;
        }
    }

    pub fn apply_grey(&mut self, img: &mut GrayImage) {
        self.apply(img);
    }

    pub fn apply_rgb(&mut self, img: &mut RgbImage) {
        self.apply(img);
    }
}

pub use crate::vision::colour::{luma, luminance};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::PlumbBob;

    #[test]
    fn remap_sends_each_pixel_to_its_undistorted_position() {
        let cam = Camera {
            intrinsics: Intrinsics::THESIS_6_1,
            width: 640,
            height: 480,
            distortion: Some(PlumbBob {
                c1: -0.25,
                c2: 0.08,
                c3: 0.0,
                p1: 0.001,
                p2: -0.0005,
            }),
        };
        let r = DistortionRemap::new(&cam).unwrap();
        // A pixel of the distorted image maps to K m with m = δ⁻¹(K⁻¹ p): re-distorting
        // that point must give the pixel back.
        for (u, v) in [(0u32, 0u32), (639, 479), (320, 240), (100, 400)] {
            let [x, y] = r.map[(v * 640 + u) as usize];
            let m = r
                .ideal
                .intrinsics
                .pixel_to_normalized(Vector2::new(x as f64, y as f64));
            let p = cam.normalized_to_pixel(m);
            assert!((p - Vector2::new(u as f64, v as f64)).norm() < 1e-3, "{p}");
            assert!(x >= 0.0 && y >= 0.0);
            assert!((x as u32) < r.ideal.width && (y as u32) < r.ideal.height);
        }
    }

    #[test]
    fn noise_is_seeded() {
        let mut a = GrayImage::from_pixel(8, 8, image::Luma([128]));
        let mut b = a.clone();
        PixelNoise::new(3.0, 7).unwrap().apply_grey(&mut a);
        PixelNoise::new(3.0, 7).unwrap().apply_grey(&mut b);
        assert_eq!(a, b);
        assert!(a.pixels().any(|p| p.0[0] != 128));
        assert!(PixelNoise::new(0.0, 7).is_none());
    }
}
