//! The image of a circle: a conic `C` (3×3 symmetric, `p̃ᵀ C p̃ = 0` on the curve, pixel
//! coordinates), its centre, and the distance of a pixel to it. The circle has centre
//! `c` and radius `r` in the plane z = 0 of a frame F; with `camera_from_f = [R | t]`,
//! the plane-to-image homography is `H = K [r₁ r₂ t]` and `C = H⁻ᵀ C_F H⁻¹`, where
//! `C_F` is the circle's conic in the plane's (x, y).

use nalgebra::{Isometry3, Matrix3, Vector2, Vector3};

use super::camera::Intrinsics;

/// The conic (in pixels) of the circle of `centre` and `radius` in the plane z = 0 of a
/// frame F seen from a camera with `camera_from_f`. `None` when the plane passes
/// through the optical centre (the image is a line). Scaled to unit Frobenius norm.
pub fn circle_image(
    k: &Intrinsics,
    camera_from_f: &Isometry3<f64>,
    centre: Vector2<f64>,
    radius: f64,
) -> Option<Matrix3<f64>> {
    let r = camera_from_f.rotation.to_rotation_matrix();
    let t = camera_from_f.translation.vector;
    let h = k.matrix()
        * Matrix3::from_columns(&[r.matrix().column(0).into(), r.matrix().column(1).into(), t]);
    let h_inv = h.try_inverse()?;
    let (cx, cy) = (centre.x, centre.y);
    let cf = Matrix3::new(
        1.0,
        0.0,
        -cx,
        0.0,
        1.0,
        -cy,
        -cx,
        -cy,
        cx * cx + cy * cy - radius * radius,
    );
    let c = h_inv.transpose() * cf * h_inv;
    let c = (c + c.transpose()) * 0.5;
    Some(c / c.norm())
}

/// The centre of a conic: the pole of the line at infinity, `C⁻¹ (0, 0, 1)ᵀ`. For the
/// image of a circle this is the centroid of the imaged disc, which differs from the
/// image of the circle's centre under perspective.
pub fn conic_centre(c: &Matrix3<f64>) -> Option<Vector2<f64>> {
    let p = c.try_inverse()? * Vector3::z();
    (p.z.abs() > 1e-300).then(|| Vector2::new(p.x / p.z, p.y / p.z))
}

/// First-order (Sampson) distance, in pixels, of `p` to the conic: `|f| / ‖∇f‖` with
/// `f = p̃ᵀ C p̃`. Exact to second order for points near the curve.
pub fn conic_distance(c: &Matrix3<f64>, p: Vector2<f64>) -> f64 {
    let x = Vector3::new(p.x, p.y, 1.0);
    let f = x.dot(&(c * x));
    let g = 2.0 * (c * x).xy();
    f.abs() / g.norm()
}

/// Unit normal of the conic's level set at `p`, pointing to where `f` grows.
pub fn conic_normal(c: &Matrix3<f64>, p: Vector2<f64>) -> Vector2<f64> {
    let x = Vector3::new(p.x, p.y, 1.0);
    (c * x).xy().normalize()
}

/// The sign convention of [`circle_image`]: `f < 0` inside the imaged disc.
pub fn inside(c: &Matrix3<f64>, p: Vector2<f64>) -> bool {
    let x = Vector3::new(p.x, p.y, 1.0);
    let centre = conic_centre(c).map(|q| Vector3::new(q.x, q.y, 1.0));
    let f = x.dot(&(c * x));
    match centre {
        Some(q) => f * q.dot(&(c * q)) > 0.0,
        None => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Translation3, UnitQuaternion};

    #[test]
    fn projected_circle_points_lie_on_the_conic() {
        let k = Intrinsics::THESIS_6_1;
        let pose = Isometry3::from_parts(
            Translation3::new(0.1, -0.05, 0.9),
            UnitQuaternion::from_euler_angles(0.5, -0.3, 0.2),
        );
        let (c0, r) = (Vector2::new(0.05, -0.02), 0.07);
        let conic = circle_image(&k, &pose, c0, r).unwrap();
        for i in 0..16 {
            let a = i as f64 * 0.4;
            let p = pose * Point3::new(c0.x + r * a.cos(), c0.y + r * a.sin(), 0.0);
            let px = k.normalized_to_pixel(Vector2::new(p.x / p.z, p.y / p.z));
            assert!(conic_distance(&conic, px) < 1e-9);
        }
        let centre = conic_centre(&conic).unwrap();
        assert!(inside(&conic, centre));
        // The imaged disc's centre is not the image of the circle's centre.
        let pc = pose * Point3::new(c0.x, c0.y, 0.0);
        let img = k.normalized_to_pixel(Vector2::new(pc.x / pc.z, pc.y / pc.z));
        assert!((centre - img).norm() > 0.05);
    }
}
