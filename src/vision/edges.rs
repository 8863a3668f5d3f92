//! Sub-pixel rim points of a dot or a circle's image, from the image gradient.
//!
//! From an initial ellipse (the dot's moment ellipse, or the previous frame's fit), the
//! intensity profile is sampled (bilinear interpolation) along the ellipse normal at
//! `rays` evenly spaced parameters. The rim is where the directional derivative of the
//! profile peaks; its sub-pixel position is the centroid of the derivative within one
//! pixel on either side of the peak. For an ideal box-filtered step edge the first
//! moment of the derivative is exactly the edge position (the sum of the samples of a
//! box-filtered step is linear in the step's position), where a parabola through the
//! three samples around the peak is biased by up to ~0.1 px with the sub-pixel phase.

use image::GrayImage;
use nalgebra::Vector2;

use super::components::Polarity;
use crate::geometry::conic::{Conic, Ellipse};

/// Settings of [`rim_points`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RimSearch {
    /// Number of normals searched around the ellipse.
    pub rays: usize,
    /// Half-length of each search segment (pixels); capped at 0.8 × the minor semi-axis.
    pub half_length_px: f64,
    /// Sampling step along the normal (pixels).
    pub step_px: f64,
    pub polarity: Polarity,
}

impl Default for RimSearch {
    fn default() -> Self {
        Self {
            rays: 64,
            half_length_px: 3.0,
            step_px: 0.25,
            polarity: Polarity::DarkOnLight,
        }
    }
}

/// Bilinear interpolation of `image` at `p` (pixel centres at integers); `None` when
/// `p` is not between four pixel centres of the image.
#[inline]
pub fn bilinear(image: &GrayImage, p: Vector2<f64>) -> Option<f64> {
    let (x0, y0) = (p.x.floor(), p.y.floor());
    if x0 < 0.0 || y0 < 0.0 || x0 + 1.0 >= image.width() as f64 || y0 + 1.0 >= image.height() as f64
    {
        return None;
    }
    let (fx, fy) = (p.x - x0, p.y - y0);
    let (x, y) = (x0 as usize, y0 as usize);
    let w = image.width() as usize;
    let raw = image.as_raw();
    let at = |xx: usize, yy: usize| raw[yy * w + xx] as f64;
    let top = at(x, y) * (1.0 - fx) + at(x + 1, y) * fx;
    let bottom = at(x, y + 1) * (1.0 - fx) + at(x + 1, y + 1) * fx;
    Some(top * (1.0 - fy) + bottom * fy)
}

/// Append to `out` one sub-pixel rim point per normal of `guess` along which a rim is
/// found (normals that leave the image or see no edge of the expected polarity are
/// skipped). Returns the number of points appended.
pub fn rim_points(
    image: &GrayImage,
    guess: &Ellipse,
    search: &RimSearch,
    out: &mut Vec<Vector2<f64>>,
) -> usize {
    let half = search
        .half_length_px
        .min(0.8 * guess.semi_minor)
        .max(search.step_px * 2.0);
    let n = (2.0 * half / search.step_px).round() as usize + 1;
    let sign = match search.polarity {
        Polarity::DarkOnLight => 1.0,
        Polarity::LightOnDark => -1.0,
    };
    let mut profile = [0.0f64; 257];
    let n = n.min(profile.len());
    let before = out.len();
    'rays: for k in 0..search.rays {
        let t = k as f64 * std::f64::consts::TAU / search.rays as f64;
        let p0 = guess.point(t);
        let nrm = guess.normal(t);
        for (i, v) in profile.iter_mut().enumerate().take(n) {
            let s = -half + i as f64 * search.step_px;
            match bilinear(image, p0 + nrm * s) {
                Some(x) => *v = x,
                None => continue 'rays,
            }
        }
        if let Some((offset, _)) = edge_offset(&profile[..n], -half, search.step_px, sign) {
            out.push(p0 + nrm * offset);
        }
    }
    out.len() - before
}

/// The sub-pixel position of the strongest edge of `profile` (samples `step` apart, the
/// first at `start` along the normal), rising outwards for `sign = 1`, falling for
/// `sign = −1`: the centroid of the directional derivative within one pixel on either
/// side of its peak (see the module doc). Returns the position and the peak derivative
/// per sample; `None` when the profile never changes in that sense.
pub fn edge_offset(profile: &[f64], start: f64, step: f64, sign: f64) -> Option<(f64, f64)> {
    let n = profile.len();
    if n < 2 {
        return None;
    }
    let mut best = (0.0, 0usize);
    for i in 0..n - 1 {
        let d = sign * (profile[i + 1] - profile[i]);
        if d > best.0 {
            best = (d, i);
        }
    }
    if best.0 <= 0.0 {
        return None;
    }
    let reach = (1.0 / step).round() as usize;
    let lo = best.1.saturating_sub(reach);
    let hi = (best.1 + reach).min(n - 2);
    let (mut sw, mut ss) = (0.0, 0.0);
    for i in lo..=hi {
        let d = (sign * (profile[i + 1] - profile[i])).max(0.0);
        sw += d;
        ss += d * (start + (i as f64 + 0.5) * step);
    }
    (sw > 0.0).then(|| (ss / sw, best.0))
}

/// An edge's transition seen in the pixels themselves, without interpolation: an ideal
/// edge blurred over about a pixel has, across it, a level `c = (I − inner)/(outer −
/// inner)` that runs linearly through ½ at the edge, `c = ½ + k·d` for the signed
/// distance `d` from the edge (the renderer's analytic coverage is exactly that with
/// `k = 1`, the ramp one pixel wide; a camera's blur is close to it near the middle).
/// Each pixel on the ramp therefore says where the edge is, and those around a point
/// together say it to a few thousandths of a pixel, where the bilinear profile of
/// [`edge_offset`] carries a pattern error of up to ±0.1 px that follows the pixel grid
/// (rendered coaxial rims over 60 random views: mean distance from the analytic conics
/// 0.039 px with the profile, 0.003 px upper / 0.005 px lower on the ramp).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeRamp {
    /// Level inside the edge (towards −normal).
    pub inner: f64,
    /// Level outside.
    pub outer: f64,
}

/// Ramp pixels: those whose level is strictly between these shares of the step (the
/// ends of the ramp are where 8-bit quantization and the blur's tails weigh most).
const RAMP_LEVELS: (f64, f64) = (0.05, 0.95);

/// Farthest distance (px) from the guess of a pixel taken for the ramp.
const RAMP_REACH_PX: f64 = 0.75;

impl EdgeRamp {
    /// The two levels of the step along `guess` near `points`: the modes of the pixels
    /// from 0.6 to 2 px inside and outside it (a histogram smoothed over ±2 levels,
    /// refined by the mean within ±3 of its peak). Modes, not medians or a sample at a
    /// fixed distance, because the light side may be a ring a pixel or two wide (the
    /// lid behind a disc seen nearly edge-on), beyond which the samples see something
    /// else.
    pub fn from_modes(
        image: &GrayImage,
        guess: &Conic,
        points: impl Iterator<Item = Vector2<f64>>,
    ) -> Option<EdgeRamp> {
        let (mut inner, mut outer) = ([0u32; 256], [0u32; 256]);
        let (w, h) = (image.width() as i64, image.height() as i64);
        let raw = image.as_raw();
        for p in points {
            let (x0, y0) = ((p.x - 2.0).floor() as i64, (p.y - 2.0).floor() as i64);
            for y in y0.max(0)..(y0 + 5).min(h) {
                for x in x0.max(0)..(x0 + 5).min(w) {
                    let q = Vector2::new(x as f64, y as f64);
                    if (q - p).norm() > 2.0 {
                        continue;
                    }
                    let v = raw[(y * w + x) as usize] as usize;
                    match guess.signed_distance(q) {
                        d if (0.6..=2.0).contains(&d) => outer[v] += 1,
                        d if (-2.0..=-0.6).contains(&d) => inner[v] += 1,
                        _ => {}
                    }
                }
            }
        }
        let mode = |hist: &[u32; 256]| -> Option<f64> {
            let smooth = |v: usize| {
                (v.saturating_sub(2)..=(v + 2).min(255))
                    .map(|u| hist[u])
                    .sum::<u32>()
            };
            let peak = (0..256).max_by_key(|&v| (smooth(v), std::cmp::Reverse(v)))?;
            let (mut n, mut sum) = (0u64, 0u64);
            let lo = peak.saturating_sub(3);
            for (u, &h) in hist.iter().enumerate().skip(lo).take(peak + 4 - lo) {
                n += h as u64;
                sum += h as u64 * u as u64;
            }
            (n > 0).then(|| sum as f64 / n as f64)
        };
        Some(EdgeRamp {
            inner: mode(&inner)?,
            outer: mode(&outer)?,
        })
    }

    /// For each pixel centre within one pixel of `p` across the normal of `guess` and
    /// within [`RAMP_REACH_PX`] of `guess` on the ramp: its signed distance `s` from
    /// `guess` and its level `c`. Nothing when the inner side is not a clean plateau
    /// (a pixel from 0.9 to 1.6 px inside above a tenth of the step): paint thinner
    /// than two pixels, whose far edge's ramp reaches this one.
    pub fn samples(
        &self,
        image: &GrayImage,
        guess: &Conic,
        p: Vector2<f64>,
        normal: Vector2<f64>,
        mut each: impl FnMut(f64, f64),
    ) {
        let tangent = Vector2::new(-normal.y, normal.x);
        let span = self.outer - self.inner;
        if span.abs() < 1.0 {
            return;
        }
        let (w, h) = (image.width() as i64, image.height() as i64);
        let raw = image.as_raw();
        let (x0, y0) = ((p.x - 2.0).floor() as i64, (p.y - 2.0).floor() as i64);
        let mut ramp = [(0.0, 0.0); 25];
        let mut n = 0;
        for y in y0.max(0)..(y0 + 5).min(h) {
            for x in x0.max(0)..(x0 + 5).min(w) {
                let q = Vector2::new(x as f64, y as f64);
                if (q - p).dot(&tangent).abs() > 1.0 {
                    continue;
                }
                let s = guess.signed_distance(q);
                let c = (raw[(y * w + x) as usize] as f64 - self.inner) / span;
                if (-1.6..=-0.9).contains(&s) && c > 2.0 * RAMP_LEVELS.0 {
                    return;
                }
                // A pixel of this ramp is within half a pixel (and the guess's own
                // error) of the edge; farther, it belongs to another edge.
                if s.abs() <= RAMP_REACH_PX && c > RAMP_LEVELS.0 && c < RAMP_LEVELS.1 {
                    ramp[n] = (s, c);
                    n += 1;
                }
            }
        }
        for &(s, c) in &ramp[..n] {
            each(s, c);
        }
    }
}
