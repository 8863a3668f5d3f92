//! Undistortion of measured points (§2.4.4.1): a measured (distorted) pixel `p` maps to
//! the pixel of the ideal pinhole camera `K δ⁻¹(K⁻¹ p)`, with `δ⁻¹` the iteration of
//! [`crate::geometry::PlumbBob::undistort`] (through [`Camera::pixel_to_normalized`]).
//! Without distortion this is the identity.

use nalgebra::Vector2;

use crate::geometry::distortion::UndistortError;
use crate::geometry::Camera;

/// The undistorted pixel of a measured pixel.
pub fn undistort_pixel(camera: &Camera, p: Vector2<f64>) -> Result<Vector2<f64>, UndistortError> {
    if camera.distortion.is_none_or(|d| d.is_identity()) {
        return Ok(p);
    }
    Ok(camera
        .intrinsics
        .normalized_to_pixel(camera.pixel_to_normalized(p)?))
}

/// Undistort every pixel in place; on failure, the index of the first point that failed.
pub fn undistort_pixels(
    camera: &Camera,
    points: &mut [Vector2<f64>],
) -> Result<(), (usize, UndistortError)> {
    for (j, p) in points.iter_mut().enumerate() {
        *p = undistort_pixel(camera, *p).map_err(|e| (j, e))?;
    }
    Ok(())
}
