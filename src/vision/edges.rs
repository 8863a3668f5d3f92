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
use super::ellipse::Ellipse;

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
