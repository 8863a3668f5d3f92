//! The image of a circle. A circle of centre `(c_x, c_y)` and radius `r` in the plane
//! `z = h` of a frame F has, in that plane's coordinates `(x, y, 1)`, the conic
//! `C_F = [[1, 0, −c_x], [0, 1, −c_y], [−c_x, −c_y, c_x² + c_y² − r²]]` ((2.6) with
//! `a = c = 1`, `b = 0`, §2.1.4.1). With `camera_from_f = [R | t]` the plane-to-image
//! homography is `G = K [r₁ r₂ (h r₃ + t)]` (the projection (2.25) restricted to the
//! plane), and the image is `C = G⁻ᵀ C_F G⁻¹` (Theorem 2.1.6.3).

use nalgebra::{Isometry3, Matrix3, Vector3};

/// The conic (pixels) of the circle of `centre` and `radius` in the plane
/// `z = centre.z` of a frame F, seen by a camera of intrinsic matrix `k` with
/// `camera_from_frame`: unit Frobenius norm, symmetric up to the rounding of the
/// products (not symmetrized: the coaxial refinement's residuals depend on these bits),
/// negative inside the imaged disc (`C_F` is negative inside the circle and `G` preserves the sign of the form).
/// `None` when the plane passes through the optical centre (the image is a segment).
///
/// For the image of the circle's centre use the pole of the plane's vanishing line
/// ([`super::pole`]); the conic's own [`super::centre`] is the imaged disc's centroid.
pub fn circle_image(
    k: &Matrix3<f64>,
    camera_from_frame: &Isometry3<f64>,
    centre: &Vector3<f64>,
    radius: f64,
) -> Option<Matrix3<f64>> {
    let r = camera_from_frame.rotation.to_rotation_matrix().into_inner();
    let t = camera_from_frame.translation.vector;
    let g = k * Matrix3::from_columns(&[
        r.column(0).into_owned(),
        r.column(1).into_owned(),
        r.column(2) * centre.z + t,
    ]);
    let g_inv = g.try_inverse()?;
    // `0 − c` (not `−c`): a circle on the axis gives `diag(1, 1, −r²)` with +0 entries,
    // the matrix (and so the bits) of the coaxial refinement's conics.
    let (cx, cy) = (0.0 - centre.x, 0.0 - centre.y);
    let cf = Matrix3::new(
        1.0,
        0.0,
        cx,
        0.0,
        1.0,
        cy,
        cx,
        cy,
        cx * cx + cy * cy - radius * radius,
    );
    let c = g_inv.transpose() * cf * g_inv;
    let n = c.norm();
    (n.is_finite() && n > 0.0).then(|| c / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::conic::{centre, pole, sampson, Conic};
    use crate::geometry::Intrinsics;
    use nalgebra::{Point3, Translation3, UnitQuaternion, Vector2};
    use proptest::prelude::*;

    fn k62() -> Matrix3<f64> {
        Matrix3::new(468.2, 1.0, 310.0, 0.0, 427.2, 230.0, 0.0, 0.0, 1.0)
    }

    fn pixel(k: &Matrix3<f64>, camera_from_frame: &Isometry3<f64>, p: Point3<f64>) -> Vector2<f64> {
        let q = k * (camera_from_frame * p).coords;
        Vector2::new(q.x / q.z, q.y / q.z)
    }

    proptest! {
        /// The image of a circle contains the images of its points (Sampson distance
        /// ~0), is an ellipse negative inside, and the pole of the plane's vanishing line
        /// is the image of the circle's centre.
        #[test]
        fn circle_image_contains_the_projected_points(
            angles in proptest::array::uniform3(-0.6..0.6f64),
            offset in proptest::array::uniform2(-0.2..0.2f64),
            depth in 0.5..3.0f64,
            height in -0.3..0.3f64,
            c0 in proptest::array::uniform2(-0.1..0.1f64),
            radius in 0.02..0.2f64,
        ) {
            let k = k62();
            // The camera looks at the frame's origin along its z axis, tilted.
            let camera_from_frame = Isometry3::from_parts(
                Translation3::new(offset[0], offset[1], depth),
                UnitQuaternion::from_euler_angles(angles[0], angles[1], angles[2]),
            );
            let ctr = Vector3::new(c0[0], c0[1], height);
            let c = circle_image(&k, &camera_from_frame, &ctr, radius).unwrap();
            prop_assert!((c.norm() - 1.0).abs() < 1e-12);
            for j in 0..16 {
                let a = j as f64 * 0.4;
                let p = Point3::new(ctr.x + radius * a.cos(), ctr.y + radius * a.sin(), ctr.z);
                prop_assume!((camera_from_frame * p).z > 0.05);
                let px = pixel(&k, &camera_from_frame, p);
                prop_assert!(sampson(&c, &px).abs() < 1e-7, "{}", sampson(&c, &px));
            }
            let centre_px = pixel(&k, &camera_from_frame, Point3::from(ctr));
            let x = Vector3::new(centre_px.x, centre_px.y, 1.0);
            prop_assert!(x.dot(&(c * x)) < 0.0);
            prop_assert!(Conic(c).ellipse().is_some());
            // The plane's vanishing line K⁻ᵀ n (n its normal in the camera frame).
            let n = camera_from_frame.rotation * Vector3::z();
            let l = k.try_inverse().unwrap().transpose() * n;
            let imaged_centre = pole(&c, &l).unwrap();
            prop_assert!((imaged_centre - centre_px).norm() < 1e-6 * (1.0 + centre_px.norm()));
        }
    }

    #[test]
    fn the_imaged_disc_centre_is_not_the_image_of_the_centre() {
        let k = Intrinsics::THESIS_6_1;
        let pose = Isometry3::from_parts(
            Translation3::new(0.1, -0.05, 0.9),
            UnitQuaternion::from_euler_angles(0.5, -0.3, 0.2),
        );
        let (c0, r) = (Vector3::new(0.05, -0.02, 0.0), 0.07);
        let conic = circle_image(&k.matrix(), &pose, &c0, r).unwrap();
        for i in 0..16 {
            let a = i as f64 * 0.4;
            let p = pose * Point3::new(c0.x + r * a.cos(), c0.y + r * a.sin(), 0.0);
            let px = k.normalized_to_pixel(Vector2::new(p.x / p.z, p.y / p.z));
            assert!(Conic(conic).sampson_distance(px) < 1e-9);
        }
        let ctr = centre(&conic).unwrap();
        assert!(Conic(conic).inside(ctr));
        let pc = pose * Point3::new(c0.x, c0.y, 0.0);
        let img = k.normalized_to_pixel(Vector2::new(pc.x / pc.z, pc.y / pc.z));
        assert!((ctr - img).norm() > 0.05);
    }

    #[test]
    fn a_plane_through_the_optical_centre_has_no_image() {
        // The camera in the plane z = 0.25 of the frame.
        let camera_from_frame = Isometry3::translation(0.0, 0.0, -0.25);
        let c = circle_image(
            &k62(),
            &camera_from_frame,
            &Vector3::new(0.0, 0.0, 0.25),
            0.1,
        );
        assert!(c.is_none(), "{c:?}");
    }
}
