//! The exact pinhole projection of the rasterizer: a clip matrix built from `K` (2.26),
//! the image size and the near/far planes, so that a point in the camera (OpenCV
//! optical) frame lands on the pixel where [`crate::geometry::Camera::project`] puts it.
//!
//! wgpu's conventions: normalized device coordinates x right in `[-1, 1]`, **y up**,
//! depth in `[0, 1]`; framebuffer coordinates have the centre of the top-left pixel at
//! `(0.5, 0.5)`. With pixel centres at integer `(u, v)` (ARCHITECTURE.md):
//! `x_ndc = 2(u + ½)/W − 1`, `y_ndc = 1 − 2(v + ½)/H`. Substituting (2.27),
//! `u = (fx X + s Y + cx Z)/Z`, `v = (fy Y + cy Z)/Z`, and taking `w_clip = Z`:
//!
//! ```text
//! x_clip = (2 fx/W) X + (2 s/W) Y + (2 (cx + ½)/W − 1) Z
//! y_clip =          − (2 fy/H) Y + (1 − 2 (cy + ½)/H) Z
//! z_clip = f/(f − n) Z − f n/(f − n)        (depth 0 at Z = n, 1 at Z = f)
//! w_clip = Z
//! ```

use nalgebra::Matrix4;
#[cfg(test)]
use nalgebra::{Point3, Vector2};

use crate::geometry::Intrinsics;

/// The clip-from-camera matrix described in the module documentation.
pub fn clip_from_camera(
    k: &Intrinsics,
    width: u32,
    height: u32,
    near: f64,
    far: f64,
) -> Matrix4<f64> {
    let w = width as f64;
    let h = height as f64;
    let a = far / (far - near);
    let b = -far * near / (far - near);
    Matrix4::new(
        2.0 * k.fx / w,
        2.0 * k.skew / w,
        2.0 * (k.cx + 0.5) / w - 1.0,
        0.0,
        0.0,
        -2.0 * k.fy / h,
        1.0 - 2.0 * (k.cy + 0.5) / h,
        0.0,
        0.0,
        0.0,
        a,
        b,
        0.0,
        0.0,
        1.0,
        0.0,
    )
}

#[cfg(test)]
/// Where the rasterizer puts a camera-frame point, in pixels (centres at integers), and
/// its depth-buffer value: the inverse of the viewport transform applied to
/// `clip_from_camera · P`. `None` when the point is not in front of the camera.
pub fn rasterized_pixel(
    clip: &Matrix4<f64>,
    width: u32,
    height: u32,
    p: &Point3<f64>,
) -> Option<(Vector2<f64>, f64)> {
    let c = clip * p.to_homogeneous();
    if c.w <= 0.0 {
        return None;
    }
    let (x, y, z) = (c.x / c.w, c.y / c.w, c.z / c.w);
    let u = (x + 1.0) * 0.5 * width as f64 - 0.5;
    let v = (1.0 - y) * 0.5 * height as f64 - 0.5;
    Some((Vector2::new(u, v), z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Camera;

    fn cameras() -> [Camera; 2] {
        [
            // K of (6.1)
            Camera::vga(Intrinsics::THESIS_6_1),
            // K of (6.5)
            Camera::vga(Intrinsics::THESIS_6_5),
        ]
    }

    #[test]
    fn clip_matrix_reproduces_the_camera_model() {
        for cam in cameras() {
            let clip = clip_from_camera(&cam.intrinsics, cam.width, cam.height, 0.05, 20.0);
            for p in [
                Point3::new(0.0, 0.0, 1.0),
                Point3::new(0.3, -0.2, 0.7),
                Point3::new(-1.1, 0.9, 3.5),
                Point3::new(0.01, 0.02, 0.06),
            ] {
                let (px, _) = rasterized_pixel(&clip, cam.width, cam.height, &p).unwrap();
                let want = cam.project(&p).unwrap();
                assert!((px - want).norm() < 1e-9, "{px} vs {want}");
            }
        }
    }

    #[test]
    fn depth_spans_zero_to_one() {
        let cam = &cameras()[0];
        let clip = clip_from_camera(&cam.intrinsics, 640, 480, 0.1, 10.0);
        let (_, zn) = rasterized_pixel(&clip, 640, 480, &Point3::new(0.0, 0.0, 0.1)).unwrap();
        let (_, zf) = rasterized_pixel(&clip, 640, 480, &Point3::new(0.0, 0.0, 10.0)).unwrap();
        assert!(zn.abs() < 1e-12 && (zf - 1.0).abs() < 1e-12);
        assert!(rasterized_pixel(&clip, 640, 480, &Point3::new(0.0, 0.0, -1.0)).is_none());
    }
}
