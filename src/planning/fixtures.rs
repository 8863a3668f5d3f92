//! Test fixtures: the two-view configurations of thesis §6.1.1 from their true poses,
//! and random two-view configurations for property tests.

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};

use crate::geometry::{rodrigues, Camera, EulerConvention, Intrinsics};
use crate::planning::HelixVariant;

/// The true reconstruction of one §6.1.1 simulation.
pub struct TwoView {
    pub r_f_i: Matrix3<f64>,
    pub ts_f_i: Vector3<f64>,
    pub n_i: Vector3<f64>,
    /// Normalized initial and goal points of the 0.4 m square.
    pub m_i: Vec<Vector2<f64>>,
    pub m_f: Vec<Vector2<f64>>,
}

/// `target_from_camera` from a translation in metres and ZYZ angles in degrees.
fn pose(t: [f64; 3], zyz_deg: [f64; 3]) -> Isometry3<f64> {
    let r = EulerConvention::Zyz.to_matrix(zyz_deg.map(f64::to_radians));
    let rot = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r));
    Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), rot)
}

/// The two-view data of a simulation: camera poses w.r.t. the target, square of side
/// 0.4 m in z = 0 of the target frame.
pub fn two_view(
    init_t: [f64; 3],
    init_zyz: [f64; 3],
    goal_t: [f64; 3],
    goal_zyz: [f64; 3],
) -> TwoView {
    let t_i = pose(init_t, init_zyz);
    let t_f = pose(goal_t, goal_zyz);
    let i_from_f = t_i.inverse() * t_f;
    let r_f_i = i_from_f.rotation.to_rotation_matrix().into_inner();
    // Plane z = 0 of T: normal e_z in T, n_i = R_iᵀ e_z, d_i = n_iᵀ P for plane points.
    let n_i = t_i.rotation.inverse() * Vector3::z();
    let corners = [(-0.2, -0.2), (0.2, -0.2), (0.2, 0.2), (-0.2, 0.2)];
    let project = |cam: &Isometry3<f64>, p: &Point3<f64>| {
        let c = cam.inverse() * p;
        assert!(c.z > 0.0, "fixture point behind a camera");
        Vector2::new(c.x / c.z, c.y / c.z)
    };
    let pts: Vec<Point3<f64>> = corners
        .iter()
        .map(|(x, y)| Point3::new(*x, *y, 0.0))
        .collect();
    let d_i = n_i.dot(&(t_i.inverse() * pts[0]).coords);
    assert!(d_i > 0.0);
    TwoView {
        r_f_i,
        ts_f_i: i_from_f.translation.vector / d_i,
        n_i,
        m_i: pts.iter().map(|p| project(&t_i, p)).collect(),
        m_f: pts.iter().map(|p| project(&t_f, p)).collect(),
    }
}

/// §6.1.1.1 Simulation I.
pub fn simulation_i() -> TwoView {
    two_view(
        [-0.6, 0.7, -1.0],
        [-35.0, 40.0, 65.0],
        [1.5, 2.8, -3.0],
        [90.0, -50.0, 170.0],
    )
}

/// §6.1.1.2 Simulation II.
pub fn simulation_ii() -> TwoView {
    two_view(
        [-0.4, 0.5, -1.0],
        [-25.0, 30.0, 35.0],
        [0.6, 1.8, -0.1],
        [90.0, -100.0, 20.0],
    )
}

/// The camera of (6.1), 640×480, no distortion.
pub fn camera_6_1() -> Camera {
    Camera::vga(Intrinsics::THESIS_6_1)
}

/// A random configuration: `R_f^i` with angle in `angle`, `ts_f^i` in the unit cube, a
/// unit normal facing the camera (`n_z ≥ 0.3` before normalization), and a variant.
pub fn configuration(
    angle: std::ops::Range<f64>,
) -> impl proptest::strategy::Strategy<Value = (Matrix3<f64>, Vector3<f64>, Vector3<f64>, HelixVariant)>
{
    use proptest::prelude::*;
    let v3 =
        || (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64).prop_map(|(a, b, c)| Vector3::new(a, b, c));
    (
        v3(),
        angle,
        v3(),
        (-0.5..0.5f64, -0.5..0.5f64, 0.3..1.0f64),
        0..4usize,
    )
        .prop_filter_map("axis too short", |(axis, theta, ts, (nx, ny, nz), k)| {
            if axis.norm() < 0.1 {
                return None;
            }
            let r = rodrigues(&axis.normalize(), theta);
            let n = Vector3::new(nx, ny, nz).normalize();
            Some((r, ts, n, HelixVariant::ALL[k]))
        })
}
