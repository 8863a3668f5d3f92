//! The perspective bias of a dot's centroid, and its correction.
//!
//! A circle of radius `R` on a plane is imaged as an ellipse (a conic `C`, (2.5)). The
//! intensity centroid of the imaged disc is the *centre of that ellipse*, the pole of
//! the image's line at infinity `(0, 0, 1)ᵀ` w.r.t. `C`; the *image of the circle's
//! centre* is the pole of the plane's **vanishing line** `l_v` w.r.t. `C` (the centre
//! is the pole of the line at infinity w.r.t. the circle, §2.1.3, and poles and polars
//! are preserved by the homography plane → image):
//!
//! `c̃ = C⁻¹ l_v`, with `l_v = K⁻ᵀ n` for the plane normal `n` in the camera frame
//! (a direction `d` of the plane, `nᵀd = 0`, images to `K d`, on `(K⁻ᵀn)ᵀ x = 0`).
//!
//! **Size of the bias.** For a circle centred on the optical axis at depth `Z`, on a
//! plane tilted by `θ` about the image x axis, the image extremes along y are
//! `f R cos θ/(Z ± R sin θ)`, so the ellipse centre sits at
//! `δ = −f R² sin θ cos θ / (Z² − R² sin² θ)` from the image of the centre: second order
//! in `R/Z`, largest at `θ = 45°`, where `|δ| ≈ f R²/(2Z²)` ([`centroid_bias_bound`]).
//! With `f = 460 px`, `R = 2 cm`, `Z = 1 m` that is 0.09 px — above the 0.05 px budget of
//! the tracker — hence the correction [`imaged_circle_centre`] with a plane normal from
//! the planner's reconstruction or the previous pose estimate. A normal wrong by `ε`
//! (radians) leaves a residual below `2.5 ε |δ|` (measured: 0.08 px at 1°, 0.40 px at 5°
//! for a 2.3 px bias).

use nalgebra::{Vector2, Vector3};

use super::dots::Dot;
use crate::geometry::conic::Conic;
#[cfg(test)]
use crate::geometry::Intrinsics;

#[cfg(test)]
/// The vanishing line `l_v = K⁻ᵀ n` (homogeneous pixels) of the planes of normal `n`
/// (camera frame).
pub fn vanishing_line(k: &Intrinsics, normal_in_camera: &Vector3<f64>) -> Vector3<f64> {
    k.inverse().transpose() * normal_in_camera
}

/// The image of the centre of the circle whose image is `conic`, on a plane of
/// vanishing line `l_v`: the pole `C⁻¹ l_v`. `None` for a singular conic.
pub fn imaged_circle_centre(conic: &Conic, vanishing_line: &Vector3<f64>) -> Option<Vector2<f64>> {
    conic.pole(vanishing_line)
}

#[cfg(test)]
/// `|δ| = f R² sin θ cos θ / (Z² − R² sin² θ)`: the distance between the centroid of the
/// imaged disc and the image of its centre, for a circle of radius `radius` at depth
/// `depth` on the optical axis, seen under the tilt `tilt` (radians), with focal length
/// `f_px`. Maximized over the tilt it is about `f R²/(2Z²)`.
pub fn centroid_bias(f_px: f64, radius: f64, depth: f64, tilt: f64) -> f64 {
    let (s, c) = tilt.sin_cos();
    f_px * radius * radius * (s * c).abs() / (depth * depth - radius * radius * s * s)
}

#[cfg(test)]
/// A bound on [`centroid_bias`] over every tilt: `f R² / (2 (Z² − R²))`
/// (as `sin θ cos θ ≤ 1/2` and `sin² θ ≤ 1`).
pub fn centroid_bias_bound(f_px: f64, radius: f64, depth: f64) -> f64 {
    f_px * radius * radius / (2.0 * (depth * depth - radius * radius))
}

/// The vanishing line (homogeneous pixels) of the plane carrying the points `layout`
/// (their coordinates in the plane) imaged at `image`: `l_v = H⁻ᵀ (0, 0, 1)ᵀ` for the
/// homography `H` plane → image (DLT, [`crate::twoview::pixel_homography`]), the image
/// of the plane's line at infinity.
///
/// Only the *affine* shape of the layout matters: a layout `A p` (with `A` affine, e.g.
/// the target at another scale) gives `H A⁻¹`, and `(H A⁻¹)⁻ᵀ e₃ = H⁻ᵀ Aᵀ e₃ = H⁻ᵀ e₃`
/// since an affine `A` has `Aᵀ e₃ = e₃`. So the vision needs the target's shape (as
/// the correspondence rule does), not its size: the servo's depth scale stays unknown.
/// `None` when the homography is degenerate (three image points nearly collinear:
/// grazing views, where the bias vanishes with the ellipse's minor axis anyway).
pub fn vanishing_line_of_layout(
    layout: &[Vector2<f64>],
    image: &[Vector2<f64>],
) -> Option<Vector3<f64>> {
    let h = crate::twoview::pixel_homography(layout, image).ok()?;
    let l = h.try_inverse()?.transpose() * Vector3::z();
    (l.iter().all(|v| v.is_finite()) && l.xy().norm() > 0.0).then_some(l)
}

/// The images of the centres of `dots` (in layout order), corrected for the
/// perspective bias with the vanishing line estimated from the dots themselves
/// ([`vanishing_line_of_layout`]): the bias is second order in `R/Z`, so the line from
/// the biased centroids is already close, and `iterations` (2 suffice) refine it.
/// `None` when no vanishing line can be estimated (the centroids are then the best
/// estimate).
pub fn corrected_centres(
    layout: &[Vector2<f64>],
    dots: &[Dot],
    iterations: usize,
) -> Option<Vec<Vector2<f64>>> {
    let conics: Vec<Conic> = dots.iter().map(|d| d.moment_ellipse().conic()).collect();
    let mut centres: Vec<Vector2<f64>> = dots.iter().map(|d| d.centre).collect();
    for _ in 0..iterations.max(1) {
        let l = vanishing_line_of_layout(layout, &centres)?;
        centres = conics
            .iter()
            .zip(dots)
            .map(|(c, d)| imaged_circle_centre(c, &l).unwrap_or(d.centre))
            .collect();
    }
    Some(centres)
}
