//! The image of a board dot as the shader draws it: the ellipse into which the pinhole
//! camera maps the disc (thesis (2.6): a conic maps to `C' = H⁻ᵀ C H⁻¹` under the
//! homography `H` of its plane; computed as the dual `C'* = H C* Hᵀ`, which needs no
//! inverse of `H`), written about its centre and scaled so that the inside is
//! `dᵀ A d < 1`, with its exact bounding box.
//!
//! The fragment shader then needs a few multiply-adds per dot and pixel: the signed
//! distance to the rim to first order, `−f/|∇f|` with `f = dᵀAd − 1` (a box filter one
//! pixel wide across the edge). For a sliver about as thin as a pixel (a grazing view)
//! the first-order distance is meaningless (both rims cross the pixel) and the shader
//! takes the pixel's area inside the ellipse instead: the midpoint rule with
//! `SLIVER_SAMPLES` (8) columns along the sliver, each column's chord through the ellipse
//! exact (a quadratic), so the coverage stays a continuous function of the pose (a
//! sampled grid would step, and the servo would stall on the steps). Between
//! [`SLIVER_FULL_PX`] and [`SLIVER_FROM_PX`] of semi-minor axis the two are blended
//! ([`DotImage::sliver_weight`]), so nothing jumps when a dot thins. Because `f` is
//! convex, `−f/|∇f|` never exceeds the true distance, so a pixel whose first-order
//! distance is over `√2 / 2` is wholly outside and needs neither.

use nalgebra::{Isometry3, Matrix2, Matrix3, Point3, Vector2};

use crate::geometry::Intrinsics;

/// Below this semi-minor axis (pixels) the sliver coverage starts to be blended in.
pub const SLIVER_FROM_PX: f64 = 2.0;
/// Below this semi-minor axis (pixels) only the sliver coverage is used.
pub const SLIVER_FULL_PX: f64 = 1.5;
/// Columns per pixel of the sliver coverage (the count is in `shaders/surface.wgsl`;
/// a test holds the two equal).
#[cfg(test)]
pub const SLIVER_SAMPLES: u32 = 8;
/// Margin (pixels) of the box around the ellipse: the anti-aliased rim reaches half a
/// pixel beyond it.
const BOX_MARGIN_PX: f64 = 2.0;

/// A dot's image ellipse `{p : (p − centre)ᵀ A (p − centre) < 1}` in pixels (centres
/// of pixels at integer coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DotImage {
    pub centre: Vector2<f64>,
    pub a: Matrix2<f64>,
    /// `[u0, v0, u1, v1]`: the ellipse's bounding box grown by 2 pixels.
    pub bbox: [f64; 4],
    /// The semi-minor axis (pixels): the square root of `A⁻¹`'s smaller eigenvalue.
    semi_minor: f64,
}

impl DotImage {
    /// The image of the disc `(x, y, radius)` in the plane z = 0 of a model frame seen
    /// from `view_from_model` (OpenCV optical frame), with intrinsics `k`. `None` when
    /// part of the disc is not in front of the plane `z = near` (its image is not an
    /// ellipse then) or when it is seen edge on: the dot is not drawn.
    pub fn new(
        k: &Intrinsics,
        view_from_model: &Isometry3<f64>,
        dot: &[f64; 3],
        near: f64,
    ) -> Option<Self> {
        let [x, y, r] = *dot;
        let rot = view_from_model.rotation.to_rotation_matrix();
        let (r1, r2) = (rot.matrix().column(0), rot.matrix().column(1));
        let centre = view_from_model * Point3::new(x, y, 0.0);
        if centre.z - r * r1.z.hypot(r2.z) <= near {
            return None;
        }
        // H maps the dot's own plane coordinates (x', y', 1), centred on the dot and in
        // units of its radius, to pixels: the disc is x'² + y'² < 1, Q = diag(1, 1, −1).
        // Its image is taken through the dual conic C* = H Q⁻¹ Hᵀ (no inverse of H, which
        // is near singular when the view grazes the disc): normalized to C*₃₃ = 1 it is
        // [[c cᵀ − M, c], [cᵀ, 1]] for the ellipse of centre c and (p − c)ᵀ M⁻¹ (p − c) < 1.
        let mut h = Matrix3::zeros();
        h.set_column(0, &(k.matrix() * r1 * r));
        h.set_column(1, &(k.matrix() * r2 * r));
        h.set_column(2, &(k.matrix() * centre.coords));
        let dual =
            h * Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, -1.0)) * h.transpose();
        let w = dual[(2, 2)];
        if w.is_nan() || w >= 0.0 {
            return None;
        }
        let dual = dual / w;
        let centre_px = Vector2::new(dual[(0, 2)], dual[(1, 2)]);
        let m_shape = centre_px * centre_px.transpose() - dual.fixed_view::<2, 2>(0, 0);
        // A disc seen edge on (less than 10⁻⁴ px thick) has no area to draw.
        let e = m_shape.symmetric_eigenvalues();
        if e.min().is_nan() || e.min() <= 1e-8 {
            return None;
        }
        let a = m_shape.try_inverse()?;
        let (hu, hv) = (m_shape[(0, 0)].sqrt(), m_shape[(1, 1)].sqrt());
        let m = BOX_MARGIN_PX;
        Some(Self {
            centre: centre_px,
            a,
            semi_minor: e.min().sqrt(),
            bbox: [
                centre_px.x - hu - m,
                centre_px.y - hv - m,
                centre_px.x + hu + m,
                centre_px.y + hv + m,
            ],
        })
    }

    /// The semi-minor axis (pixels).
    pub fn semi_minor_px(&self) -> f64 {
        self.semi_minor
    }

    /// Weight of the sliver coverage against the first-order one: 0 above
    /// [`SLIVER_FROM_PX`] of semi-minor axis, 1 below [`SLIVER_FULL_PX`], smooth between.
    pub fn sliver_weight(&self) -> f64 {
        let t = ((SLIVER_FROM_PX - self.semi_minor_px()) / (SLIVER_FROM_PX - SLIVER_FULL_PX))
            .clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    }

    /// Whether the pixel point `p` is inside the ellipse.
    #[cfg(test)]
    pub fn contains(&self, p: &Vector2<f64>) -> bool {
        let d = p - self.centre;
        d.dot(&(self.a * d)) < 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shader_samples_slivers_as_documented() {
        let wgsl = include_str!("../../shaders/surface.wgsl");
        assert!(
            wgsl.contains(&format!("const SLIVER_SAMPLES: u32 = {SLIVER_SAMPLES}u;")),
            "shaders/surface.wgsl's SLIVER_SAMPLES differs from {SLIVER_SAMPLES}"
        );
    }
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn k() -> Intrinsics {
        Intrinsics::THESIS_6_1
    }

    fn project(k: &Intrinsics, p: &Point3<f64>) -> Vector2<f64> {
        let q = k.matrix() * p.coords;
        Vector2::new(q.x / q.z, q.y / q.z)
    }

    proptest::proptest! {
        /// Every rim point of the disc projects onto the ellipse (f = 1, within 10⁻⁷ px),
        /// its centre inside, and the box holds the rim.
        #[test]
        fn the_ellipse_is_the_image_of_the_rim(
            tilt in -1.2f64..1.2, turn in -3.0f64..3.0, x in -0.2f64..0.2, y in -0.2f64..0.2,
            r in 0.005f64..0.05, dist in 0.3f64..3.0, off in (-0.3f64..0.3, -0.3f64..0.3),
        ) {
            let view = Isometry3::from_parts(
                Translation3::new(off.0, off.1, dist),
                UnitQuaternion::from_euler_angles(tilt, 0.3 * tilt, turn),
            );
            let k = k();
            let Some(e) = DotImage::new(&k, &view, &[x, y, r], 0.01) else {
                return Ok(());
            };
            for i in 0..32 {
                let a = i as f64 * std::f64::consts::TAU / 32.0;
                let p = view * Point3::new(x + r * a.cos(), y + r * a.sin(), 0.0);
                let px = project(&k, &p);
                let d = px - e.centre;
                let ad = e.a * d;
                // The rim point's distance (pixels, to first order) from the ellipse:
                // |f − 1| / |∇f| (about 10⁻¹² px; through H⁻¹ instead of the dual conic,
                // grazing views were off by up to 10⁻⁵ in f, edge-on ones by 90 px).
                let f = d.dot(&ad);
                let dist = (f - 1.0).abs() / (2.0 * ad.norm());
                proptest::prop_assert!(dist < 1e-7, "f = {f}, {dist:e} px off");
                proptest::prop_assert!(px.x > e.bbox[0] && px.x < e.bbox[2]);
                proptest::prop_assert!(px.y > e.bbox[1] && px.y < e.bbox[3]);
            }
            let c = project(&k, &(view * Point3::new(x, y, 0.0)));
            proptest::prop_assert!(e.contains(&c));
        }
    }

    #[test]
    fn a_disc_seen_edge_on_is_a_sliver_and_one_behind_the_camera_is_not_drawn() {
        let k = k();
        let face_on = Isometry3::translation(0.0, 0.0, 1.0);
        let e = DotImage::new(&k, &face_on, &[0.0, 0.0, 0.02], 0.01).unwrap();
        assert_eq!(e.sliver_weight(), 0.0);
        let grazing = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 89.5f64.to_radians()),
        );
        let e = DotImage::new(&k, &grazing, &[0.0, 0.0, 0.02], 0.01).unwrap();
        assert!(e.semi_minor_px() < SLIVER_FULL_PX, "{}", e.semi_minor_px());
        assert_eq!(e.sliver_weight(), 1.0);
        let across = Isometry3::translation(0.0, 0.0, 0.005);
        assert!(DotImage::new(&k, &across, &[0.0, 0.0, 0.02], 0.01).is_none());
    }
}
