//! Absolute orientation: the rigid motion that best maps one set of 3D points onto
//! another in the least-squares sense (Kabsch; Arun, Huang, Blostein 1987), with the
//! reflection case excluded (Umeyama 1991).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// The rigid motion `b_from_a` minimizing `Σ |b_i − b_from_a · a_i|²`, or `None` when
/// the points are fewer than three, of unequal counts, or collinear (the rotation about
/// their line is then free).
pub fn rigid_alignment(a: &[Point3<f64>], b: &[Point3<f64>]) -> Option<Isometry3<f64>> {
    if a.len() != b.len() || a.len() < 3 {
        return None;
    }
    let n = a.len() as f64;
    let ca = a.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
    let cb = b.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
    let mut h = Matrix3::zeros();
    for (p, q) in a.iter().zip(b) {
        h += (p.coords - ca) * (q.coords - cb).transpose();
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let s = svd.singular_values;
    // Collinear (or coincident) points: the second singular value vanishes.
    if s.max() <= 0.0 || s.iter().filter(|&&x| x > 1e-12 * s.max()).count() < 2 {
        return None;
    }
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = cb - rotation * ca;
    Some(Isometry3::from_parts(Translation3::from(t), rotation))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn recovers_a_random_motion(
            axis in prop::array::uniform3(-1.0f64..1.0),
            angle in 0.0f64..3.1,
            t in prop::array::uniform3(-2.0f64..2.0),
            pts in prop::collection::vec(prop::array::uniform3(-1.0f64..1.0), 3..10),
        ) {
            let axis = Vector3::from(axis);
            prop_assume!(axis.norm() > 0.1);
            let motion = Isometry3::new(Vector3::from(t), axis.normalize() * angle);
            let a: Vec<Point3<f64>> = pts.iter().map(|p| Point3::from(*p)).collect();
            // Keep sets that span a plane at least.
            let spread = (a[1] - a[0]).cross(&(a[2] - a[0])).norm();
            prop_assume!(spread > 1e-2);
            let b: Vec<Point3<f64>> = a.iter().map(|p| motion * p).collect();
            let found = rigid_alignment(&a, &b).unwrap();
            let err = (found.inverse() * motion).to_homogeneous() - Matrix3::identity().to_homogeneous();
            prop_assert!(err.norm() < 1e-9, "error {}", err.norm());
        }
    }

    #[test]
    fn collinear_points_have_no_alignment() {
        let a: Vec<Point3<f64>> = (0..4).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        assert!(rigid_alignment(&a, &a).is_none());
        assert!(rigid_alignment(&a[..2], &a[..2]).is_none());
    }
}
