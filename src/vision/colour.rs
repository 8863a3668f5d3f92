//! Colour markers: the correspondence marker of a rendered (colour) camera is a dot
//! painted in a chromatic colour of the same luminance as the other dots
//! (`render::scene::MARKER_COLOUR`), so that every dot thresholds and weighs alike in
//! the grey image, while the colour tells the marker apart.
//!
//! Unlike a ring's hole, which needs a few pixels across the dot, colour survives any
//! foreshortening: on the grazing goal view of thesis §6.1.1 Simulation II the dots are
//! less than one pixel thick, and their anti-aliased pixels still carry the marker's
//! hue. Under Lambertian shading by a white light both the dot and the neutral board
//! are scaled per pixel by the same factor, so the chroma test does not depend on the
//! pose either.
//!
//! **The test.** A pixel covering a fraction `α` of a dot of colour `D` on a neutral
//! board `B` has the value `α D + (1 − α) B` (times the shading), whose red − green
//! excess `e = α (D_r − D_g)` vanishes on the board. Over the dot's neighbourhood, with
//! `α` estimated from the grey image as in the centroid (`(light − I)/(light − dark)`
//! clamped to `[0, 1]`), `Σ e / Σ α` is the dot's own red − green excess in grey levels,
//! independent of its size and of how much of each pixel it covers.

use image::{GrayImage, RgbImage};

use super::dots::Dot;
use super::threshold::Levels;

/// The default least red − green excess (grey levels) of a colour marker: the default
/// marker under the default lighting has about 45.
pub const MIN_MARKER_EXCESS: f64 = 12.0;

/// The red − green excess (8-bit levels, shading included) of `dot`: about 0 for a grey
/// dot, `≈ 255 · shade · (D_r − D_g)` for a coloured one. `pad` pixels around the
/// dot's bounding box are included (its anti-aliased rim).
pub fn red_excess(rgb: &RgbImage, grey: &GrayImage, levels: &Levels, dot: &Dot, pad: u32) -> f64 {
    let (w, h) = grey.dimensions();
    let (x0, y0, x1, y1) = dot.bbox;
    let (x0, y0) = (x0.saturating_sub(pad), y0.saturating_sub(pad));
    let (x1, y1) = ((x1 + pad).min(w), (y1 + pad).min(h));
    let light = levels.light as f64;
    let span = (light - levels.dark as f64).max(1.0);
    let (mut sum_e, mut sum_a) = (0.0, 0.0);
    for y in y0..y1 {
        for x in x0..x1 {
            let a = ((light - grey.get_pixel(x, y).0[0] as f64) / span).clamp(0.0, 1.0);
            if a > 0.0 {
                let p = rgb.get_pixel(x, y).0;
                sum_e += p[0] as f64 - p[1] as f64;
                sum_a += a;
            }
        }
    }
    if sum_a > 0.0 {
        sum_e / sum_a
    } else {
        0.0
    }
}

/// Mark as markers the dots whose red − green excess exceeds `min_excess` levels (and
/// only those: ring markers of the grey rule are cleared, a colour image uses the colour
/// rule alone).
pub fn mark_colour_markers(
    rgb: &RgbImage,
    grey: &GrayImage,
    levels: &Levels,
    dots: &mut [Dot],
    min_excess: f64,
    pad: u32,
) {
    for d in dots.iter_mut() {
        d.marker = red_excess(rgb, grey, levels, d, pad) > min_excess;
    }
}

/// Whether an RGB image carries colour at all (some pixel's channels differ by more than
/// `tolerance` levels): grey PNGs saved as RGB use the ring rule.
pub fn has_colour(rgb: &RgbImage, tolerance: u8) -> bool {
    rgb.pixels().any(|p| {
        let [r, g, b] = p.0;
        r.abs_diff(g) > tolerance || g.abs_diff(b) > tolerance || r.abs_diff(b) > tolerance
    })
}

/// Linear luminance (Rec. 709 weights) of an RGB image into `out` (reused buffer).
pub fn luminance(rgb: &RgbImage, out: &mut GrayImage) {
    let d: &mut [u8] = out;
    for (g, p) in d.iter_mut().zip(rgb.as_raw().chunks_exact(3)) {
        *g = luma(p[0], p[1], p[2]);
    }
}

/// Rec. 709 luminance of one linear 8-bit pixel, in integer weights summing to 256.
#[inline]
pub fn luma(r: u8, g: u8, b: u8) -> u8 {
    ((54 * r as u32 + 183 * g as u32 + 19 * b as u32 + 128) >> 8) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::{DotDetector, DotSettings, Window};

    /// A board with a grey dot and a red dot of the same luminance, both sub-pixel thin
    /// (0.6 px): the excess separates them.
    #[test]
    fn thin_red_dot_is_told_from_a_grey_one() {
        let (w, h) = (80u32, 40u32);
        let board = [230u8; 3];
        let mut rgb = RgbImage::from_pixel(w, h, image::Rgb(board));
        // Dots as 12 px × 0.6 px horizontal strips: rows 20 (α = 0.6).
        let grey_dot = [13.0, 13.0, 13.0];
        let red_dot = [54.0, 0.0, 18.0];
        for (x0, colour) in [(10u32, grey_dot), (50u32, red_dot)] {
            for x in x0..x0 + 12 {
                let a = 0.6;
                let px = [0, 1, 2].map(|c| (a * colour[c] + (1.0 - a) * board[c] as f64) as u8);
                rgb.put_pixel(x, 20, image::Rgb(px));
            }
        }
        let mut grey = GrayImage::new(w, h);
        crate::render::effects::luminance(&rgb, &mut grey);
        let mut det = DotDetector::new(DotSettings {
            min_area_px: 3.0,
            max_aspect: 100.0,
            min_fill: 0.0,
            max_fill: 100.0,
            ..Default::default()
        });
        let mut dots = Vec::new();
        let levels = det.detect(&grey, &Window::full(&grey), &mut dots).unwrap();
        assert_eq!(dots.len(), 2, "{dots:?}");
        let e: Vec<f64> = dots
            .iter()
            .map(|d| red_excess(&rgb, &grey, &levels, d, 2))
            .collect();
        assert!(e[0].abs() < 3.0, "grey dot excess {}", e[0]);
        assert!(e[1] > 30.0, "red dot excess {}", e[1]);
        mark_colour_markers(&rgb, &grey, &levels, &mut dots, 12.0, 2);
        assert_eq!(
            dots.iter().map(|d| d.marker).collect::<Vec<_>>(),
            [false, true]
        );
        assert!(has_colour(&rgb, 2));
        assert!(!has_colour(
            &RgbImage::from_pixel(4, 4, image::Rgb([9; 3])),
            2
        ));
    }
}
