//! Synthetic two-view scenes for the tests: camera poses around a target, projection
//! with the thesis' K of §6.1, and the ground-truth decomposition of a plane.
//!
//! Frames follow ARCHITECTURE.md ("Frames and naming"): poses are `target_from_camera`, the camera looks along
//! +z of the target, planar targets lie in z = 0 of T.

use nalgebra::{
    Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::decomposition::Decomposition;
use crate::geometry::{rodrigues, Camera, EulerConvention, Intrinsics};

/// K of thesis (6.1).
pub fn k61() -> Intrinsics {
    Intrinsics::THESIS_6_1
}

/// A 640 × 480 camera with K of (6.1), no distortion.
pub fn camera() -> Camera {
    Camera {
        intrinsics: k61(),
        width: 640,
        height: 480,
        distortion: None,
    }
}

/// `target_from_camera` of a camera at `eye` looking at `at`, rolled by `roll` about its
/// optical axis (OpenCV axes: z forward, y down).
pub fn look_at(eye: Vector3<f64>, at: Vector3<f64>, roll: f64) -> Isometry3<f64> {
    let z = (at - eye).normalize();
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x0 = helper.cross(&z).normalize();
    let y0 = z.cross(&x0);
    let r = Matrix3::from_columns(&[x0, y0, z]) * rodrigues(&Vector3::z(), roll);
    pose(r, eye)
}

/// `target_from_camera` from a rotation matrix and the camera centre in T.
pub fn pose(r: Matrix3<f64>, t: Vector3<f64>) -> Isometry3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Isometry3::from_parts(Translation3::from(t), q)
}

/// Thesis §6.1.1 pose: translation and ZYZ angles in degrees.
pub fn zyz_pose(t: [f64; 3], deg: [f64; 3]) -> Isometry3<f64> {
    pose(
        EulerConvention::Zyz.to_matrix(deg.map(f64::to_radians)),
        Vector3::from(t),
    )
}

/// A random camera on the −z side of the target: polar angle from −z up to
/// `max_polar_deg`, distance in `dist`, looking near the origin with a random roll.
pub fn random_view(rng: &mut ChaCha8Rng, dist: (f64, f64), max_polar_deg: f64) -> Isometry3<f64> {
    let polar = rng.random_range(0.0..max_polar_deg.to_radians());
    let az = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let d = rng.random_range(dist.0..dist.1);
    let eye = Vector3::new(polar.sin() * az.cos(), polar.sin() * az.sin(), -polar.cos()) * d;
    let at = Vector3::new(
        rng.random_range(-0.05..0.05),
        rng.random_range(-0.05..0.05),
        rng.random_range(-0.05..0.05),
    );
    look_at(
        eye,
        at,
        rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    )
}

/// Pixels of the target points, or None if a point is behind the camera (depth below
/// 5 cm) or outside the image.
pub fn project_all(
    target_from_camera: &Isometry3<f64>,
    pts: &[Point3<f64>],
) -> Option<Vec<Vector2<f64>>> {
    let cam = camera();
    let inv = target_from_camera.inverse();
    pts.iter()
        .map(|x| {
            let pc = inv * x;
            if pc.z < 0.05 {
                return None;
            }
            let p = cam.project(&pc)?;
            cam.contains(p).then_some(p)
        })
        .collect()
}

/// Pixels with i.i.d. Gaussian noise of standard deviation `sigma` px on each coordinate.
pub fn noisy(rng: &mut ChaCha8Rng, p: &[Vector2<f64>], sigma: f64) -> Vec<Vector2<f64>> {
    let n = Normal::new(0.0, sigma).expect("valid σ");
    p.iter()
        .map(|q| q + Vector2::new(n.sample(rng), n.sample(rng)))
        .collect()
}

/// The true `{R_i^f, ts_i^f, n_i}` of the plane with normal `normal_t` through `point_t`
/// (both in T) between the cameras `target_from_ci`, `target_from_cf`.
pub fn plane_truth(
    target_from_ci: &Isometry3<f64>,
    target_from_cf: &Isometry3<f64>,
    normal_t: Vector3<f64>,
    point_t: Point3<f64>,
) -> Decomposition {
    let goal_from_initial = target_from_cf.inverse() * target_from_ci;
    let r_ci = target_from_ci.rotation.to_rotation_matrix().into_inner();
    let c_i = target_from_ci.translation.vector;
    let nu = normal_t.normalize();
    let mut d = nu.dot(&(point_t.coords - c_i));
    let mut n = r_ci.transpose() * nu;
    if d < 0.0 {
        d = -d;
        n = -n;
    }
    Decomposition {
        rotation_goal_from_initial: goal_from_initial.rotation.to_rotation_matrix().into_inner(),
        ts_goal_from_initial: goal_from_initial.translation.vector / d,
        normal_initial: n,
    }
}

/// Random planar target of `n` points in the 0.4 m square of z = 0, at least 4 cm apart.
pub fn random_planar_target(rng: &mut ChaCha8Rng, n: usize) -> Vec<Point3<f64>> {
    let mut pts: Vec<Point3<f64>> = Vec::with_capacity(n);
    while pts.len() < n {
        let p = Point3::new(
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
            0.0,
        );
        if pts.iter().all(|q| (q - p).norm() >= 0.04) {
            pts.push(p);
        }
    }
    pts
}

/// A planar target seen from the initial, goal and auxiliary cameras.
#[derive(Debug, Clone)]
pub struct PlanarConfig {
    /// Target points in T (z = 0).
    pub points: Vec<Point3<f64>>,
    /// `target_from_camera` of the initial, goal and auxiliary cameras.
    pub views: [Isometry3<f64>; 3],
    /// Exact pixels in the three views.
    pub pixels: [Vec<Vector2<f64>>; 3],
}

impl PlanarConfig {
    /// Ground truth of (I_i, I_f) (`which = 1`) or (I_i, I_a) (`which = 2`).
    pub fn truth(&self, which: usize) -> Decomposition {
        plane_truth(
            &self.views[0],
            &self.views[which],
            Vector3::z(),
            Point3::origin(),
        )
    }

    /// True `Z_i^j / d_i` of every point.
    pub fn scaled_depths_initial(&self) -> Vec<f64> {
        let inv = self.views[0].inverse();
        let d = -self.views[0].translation.vector.z;
        self.points.iter().map(|x| (inv * x).z / d).collect()
    }
}

/// A random planar configuration with 4–10 points, every point visible in the three
/// views (640 × 480, K of (6.1)); views are redrawn until that holds. Returns the
/// configuration and the number of redrawn (infeasible) views.
pub fn random_planar_config(rng: &mut ChaCha8Rng) -> (PlanarConfig, usize) {
    let n = rng.random_range(4..=10);
    let points = random_planar_target(rng, n);
    let mut redrawn = 0;
    let mut view = |rng: &mut ChaCha8Rng| loop {
        let v = random_view(rng, (0.5, 1.5), 60.0);
        if let Some(p) = project_all(&v, &points) {
            return (v, p);
        }
        redrawn += 1;
    };
    let (vi, pi) = view(rng);
    let (vf, pf) = view(rng);
    let (va, pa) = view(rng);
    (
        PlanarConfig {
            points,
            views: [vi, vf, va],
            pixels: [pi, pf, pa],
        },
        redrawn,
    )
}
