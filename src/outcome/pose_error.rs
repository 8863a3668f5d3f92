//! The final pose error of a run, thesis (6.6)–(6.7).

use nalgebra::Isometry3;
use serde::Serialize;

use crate::geometry::{rotation_angle, EulerConvention};

/// Final pose error, thesis (6.6)–(6.7), camera w.r.t. the target frame.
#[derive(Debug, Clone, Serialize)]
pub struct FinalError {
    /// `e_p = t_goal − t_reached` (mm), in the target frame.
    pub translation_mm: [f64; 3],
    /// The rotation error per axis (deg): the rotation vector `θu` of
    /// `R_goal R_reachedᵀ` (the turn that takes the reached attitude to the goal's),
    /// in the target frame like `translation_mm`. Defined for every pair of attitudes.
    pub rotation_deg: [f64; 3],
    /// `e_a = φ_goal − φ_reached` (deg) of (6.7) in `euler`, each wrapped to
    /// (−180, 180]; `None` when either attitude is within [`EULER_SINGULAR_DEG`] of the
    /// convention's singularity (`zyz`: θ = 0 or 180°, a head-on view; `rpy`: θ = ±90°),
    /// where φ and ψ are not separately defined and their differences mean nothing.
    pub euler_difference_deg: Option<[f64; 3]>,
    /// The convention of `euler_difference_deg` (the goal pose's).
    pub euler: String,
    pub translation_norm_mm: f64,
    /// Angle of the relative rotation `R_goalᵀ R_reached` (deg): the norm of
    /// `rotation_deg`.
    pub rotation_angle_deg: f64,
}

/// How near (deg) the middle Euler angle may come to the convention's singularity
/// before the Euler differences are reported as undefined.
pub const EULER_SINGULAR_DEG: f64 = 0.1;

/// Distance (deg) of the middle angle `θ` from the singularity of `euler`.
fn from_singularity(euler: EulerConvention, angles: &[f64; 3]) -> f64 {
    let theta = angles[1].to_degrees();
    match euler {
        EulerConvention::Zyz => theta.abs().min((180.0 - theta.abs()).abs()),
        EulerConvention::Rpy => (90.0 - theta.abs()).abs(),
    }
}

/// Thesis (6.6)–(6.7) for camera poses w.r.t. the target, with the rotation error as a
/// rotation vector besides the Euler differences.
pub fn final_error(
    goal: &Isometry3<f64>,
    reached: &Isometry3<f64>,
    euler: EulerConvention,
) -> FinalError {
    let ep = (goal.translation.vector - reached.translation.vector) * 1000.0;
    let rg = goal.rotation.to_rotation_matrix().into_inner();
    let rr = reached.rotation.to_rotation_matrix().into_inner();
    let ag = euler.from_matrix(&rg);
    let ar = euler.from_matrix(&rr);
    let singular =
        from_singularity(euler, &ag).min(from_singularity(euler, &ar)) < EULER_SINGULAR_DEG;
    let ea = [0, 1, 2].map(|i| crate::geometry::euler::wrap_angle(ag[i] - ar[i]).to_degrees());
    let theta_u =
        (goal.rotation * reached.rotation.inverse()).scaled_axis() * 180.0 / std::f64::consts::PI;
    FinalError {
        translation_mm: [ep.x, ep.y, ep.z],
        rotation_deg: [theta_u.x, theta_u.y, theta_u.z],
        euler_difference_deg: (!singular).then_some(ea),
        euler: euler.name().to_owned(),
        translation_norm_mm: ep.norm(),
        rotation_angle_deg: rotation_angle(&(rg.transpose() * rr)).to_degrees(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    /// A head-on goal (`zyz` θ = 0) reached within a thousandth of a degree: the Euler
    /// differences are undefined (they would read about ±109°), the rotation vector is
    /// the small turn itself.
    #[test]
    fn a_head_on_goal_has_a_rotation_vector_and_no_euler_difference() {
        let goal = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, -0.5),
            UnitQuaternion::identity(),
        );
        let turn = UnitQuaternion::from_scaled_axis(Vector3::new(1e-5, -2e-5, 0.5e-5));
        let reached = Isometry3::from_parts(goal.translation, turn.inverse() * goal.rotation);
        let e = final_error(&goal, &reached, EulerConvention::Zyz);
        assert!(e.euler_difference_deg.is_none(), "{e:?}");
        let want = Vector3::new(1e-5, -2e-5, 0.5e-5) * 180.0 / std::f64::consts::PI;
        for k in 0..3 {
            assert!((e.rotation_deg[k] - want[k]).abs() < 1e-12, "{e:?}");
        }
        let norm = Vector3::from(e.rotation_deg).norm();
        assert!((norm - e.rotation_angle_deg).abs() < 1e-9);
    }

    /// Away from the singularity both are given; for small errors they agree with the
    /// angle, and the rotation vector's norm is the rotation angle for any error.
    #[test]
    fn away_from_the_singularity_both_errors_are_given() {
        let goal = Isometry3::from_parts(
            Translation3::new(0.1, 0.2, -0.6),
            UnitQuaternion::from_euler_angles(0.4, -0.3, 1.1),
        );
        for axis in [Vector3::new(0.3, -0.2, 0.9), Vector3::new(-1.0, 0.5, 0.1)] {
            for angle in [1e-4, 0.2, 2.5] {
                let turn = UnitQuaternion::from_scaled_axis(axis.normalize() * angle);
                let reached =
                    Isometry3::from_parts(goal.translation, turn.inverse() * goal.rotation);
                let e = final_error(&goal, &reached, EulerConvention::Zyz);
                assert!(e.euler_difference_deg.is_some());
                let v = Vector3::from(e.rotation_deg);
                assert!((v.norm() - angle.to_degrees()).abs() < 1e-9);
                assert!((v.norm() - e.rotation_angle_deg).abs() < 1e-9);
                assert!((v.normalize() - axis.normalize()).norm() < 1e-9);
            }
        }
    }
}
