//! What a sensor shows of a frame besides its measurements: the camera image and the
//! ellipses it fitted (for the recorders).

use image::{GrayImage, RgbImage};

/// A camera image of one step, as rendered.
#[derive(Debug, Clone, Copy)]
pub enum CameraImage<'a> {
    Gray(&'a GrayImage),
    Rgb(&'a RgbImage),
}

impl CameraImage<'_> {
    pub fn dimensions(&self) -> (u32, u32) {
        match self {
            CameraImage::Gray(i) => i.dimensions(),
            CameraImage::Rgb(i) => i.dimensions(),
        }
    }

    /// As an RGB image (copied).
    pub fn to_rgb(&self) -> RgbImage {
        match self {
            CameraImage::Gray(i) => image::DynamicImage::ImageLuma8((*i).clone()).to_rgb8(),
            CameraImage::Rgb(i) => (*i).clone(),
        }
    }
}

/// An ellipse fitted in the image (pixels; `angle_rad` of the first semi-axis from the
/// image u axis, towards v).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageEllipse {
    pub center: [f64; 2],
    pub semi_axes: [f64; 2],
    pub angle_rad: f64,
}

impl ImageEllipse {
    /// `n` points on the ellipse.
    pub fn outline(&self, n: usize) -> Vec<[f64; 2]> {
        let (c, s) = (self.angle_rad.cos(), self.angle_rad.sin());
        (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                let (x, y) = (self.semi_axes[0] * a.cos(), self.semi_axes[1] * a.sin());
                [
                    self.center[0] + c * x - s * y,
                    self.center[1] + s * x + c * y,
                ]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_outline_lies_on_the_rotated_ellipse() {
        let e = ImageEllipse {
            center: [100.0, 50.0],
            semi_axes: [20.0, 5.0],
            angle_rad: 0.5,
        };
        for p in e.outline(17) {
            let (dx, dy) = (p[0] - 100.0, p[1] - 50.0);
            let (c, s) = (0.5f64.cos(), 0.5f64.sin());
            let (x, y) = (c * dx + s * dy, -s * dx + c * dy);
            let r = (x / 20.0).powi(2) + (y / 5.0).powi(2);
            assert!((r - 1.0).abs() < 1e-12, "{r}");
        }
    }
}
