//! The planned image trajectories of §4.3, (4.42)–(4.43), and their time derivatives.

use nalgebra::{DVector, Isometry3, Vector2, Vector3};

use nalgebra::Matrix3;

use super::{QuinticTimeLaw, ReferencePath};
use crate::geometry::homogeneous;

/// A planned scaled camera motion seen through the plane of the features: the reference
/// Euclidean homography `H_d(s)` mapping `m̃_i` to the planned `m̃_d(s)` up to scale, and
/// its derivative. Implemented by the §4.3 helix ([`ReferencePath`], (4.49)) and the
/// §5.1.3.2 coaxial helix ([`super::coaxial_helix::CoaxialPath`], (5.13)).
pub trait HomographyPath {
    /// `H_d(s)`.
    fn homography(&self, s: f64) -> Matrix3<f64>;
    /// `dH_d/ds`.
    fn homography_derivative(&self, s: f64) -> Matrix3<f64>;
    /// The planned camera pose at `s` as `initial_from_planned`, its translation in
    /// units of `d_i` (the distance of the initial camera from the features' plane).
    fn scaled_pose(&self, s: f64) -> Isometry3<f64>;
    /// The planned scaled motion `(R_d(s), ts_d(s))`: the planned camera's orientation
    /// and origin in `C_i` (the origin in units of `d_i`).
    fn motion(&self, s: f64) -> (Matrix3<f64>, Vector3<f64>);
    /// `(dR_d/ds, dts_d/ds)`.
    fn motion_derivative(&self, s: f64) -> (Matrix3<f64>, Vector3<f64>);
}

impl HomographyPath for ReferencePath {
    fn homography(&self, s: f64) -> Matrix3<f64> {
        ReferencePath::homography(self, s)
    }
    fn homography_derivative(&self, s: f64) -> Matrix3<f64> {
        ReferencePath::homography_derivative(self, s)
    }
    fn scaled_pose(&self, s: f64) -> Isometry3<f64> {
        ReferencePath::scaled_pose(self, s)
    }
    fn motion(&self, s: f64) -> (Matrix3<f64>, Vector3<f64>) {
        (self.rotation(s), self.translation(s))
    }
    fn motion_derivative(&self, s: f64) -> (Matrix3<f64>, Vector3<f64>) {
        (self.rotation_derivative(s), self.translation_derivative(s))
    }
}

/// A complete off-line plan: the reference path, the time law and the initial image
/// points. Eq. (4.43): `m̃_d(t) ∝ H_d(s(t)) m̃_i` for each point of the features'
/// plane.
///
/// Points off that plane (a non-planar target, thesis §3.3.1.1, whose path is planned
/// with the virtual plane's `n_i` and `d_i`) carry their scaled depths `ζ = Z_i / d_i`
/// ([`Self::with_scaled_depths`]): the scaled point `ζ m̃_i` in `C_i` is seen from the
/// planned camera at `q = R_dᵀ (ζ m̃_i − ts_d)` (the rigid motion of (3.16) without the
/// plane), which is `ζ H_d m̃_i` for a point of the plane (`n_iᵀ ζ m̃_i = 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct ImagePlan<P = ReferencePath> {
    /// The reference motion and homography `H_d(s)`.
    pub path: P,
    /// The time law `s(t)`.
    pub time_law: QuinticTimeLaw,
    /// Homogeneous normalized initial points `m̃_i = [x, y, 1]`.
    pub initial_points: Vec<Vector3<f64>>,
    /// The points' scaled depths `ζ_j = Z_j / d_i` when they are not all on the
    /// features' plane; `None`: every point on it.
    pub scaled_depths: Option<Vec<f64>>,
}

impl<P: HomographyPath> ImagePlan<P> {
    /// A plan through the normalized initial points `m_i` (non-homogeneous).
    pub fn new(path: P, time_law: QuinticTimeLaw, m_i: &[Vector2<f64>]) -> Self {
        Self {
            path,
            time_law,
            initial_points: m_i.iter().map(|m| homogeneous(*m)).collect(),
            scaled_depths: None,
        }
    }

    /// The plan of points at the scaled depths `zeta` (one per point, `ζ_j = Z_j / d_i`
    /// in `C_i`), on the features' plane or off it.
    pub fn with_scaled_depths(mut self, zeta: &[f64]) -> Self {
        debug_assert_eq!(zeta.len(), self.initial_points.len());
        self.scaled_depths = Some(zeta.to_vec());
        self
    }

    /// `q_j(s)` and `dq_j/ds` of every point: `H_d m̃_i` on the plane (up to the
    /// point's scale), `R_dᵀ (ζ m̃_i − ts_d)` off it.
    fn mapped_with_derivative(
        &self,
        s: f64,
    ) -> impl Iterator<Item = (Vector3<f64>, Vector3<f64>)> + '_ {
        let zeta = self.scaled_depths.as_deref().unwrap_or_default();
        let map = match self.scaled_depths {
            None => PointMap::Plane(self.path.homography(s), self.path.homography_derivative(s)),
            Some(_) => {
                let (r, ts) = self.path.motion(s);
                let (dr, dts) = self.path.motion_derivative(s);
                PointMap::Off(r.transpose(), ts, dr.transpose(), r.transpose() * dts)
            }
        };
        self.initial_points
            .iter()
            .enumerate()
            .map(move |(j, m)| match &map {
                PointMap::Plane(h, dh) => (h * m, dh * m),
                PointMap::Off(rt, ts, drt, rt_dts) => {
                    let p = m * zeta[j] - ts;
                    (rt * p, drt * p - rt_dts)
                }
            })
    }

    /// Number of feature points `n`.
    pub fn point_count(&self) -> usize {
        self.initial_points.len()
    }

    /// The planning time `t_f` in seconds.
    pub fn duration(&self) -> f64 {
        self.time_law.duration()
    }

    /// `q = H_d(s) m̃_i` for every point (off the plane: `R_dᵀ (ζ m̃_i − ts_d)`).
    fn mapped(&self, s: f64) -> impl Iterator<Item = Vector3<f64>> + '_ {
        let zeta = self.scaled_depths.as_deref().unwrap_or_default();
        let map = match self.scaled_depths {
            None => Ok(self.path.homography(s)),
            Some(_) => {
                let (r, ts) = self.path.motion(s);
                Err((r.transpose(), ts))
            }
        };
        self.initial_points
            .iter()
            .enumerate()
            .map(move |(j, m)| match &map {
                Ok(h) => h * m,
                Err((rt, ts)) => rt * (m * zeta[j] - ts),
            })
    }

    /// Eq. (4.43): the planned normalized points `m_d(t)`, the perspective division of
    /// `H_d(s(t)) m̃_i`. For a point behind the planned camera (see
    /// [`Self::depth_ratios`]) this is the mirrored projection.
    pub fn features(&self, t: f64) -> Vec<Vector2<f64>> {
        self.mapped(self.time_law.s(t))
            .map(|q| Vector2::new(q.x / q.z, q.y / q.z))
            .collect()
    }

    /// `ṁ_d(t) = ṡ(t) d/ds [q_xy / q_z]` with `q = H_d(s) m̃_i`, `q' = H_d'(s) m̃_i`:
    /// `d/ds (q_x/q_z) = (q'_x q_z − q_x q'_z) / q_z²` (same for y). Exact; zero at
    /// `t = 0` and `t = t_f` where `ṡ = 0`.
    pub fn feature_velocities(&self, t: f64) -> Vec<Vector2<f64>> {
        let s = self.time_law.s(t);
        let s_dot = self.time_law.s_dot(t);
        self.mapped_with_derivative(s)
            .map(|(q, dq)| {
                let z2 = q.z * q.z;
                Vector2::new(dq.x * q.z - q.x * dq.z, dq.y * q.z - q.y * dq.z) * (s_dot / z2)
            })
            .collect()
    }

    /// `Z_d / Z_i = (H_d(s(t)) m̃_i)_3` for every point: the planned depth over the
    /// initial depth. From (3.16) applied to the planned view: a plane point
    /// `P_i = Z_i m̃_i` has `P_d = R_dᵀ(P_i − d_i ts_d) = Z_i H_d m̃_i` (using
    /// `n_iᵀP_i = d_i`), so the third component of `H_d m̃_i` is `Z_d / Z_i`. Positive
    /// means the point is in front of the planned camera. Off the plane,
    /// `q_z = Z_d / d_i`, so the ratio is `q_z / ζ`.
    pub fn depth_ratios(&self, t: f64) -> Vec<f64> {
        let q = self.mapped(self.time_law.s(t));
        match &self.scaled_depths {
            None => q.map(|q| q.z).collect(),
            Some(zeta) => q.zip(zeta).map(|(q, z)| q.z / z).collect(),
        }
    }

    /// Eq. (4.42): `x_d(t) = [m_d1ᵀ … m_dnᵀ]ᵀ ∈ ℝ^{2n}`.
    pub fn x_d(&self, t: f64) -> DVector<f64> {
        stack(&self.features(t))
    }

    /// `ẋ_d(t)`, stacked like (4.42).
    pub fn x_d_dot(&self, t: f64) -> DVector<f64> {
        stack(&self.feature_velocities(t))
    }
}

/// How [`ImagePlan`] maps a point at one `s`: the homography and its derivative (points
/// of the plane), or `R_dᵀ`, `ts_d`, `dR_dᵀ/ds`, `R_dᵀ dts_d/ds` (points at their depths).
enum PointMap {
    Plane(Matrix3<f64>, Matrix3<f64>),
    Off(Matrix3<f64>, Vector3<f64>, Matrix3<f64>, Vector3<f64>),
}

fn stack(points: &[Vector2<f64>]) -> DVector<f64> {
    DVector::from_iterator(points.len() * 2, points.iter().flat_map(|p| [p.x, p.y]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::fixtures::{configuration, simulation_i, simulation_ii};
    use crate::planning::HelixVariant;
    use nalgebra::Point3;
    use proptest::prelude::*;

    fn plan(sim: &crate::planning::fixtures::TwoView, v: HelixVariant, tf: f64) -> ImagePlan {
        let path = ReferencePath::new(&sim.r_f_i, &sim.ts_f_i, &sim.n_i, v);
        ImagePlan::new(path, QuinticTimeLaw::new(tf).unwrap(), &sim.m_i)
    }

    #[test]
    fn planned_points_join_the_true_initial_and_goal_images() {
        for sim in [simulation_i(), simulation_ii()] {
            for v in HelixVariant::ALL {
                let p = plan(&sim, v, 12.0);
                for (a, b) in p.features(0.0).iter().zip(&sim.m_i) {
                    assert!((a - b).norm() < 1e-15);
                }
                for (a, b) in p.features(12.0).iter().zip(&sim.m_f) {
                    assert!((a - b).norm() < 1e-12, "{v}: {a} vs {b}");
                }
                let x0 = p.x_d(0.0);
                assert_eq!(x0.len(), 2 * sim.m_i.len());
                assert_eq!((x0[2], x0[3]), (sim.m_i[1].x, sim.m_i[1].y));
            }
        }
    }

    #[test]
    fn reference_velocity_vanishes_at_both_ends() {
        let sim = simulation_i();
        for v in HelixVariant::ALL {
            let p = plan(&sim, v, 10.0);
            assert_eq!(p.x_d_dot(0.0).norm(), 0.0);
            assert_eq!(p.x_d_dot(10.0).norm(), 0.0);
            assert!(p.x_d_dot(5.0).norm() > 1e-3);
        }
    }

    /// The planned points and depth ratios equal those of the 3D plane points seen from
    /// the planned scaled camera pose (an independent check of (4.49) and of (3.16)).
    #[test]
    fn depth_ratios_and_points_match_the_planned_camera() {
        let sim = simulation_ii();
        for v in HelixVariant::ALL {
            let p = plan(&sim, v, 10.0);
            for k in 0..=10 {
                let t = k as f64;
                let s = p.time_law.s(t);
                let cam = p.path.scaled_pose(s);
                let ratios = p.depth_ratios(t);
                let features = p.features(t);
                for (j, m) in p.initial_points.iter().enumerate() {
                    // Scaled units: d_i = 1, so Z_i = 1 / (n_iᵀ m̃_i).
                    let z_i = 1.0 / sim.n_i.dot(m);
                    let pd = cam.inverse() * Point3::from(m * z_i);
                    assert!((pd.z / z_i - ratios[j]).abs() < 1e-12, "{v} t={t}");
                    if pd.z.abs() > 1e-6 {
                        let md = Vector2::new(pd.x / pd.z, pd.y / pd.z);
                        assert!((md - features[j]).norm() < 1e-9 * (1.0 + md.norm()));
                    }
                }
            }
        }
    }

    /// Points off the plane, at their own scaled depths: at every time they are the
    /// projections of the 3D points `ζ m̃_i` seen from the planned scaled camera, they
    /// end on their goal images, and points of the plane given their depths follow the
    /// homography's trajectories.
    #[test]
    fn points_at_their_own_depths_follow_the_planned_camera() {
        let sim = simulation_ii();
        // Points in front of and behind the plane along the initial rays.
        let zeta: Vec<f64> = sim
            .m_i
            .iter()
            .enumerate()
            .map(|(j, m)| (1.0 + 0.3 * (j as f64 - 1.5)) / sim.n_i.dot(&homogeneous(*m)))
            .collect();
        let on_plane: Vec<f64> = sim
            .m_i
            .iter()
            .map(|m| 1.0 / sim.n_i.dot(&homogeneous(*m)))
            .collect();
        // C_f in C_i: R_f^i, ts_f^i; a scaled point P in C_i is R_f^iᵀ (P − ts_f^i) in C_f.
        let goal: Vec<Vector2<f64>> = sim
            .m_i
            .iter()
            .zip(&zeta)
            .map(|(m, z)| {
                let q = sim.r_f_i.transpose() * (homogeneous(*m) * *z - sim.ts_f_i);
                Vector2::new(q.x / q.z, q.y / q.z)
            })
            .collect();
        for v in HelixVariant::ALL {
            let p = plan(&sim, v, 10.0).with_scaled_depths(&zeta);
            for (a, b) in p.features(10.0).iter().zip(&goal) {
                assert!((a - b).norm() < 1e-12, "{v}: {a} vs {b}");
            }
            for (a, b) in p.features(0.0).iter().zip(&sim.m_i) {
                assert!((a - b).norm() < 1e-15);
            }
            for k in 0..=10 {
                let t = k as f64;
                let cam = p.path.scaled_pose(p.time_law.s(t));
                let (ratios, features) = (p.depth_ratios(t), p.features(t));
                for (j, m) in p.initial_points.iter().enumerate() {
                    let pd = cam.inverse() * Point3::from(m * zeta[j]);
                    assert!((pd.z / zeta[j] - ratios[j]).abs() < 1e-12, "{v} t={t}");
                    let md = Vector2::new(pd.x / pd.z, pd.y / pd.z);
                    assert!((md - features[j]).norm() < 1e-9 * (1.0 + md.norm()));
                }
                let flat = plan(&sim, v, 10.0);
                let at_depths = plan(&sim, v, 10.0).with_scaled_depths(&on_plane);
                for (a, b) in flat.features(t).iter().zip(at_depths.features(t)) {
                    assert!((a - b).norm() < 1e-12, "{v} t={t}");
                }
                for (a, b) in flat.x_d_dot(t).iter().zip(at_depths.x_d_dot(t).iter()) {
                    assert!(
                        (a - b).abs() < 1e-11 * (1.0 + a.abs()),
                        "{v} t={t}: {a} vs {b}"
                    );
                }
            }
            // The velocities off the plane against finite differences.
            let h = 1e-6;
            for t in [2.5, 5.0, 7.5] {
                let fd = (p.x_d(t + h) - p.x_d(t - h)) / (2.0 * h);
                assert!((fd - p.x_d_dot(t)).norm() < 1e-6, "{v} t={t}");
            }
        }
    }

    proptest! {
        #[test]
        fn feature_velocities_match_finite_differences(
            (r, ts, n, v) in configuration(0.05..std::f64::consts::PI),
            frac in 0.0..1.0f64,
            tf in 1.0..20.0f64,
            pts in proptest::collection::vec((-0.5..0.5f64, -0.5..0.5f64), 1..6),
        ) {
            let m_i: Vec<Vector2<f64>> = pts.iter().map(|(x, y)| Vector2::new(*x, *y)).collect();
            let p = ImagePlan::new(ReferencePath::new(&r, &ts, &n, v), QuinticTimeLaw::new(tf).unwrap(), &m_i);
            let t = frac * tf;
            let h = 1e-6 * tf;
            let z = p.depth_ratios(t);
            let (zp, zm) = (p.depth_ratios(t + h), p.depth_ratios(t - h));
            // Stay away from points crossing the plane at infinity of the planned view
            // (skipped rather than rejected: they are common with random normals).
            if !z.iter().chain(&zp).chain(&zm).all(|q| q.abs() > 0.05) {
                return Ok(());
            }
            let fd = (p.x_d(t + h) - p.x_d(t - h)) / (2.0 * h);
            let exact = p.x_d_dot(t);
            // Relative: near-grazing points move fast, and the O(h²) error grows with them.
            let scale = 1.0 + exact.norm() + p.x_d(t).norm() / tf;
            prop_assert!((&fd - &exact).norm() < 1e-5 * scale, "fd {fd} exact {exact}");
        }
    }
}
