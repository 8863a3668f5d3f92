//! Detection over overlapping tiles, each with its own Otsu threshold: the dots of a
//! shaded solid, whose faces are lit differently (a face turned from the light can be
//! darker than the whole image's threshold, and its dots are then lost to it).
//!
//! The image is covered by square tiles of side `tile` at a stride of half a tile, so
//! that every dot smaller than half a tile lies whole inside at least one of them; a
//! dot cut by its tile's border is left to a tile that holds it. The whole frame is
//! searched too (dots larger than half a tile). A dot found in several windows is kept
//! once, as first found ([`Dot::same_place`]; the tracker measures it again in its own window).

use image::{GrayImage, RgbImage};

use super::colour::red_excess;
use super::components::Window;
use super::dots::{Dot, DotDetector};
use super::threshold::{histogram, otsu, otsu_below, Levels};

/// Settings of [`detect_by_tiles`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TileSettings {
    /// Side of a tile (pixels).
    pub tile: u32,
    /// Least red − green excess of a colour marker ([`super::colour`]).
    pub min_marker_excess: f64,
}

impl Default for TileSettings {
    fn default() -> Self {
        Self {
            tile: 64,
            min_marker_excess: super::colour::MIN_MARKER_EXCESS,
        }
    }
}

/// The start offsets of the tiles along an axis of `size` pixels.
fn starts(size: u32, tile: u32) -> Vec<u32> {
    if size <= tile {
        return vec![0];
    }
    let stride = (tile / 2).max(1);
    let mut out: Vec<u32> = (0..)
        .map(|k| k * stride)
        .take_while(|&s| s + tile < size)
        .collect();
    out.push(size - tile);
    out
}

/// The levels of `dot` and of the face around it: Otsu's split of its neighbourhood, or
/// the split below it when the neighbourhood holds a brighter face too and the dot lies
/// under that lower split.
fn own_levels(grey: &GrayImage, dot: &Dot, pad: u32, min_contrast: u8) -> Option<Levels> {
    let (x0, y0, x1, y1) = dot.bbox;
    let win = Window { x0, y0, x1, y1 }.padded(pad + 2, &Window::full(grey));
    let hist = histogram(grey, &win);
    let levels = otsu(&hist)?;
    let (cx, cy) = (dot.centre.x.round() as u32, dot.centre.y.round() as u32);
    let centre = grey
        .get_pixel(cx.min(grey.width() - 1), cy.min(grey.height() - 1))
        .0[0];
    Some(
        otsu_below(&hist, &levels)
            .filter(|l| l.contrast() >= min_contrast && centre <= l.threshold)
            .unwrap_or(levels),
    )
}

/// Every dot of `grey` found by the whole frame's threshold or by a tile's, once each;
/// with `rgb` (the same image in colour), dots are markers by their colour.
pub fn detect_by_tiles(
    detector: &mut DotDetector,
    grey: &GrayImage,
    rgb: Option<&RgbImage>,
    settings: &TileSettings,
    out: &mut Vec<Dot>,
) {
    let (w, h) = grey.dimensions();
    let tile = settings.tile.max(8);
    let pad = detector.settings.pad_px;
    let mut windows = vec![Window::full(grey)];
    for y0 in starts(h, tile) {
        for x0 in starts(w, tile) {
            windows.push(Window {
                x0,
                y0,
                x1: (x0 + tile).min(w),
                y1: (y0 + tile).min(h),
            });
        }
    }
    let mut found = Vec::new();
    for (k, win) in windows.iter().enumerate() {
        found.clear();
        if detector.detect(grey, win, &mut found).is_none() {
            continue;
        }
        for d in found.iter_mut() {
            // A tile's dot cut by the tile (not by the image) is another tile's.
            if k > 0 && d.clipped && !d.at_image_border {
                continue;
            }
            let seen = out.iter().any(|o| o.same_place(d));
            if seen {
                continue;
            }
            if let Some(rgb) = rgb {
                d.marker =
                    own_levels(grey, d, pad, detector.settings.min_contrast).is_some_and(|l| {
                        red_excess(rgb, grey, &l, d, pad) > settings.min_marker_excess
                    });
            }
            out.push(*d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::dots::DotSettings;

    /// Two halves lit differently, each with a dot: the whole image's threshold sees the
    /// dark half as dark and loses its dot; the tiles find both.
    #[test]
    fn finds_the_dots_of_a_shaded_face() {
        let (w, h) = (256u32, 128u32);
        let mut grey = GrayImage::new(w, h);
        for (x, y, p) in grey.enumerate_pixels_mut() {
            let face = if x < 128 { 220.0 } else { 90.0 };
            let dot = if x < 128 { 10.0 } else { 4.0 };
            let c = if x < 128 { (64.0, 64.0) } else { (192.0, 70.0) };
            let r = ((x as f64 - c.0).powi(2) + (y as f64 - c.1).powi(2)).sqrt();
            p.0[0] = if r <= 5.0 { dot as u8 } else { face as u8 };
        }
        let settings = DotSettings::default();
        let mut detector = DotDetector::new(settings);
        let mut whole = Vec::new();
        detector.detect(&grey, &Window::full(&grey), &mut whole);
        assert!(
            !whole
                .iter()
                .any(|d| (d.centre - nalgebra::Vector2::new(192.0, 70.0)).norm() < 1.0),
            "the whole frame's threshold was expected to lose the shaded dot: {whole:?}"
        );
        let mut dots = Vec::new();
        detect_by_tiles(
            &mut detector,
            &grey,
            None,
            &TileSettings::default(),
            &mut dots,
        );
        // The shaded half itself is a blob at the image border (left out of labelling).
        dots.retain(|d| !d.at_image_border);
        assert_eq!(dots.len(), 2, "{dots:?}");
        for (cx, cy) in [(64.0, 64.0), (192.0, 70.0)] {
            assert!(
                dots.iter()
                    .any(|d| (d.centre.x - cx).abs() < 0.05 && (d.centre.y - cy).abs() < 0.05),
                "{dots:?}"
            );
        }
    }

    #[test]
    fn tiles_cover_the_image() {
        assert_eq!(starts(640, 64).last(), Some(&576));
        assert_eq!(starts(50, 64), vec![0]);
        let s = starts(480, 64);
        assert!(s.windows(2).all(|p| p[1] - p[0] <= 32));
    }
}
