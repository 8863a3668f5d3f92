//! The camera view the recorders show: the rendered image when a renderer supplies one,
//! otherwise a **synthetic view** drawn from the projected features (the target's
//! convex hull in light grey on a dark background, each feature a white dot). The
//! synthetic view is only an illustration of where the features are; it is not a
//! rendering, and the MCAP metadata says which one a file holds.
//!
//! The overlay (GIF) draws the planned image trajectories `x_d(t)` in cyan, the
//! executed trajectories in yellow, the current planned positions as green circles, the
//! measured features as red dots and fitted ellipses in magenta.

use image::{GrayImage, Luma, Rgb, RgbImage};

use super::canvas::{draw_circle, draw_polyline, fill_convex_hull, fill_disk};
use crate::observe::ImageEllipse;

/// Background grey level of the synthetic view.
pub const SYNTHETIC_BACKGROUND: u8 = 40;
/// Grey level of the target's hull in the synthetic view.
pub const SYNTHETIC_TARGET: u8 = 150;
/// Radius (px) of a feature dot in the synthetic view.
pub const SYNTHETIC_DOT_RADIUS: f64 = 4.0;

/// The synthetic camera view of one step (`width × height`, the scenario's image size).
pub fn synthetic_view(width: u32, height: u32, features_px: &[[f64; 2]]) -> GrayImage {
    let raw = vec![SYNTHETIC_BACKGROUND; width as usize * height as usize];
    let mut img = GrayImage::from_raw(width, height, raw).expect("the buffer has the size");
    fill_convex_hull(&mut img, features_px, SYNTHETIC_TARGET);
    for p in features_px {
        fill_disk(&mut img, *p, SYNTHETIC_DOT_RADIUS, Luma([255]));
    }
    img
}

/// Encode as PNG with fast compression (the recorders encode one image per step).
pub fn encode_png_gray(img: &GrayImage) -> Vec<u8> {
    encode_png(
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::L8,
    )
}

/// Encode as PNG with fast compression.
pub fn encode_png_rgb(img: &RgbImage) -> Vec<u8> {
    encode_png(
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::Rgb8,
    )
}

fn encode_png(raw: &[u8], w: u32, h: u32, color: image::ExtendedColorType) -> Vec<u8> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::ImageEncoder;
    let mut out = Vec::new();
    let enc = PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Sub);
    // Writing to a Vec cannot fail, and the buffer size matches by construction.
    enc.write_image(raw, w, h, color)
        .expect("PNG encoding into memory");
    out
}

/// What the overlay draws on one frame.
#[derive(Debug, Clone, Copy, Default)]
pub struct Overlay<'a> {
    /// The planned image trajectory of every point (pixels).
    pub planned_paths: &'a [Vec<[f64; 2]>],
    /// The executed trajectory of every point so far (pixels).
    pub executed_paths: &'a [Vec<[f64; 2]>],
    /// Current planned positions `x_d(t)` (pixels).
    pub planned: &'a [[f64; 2]],
    /// Current measured features (pixels).
    pub measured: &'a [[f64; 2]],
    pub ellipses: &'a [ImageEllipse],
}

pub const PLANNED_PATH_COLOR: Rgb<u8> = Rgb([0, 200, 255]);
pub const EXECUTED_PATH_COLOR: Rgb<u8> = Rgb([255, 220, 0]);
pub const PLANNED_COLOR: Rgb<u8> = Rgb([0, 230, 0]);
pub const MEASURED_COLOR: Rgb<u8> = Rgb([255, 40, 40]);
pub const ELLIPSE_COLOR: Rgb<u8> = Rgb([255, 0, 255]);

/// Draw the overlay on `img`.
pub fn draw_overlay(img: &mut RgbImage, o: &Overlay<'_>) {
    for path in o.planned_paths {
        draw_polyline(img, path, false, PLANNED_PATH_COLOR);
    }
    for path in o.executed_paths {
        draw_polyline(img, path, false, EXECUTED_PATH_COLOR);
    }
    for e in o.ellipses {
        draw_polyline(img, &e.outline(48), true, ELLIPSE_COLOR);
    }
    for p in o.planned {
        draw_circle(img, *p, 6.0, PLANNED_COLOR);
    }
    for p in o.measured {
        fill_disk(img, *p, 3.0, MEASURED_COLOR);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_view_has_the_size_and_dots_where_the_features_are() {
        let f = [
            [100.0, 100.0],
            [300.0, 120.0],
            [280.0, 300.0],
            [90.0, 280.0],
        ];
        let img = synthetic_view(640, 480, &f);
        assert_eq!(img.dimensions(), (640, 480));
        for p in f {
            assert_eq!(img.get_pixel(p[0] as u32, p[1] as u32).0[0], 255);
        }
        assert_eq!(img.get_pixel(200, 200).0[0], SYNTHETIC_TARGET);
        assert_eq!(img.get_pixel(600, 20).0[0], SYNTHETIC_BACKGROUND);
        let png = encode_png_gray(&img);
        let back = image::load_from_memory(&png).unwrap().to_luma8();
        assert_eq!(back, img);
    }
}
