//! The variable-radius helix about an arbitrary axis of thesis §5.1.3.2 (steps i–vi,
//! (5.13)–(5.17), Fig. 5.4), its reference homography, and the checks of the planned
//! motion against the singular planes of Fig. 5.5.
//!
//! Everything is in the initial camera frame `C_i`, translations in units of the
//! distance `d_i` of `C_i` from the plane `π_r` of the reference quadrangle.
//!
//! Step iii as printed (`r_i = |τ⊥ ∧ n_i|`, `r_f = |τ⊥ ∧ n_f|`) is the distance of the
//! *other* camera centre from each axial plane, which equals the distance from the axis
//! only when `π_i ⟂ π_f`; with it the helix does not start at `C_i` (see the test
//! `printed_radii_miss_the_cameras`). Here the axis point `A` (closest to `C_i`) is the
//! intersection of the two axial planes, `r_i = |A|`, `r_f = |τ⊥ − A|`, and `α` is the
//! signed angle from `C_i` to `C_f` about `u_l` (the same as (5.15) up to its sign).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::{HomographyPath, PlanningError, ReferenceRotation};

/// Below this `‖n_i ∧ n_f‖` (or rotation angle, radius) the axis is not defined.
pub const AXIS_TOL: f64 = 1e-9;

/// Which axis the helix turns about (§6.1.2.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HelixAxisChoice {
    /// The target's symmetry axis `L_s` (the thesis' default).
    #[default]
    Target,
    /// The instantaneous rotation (screw) axis `L_a` of the motion `C_i → C_f`, as in §4.3.
    Instantaneous,
}

impl HelixAxisChoice {
    pub fn name(self) -> &'static str {
        match self {
            HelixAxisChoice::Target => "target",
            HelixAxisChoice::Instantaneous => "instantaneous",
        }
    }
}

/// A line in `C_i`: a point on it and a unit direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisLine {
    /// The point of the line closest to `C_i` (the origin).
    pub point: Vector3<f64>,
    /// Unit direction `u_l`.
    pub direction: Vector3<f64>,
}

impl AxisLine {
    /// A line through `point` along `direction`, re-anchored at its point closest to `C_i`.
    pub fn new(point: Vector3<f64>, direction: Vector3<f64>) -> Result<Self, PlanningError> {
        let n = direction.norm();
        if n.is_nan() || n <= AXIS_TOL || !point.iter().all(|x| x.is_finite()) {
            return Err(PlanningError::DegenerateAxis(
                "the direction is zero or the point is not finite".into(),
            ));
        }
        let u = direction / n;
        Ok(Self {
            point: point - u * u.dot(&point),
            direction: u,
        })
    }

    /// Steps i–ii: the axis as the intersection of the plane `π_i` through `C_i` with
    /// normal `n_i` and the plane `π_f` through `C_f = ts_f^i` with normal `n_f` (both in
    /// `C_i`; `n = Kᵀl/‖Kᵀl‖` from the imaged axes). `u_l = n_i ∧ n_f / ‖n_i ∧ n_f‖`.
    pub fn from_axial_planes(
        n_i: &Vector3<f64>,
        n_f: &Vector3<f64>,
        ts_f_i: &Vector3<f64>,
    ) -> Result<Self, PlanningError> {
        let cross = n_i.cross(n_f);
        let s = cross.norm();
        if s.is_nan() || s <= 1e-6 {
            return Err(PlanningError::DegenerateAxis(format!(
                "the planes through the axis and the two camera centres coincide (|n_i ∧ n_f| = {s:.1e}): the cameras lie in one axial plane"
            )));
        }
        let u = cross / s;
        // A = μ (u ∧ n_i) with n_fᵀ(A − ts) = 0; n_fᵀ(u ∧ n_i) = uᵀ(n_i ∧ n_f) = s.
        let d_i = u.cross(n_i);
        let mu = n_f.dot(ts_f_i) / n_f.dot(&d_i);
        Self::new(d_i * mu, u)
    }

    /// The instantaneous rotation (screw) axis of `C_f = R_f^i C + ts_f^i`: direction `u`
    /// of `R_f^i`, point `A ⟂ u` with `(I − R) A = ts⊥`.
    pub fn screw_axis(r_f_i: &Matrix3<f64>, ts_f_i: &Vector3<f64>) -> Result<Self, PlanningError> {
        let rot = ReferenceRotation::new(r_f_i, false);
        let Some(u) = rot.axis().filter(|_| rot.angle() > AXIS_TOL) else {
            return Err(PlanningError::DegenerateAxis(
                "the motion has no rotation, so no instantaneous rotation axis".into(),
            ));
        };
        let ts_perp = ts_f_i - u * u.dot(ts_f_i);
        let m = Matrix3::identity() - r_f_i + u * u.transpose();
        let a = m
            .try_inverse()
            .ok_or_else(|| PlanningError::DegenerateAxis("I − R + uuᵀ is singular".into()))?
            * ts_perp;
        Self::new(a, u)
    }
}

/// The helix (5.17) in the frame `F_h` of step v, mapped to `C_i` (step vi).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoaxialHelix {
    /// `M_h^{Ci}`: columns `x_h` (towards `C_i`), `y_h = z_h ∧ x_h`, `z_h = u_l`.
    basis: Matrix3<f64>,
    /// Origin of `F_h`: the axis point closest to `C_i`.
    origin: Vector3<f64>,
    /// `r_i`, `r_f`: distances of `C_i`, `C_f` from the axis (units of `d_i`).
    pub radius_initial: f64,
    pub radius_final: f64,
    /// `α_f^i`: signed angle from `C_i` to `C_f` about `u_l` (rad).
    pub angle: f64,
    /// `ts_f^{iT} u_l`, the rise; (5.16) gives the pitch `p_d = 2π rise / α`.
    pub rise: f64,
}

impl CoaxialHelix {
    /// Steps iii–v for the axis `axis` and the scaled translation `ts_f^i`.
    pub fn new(axis: &AxisLine, ts_f_i: &Vector3<f64>) -> Result<Self, PlanningError> {
        let u = axis.direction;
        let a = axis.point;
        let rise = u.dot(ts_f_i);
        let tau_perp = ts_f_i - u * rise;
        let r_i = a.norm();
        let to_f = tau_perp - a;
        let r_f = to_f.norm();
        if !(r_i > AXIS_TOL && r_f > AXIS_TOL) {
            return Err(PlanningError::DegenerateAxis(format!(
                "a camera centre lies on the helix axis (r_i = {r_i:.2e}, r_f = {r_f:.2e})"
            )));
        }
        let x = -a / r_i;
        let y = u.cross(&x);
        let e_f = to_f / r_f;
        let angle = e_f.dot(&y).atan2(e_f.dot(&x));
        Ok(Self {
            basis: Matrix3::from_columns(&[x, y, u]),
            origin: a,
            radius_initial: r_i,
            radius_final: r_f,
            angle,
            rise,
        })
    }

    /// `r(s) = r_i + (r_f − r_i) s`.
    pub fn radius(&self, s: f64) -> f64 {
        self.radius_initial + (self.radius_final - self.radius_initial) * s
    }

    /// (5.16): `p_d = (2π/α) ts_f^{iT} u_l` (infinite for α = 0).
    pub fn pitch(&self) -> f64 {
        std::f64::consts::TAU / self.angle * self.rise
    }

    /// (5.17) mapped to `C_i`: `ts_d(s) = A + M [r cos αs, r sin αs, (p_d/2π) α s]`.
    pub fn at(&self, s: f64) -> Vector3<f64> {
        let (r, phi) = (self.radius(s), self.angle * s);
        self.origin + self.basis * Vector3::new(r * phi.cos(), r * phi.sin(), self.rise * s)
    }

    /// `dts_d/ds`.
    pub fn derivative(&self, s: f64) -> Vector3<f64> {
        let (r, phi) = (self.radius(s), self.angle * s);
        let dr = self.radius_final - self.radius_initial;
        let (c, sn) = (phi.cos(), phi.sin());
        self.basis
            * Vector3::new(
                dr * c - r * self.angle * sn,
                dr * sn + r * self.angle * c,
                self.rise,
            )
    }
}

/// The planned motion of §5.1.3.2: rotation (5.14) and helix (5.17), and the reference
/// homography of the quadrangle plane (5.13).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoaxialPath {
    pub rotation: ReferenceRotation,
    pub helix: CoaxialHelix,
    /// `n_r`, the unit normal of `π_r` in `C_i`.
    pub normal: Vector3<f64>,
    pub axis: AxisLine,
    pub choice: HelixAxisChoice,
}

impl CoaxialPath {
    /// The path for `R_f^i`, `ts_f^i`, `n_r` about `axis`.
    pub fn new(
        r_f_i: &Matrix3<f64>,
        ts_f_i: &Vector3<f64>,
        n_r: &Vector3<f64>,
        axis: AxisLine,
        choice: HelixAxisChoice,
    ) -> Result<Self, PlanningError> {
        Ok(Self {
            rotation: ReferenceRotation::new(r_f_i, false),
            helix: CoaxialHelix::new(&axis, ts_f_i)?,
            normal: *n_r,
            axis,
            choice,
        })
    }

    /// The planned scaled camera pose `initial_from_planned` at `s`.
    pub fn scaled_pose(&self, s: f64) -> Isometry3<f64> {
        let rot = Rotation3::from_matrix_unchecked(self.rotation.at(s));
        Isometry3::from_parts(
            Translation3::from(self.helix.at(s)),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }
}

impl HomographyPath for CoaxialPath {
    /// (5.13): `H_d(s) = R_d(s)ᵀ (I − ts_d(s) n_rᵀ)` (printed with a spurious transpose
    /// on `t_d`).
    fn homography(&self, s: f64) -> Matrix3<f64> {
        self.rotation.at(s).transpose()
            * (Matrix3::identity() - self.helix.at(s) * self.normal.transpose())
    }

    fn homography_derivative(&self, s: f64) -> Matrix3<f64> {
        let r = self.rotation.at(s);
        let dr = self.rotation.derivative(s);
        dr.transpose() * (Matrix3::identity() - self.helix.at(s) * self.normal.transpose())
            - r.transpose() * self.helix.derivative(s) * self.normal.transpose()
    }

    fn scaled_pose(&self, s: f64) -> Isometry3<f64> {
        CoaxialPath::scaled_pose(self, s)
    }

    fn motion(&self, s: f64) -> (Matrix3<f64>, Vector3<f64>) {
        (self.rotation.at(s), self.helix.at(s))
    }

    fn motion_derivative(&self, s: f64) -> (Matrix3<f64>, Vector3<f64>) {
        (self.rotation.derivative(s), self.helix.derivative(s))
    }
}

/// The planned camera centre against the singular planes of Fig. 5.5: `π_r` (the
/// quadrangle degenerates to a segment) and the two circle planes `π₁`, `π₂` (an ellipse
/// degenerates to a segment).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SingularPlanes {
    /// Smallest distance (units of `d_i`) of the planned camera centre from `π_r`, `π₁`,
    /// `π₂` over the path.
    pub min_distance: [f64; 3],
    /// Whether the path crosses each plane.
    pub crosses: [bool; 3],
}

impl SingularPlanes {
    /// True when the path crosses none of the planes.
    pub fn clear(&self) -> bool {
        !self.crosses.iter().any(|c| *c)
    }
}

/// Sample the planned centre at `samples` values of `s` and measure its signed distances
/// to `π_r` (`n_rᵀX = 1`) and to the planes through the scaled centres `O₁`, `O₂`
/// orthogonal to the axis direction `O₁ − O₂`.
pub fn singular_planes(
    path: &CoaxialPath,
    centres: &[Vector3<f64>; 2],
    samples: usize,
) -> SingularPlanes {
    let a = (centres[0] - centres[1]).normalize();
    let dist = |c: &Vector3<f64>| {
        [
            1.0 - path.normal.dot(c),
            a.dot(&(c - centres[0])),
            a.dot(&(c - centres[1])),
        ]
    };
    let start = dist(&Vector3::zeros());
    let mut out = SingularPlanes {
        min_distance: start.map(f64::abs),
        crosses: [false; 3],
    };
    for k in 0..=samples.max(1) {
        let s = k as f64 / samples.max(1) as f64;
        let d = dist(&path.helix.at(s));
        for j in 0..3 {
            out.min_distance[j] = out.min_distance[j].min(d[j].abs());
            out.crosses[j] |= d[j] * start[j] <= 0.0;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::rodrigues;
    use crate::planning::{HelixVariant, ReferencePath};

    fn motion() -> (Matrix3<f64>, Vector3<f64>, Vector3<f64>) {
        let r = rodrigues(&Vector3::new(0.3, -0.8, 0.5).normalize(), 1.1);
        let ts = Vector3::new(0.9, -0.4, 0.7);
        let n = Vector3::new(0.2, 0.1, 0.97).normalize();
        (r, ts, n)
    }

    #[test]
    fn boundary_conditions_for_any_axis() {
        let (r, ts, n) = motion();
        for (p, d) in [
            (Vector3::new(0.3, 0.2, 1.0), Vector3::new(0.1, 1.0, 0.2)),
            (Vector3::new(-1.0, 0.5, 2.0), Vector3::new(1.0, 0.0, 0.3)),
        ] {
            let axis = AxisLine::new(p, d).unwrap();
            let path = CoaxialPath::new(&r, &ts, &n, axis, HelixAxisChoice::Target).unwrap();
            assert!(path.helix.at(0.0).norm() < 1e-14);
            assert!((path.helix.at(1.0) - ts).norm() < 1e-12);
            assert!((path.homography(0.0) - Matrix3::identity()).norm() < 1e-14);
            let h_f = r.transpose() * (Matrix3::identity() - ts * n.transpose());
            assert!((path.homography(1.0) - h_f).norm() < 1e-12);
            // Distance from the axis varies linearly; derivative matches differences.
            for k in 0..=10 {
                let s = k as f64 / 10.0;
                let c = path.helix.at(s) - axis.point;
                let radial = (c - axis.direction * axis.direction.dot(&c)).norm();
                assert!((radial - path.helix.radius(s)).abs() < 1e-12);
                let h = 1e-6;
                let fd = (path.helix.at(s + h) - path.helix.at(s - h)) / (2.0 * h);
                assert!((fd - path.helix.derivative(s)).norm() < 1e-8);
                let fdh = (path.homography(s + h) - path.homography(s - h)) / (2.0 * h);
                assert!((fdh - path.homography_derivative(s)).norm() < 1e-7);
            }
        }
    }

    /// About the instantaneous (screw) axis, the variable-radius helix is the §4.3 helix:
    /// constant radius, α = θ, the screw motion `exp(s log T_f^i)`.
    #[test]
    fn the_screw_axis_gives_the_section_4_3_helix() {
        let (r, ts, n) = motion();
        let axis = AxisLine::screw_axis(&r, &ts).unwrap();
        let path = CoaxialPath::new(&r, &ts, &n, axis, HelixAxisChoice::Instantaneous).unwrap();
        assert!((path.helix.radius_initial - path.helix.radius_final).abs() < 1e-12);
        assert!((path.helix.angle - path.rotation.angle()).abs() < 1e-12);
        let reference = ReferencePath::new(&r, &ts, &n, HelixVariant::Original);
        for k in 0..=20 {
            let s = k as f64 / 20.0;
            assert!(
                (path.helix.at(s) - reference.translation(s)).norm() < 1e-12,
                "s = {s}"
            );
            assert!((path.homography(s) - reference.homography(s)).norm() < 1e-12);
        }
    }

    /// Axial planes: the axis recovered from the two plane normals is the true one, and
    /// the printed radii of step iii are not the distances from it.
    #[test]
    fn printed_radii_miss_the_cameras() {
        let axis_true =
            AxisLine::new(Vector3::new(0.2, -0.1, 1.5), Vector3::new(0.1, 1.0, 0.3)).unwrap();
        let ts = Vector3::new(1.2, 0.3, 0.4);
        let normal_through = |c: Vector3<f64>| {
            axis_true
                .direction
                .cross(&(c - axis_true.point))
                .normalize()
        };
        let (n_i, n_f) = (normal_through(Vector3::zeros()), normal_through(ts));
        let axis = AxisLine::from_axial_planes(&n_i, &n_f, &ts).unwrap();
        assert!((axis.point - axis_true.point).norm() < 1e-12);
        assert!(axis.direction.cross(&axis_true.direction).norm() < 1e-12);
        let helix = CoaxialHelix::new(&axis, &ts).unwrap();
        let tau_perp = ts - axis.direction * axis.direction.dot(&ts);
        let printed_r_i = tau_perp.cross(&n_i).norm();
        assert!((helix.radius_initial - axis.point.norm()).abs() < 1e-12);
        assert!(
            (printed_r_i - helix.radius_initial).abs() > 0.1,
            "printed {printed_r_i} vs {}",
            helix.radius_initial
        );
    }

    #[test]
    fn singular_plane_crossings() {
        let (r, ts, _) = motion();
        // π_r: n_rᵀX = 1 with n_r = z: the path from 0 to ts (z = 0.7) stays below it.
        let n = Vector3::z();
        let axis = AxisLine::new(Vector3::new(0.0, 0.0, 1.0), Vector3::y()).unwrap();
        let path = CoaxialPath::new(&r, &ts, &n, axis, HelixAxisChoice::Target).unwrap();
        let centres = [Vector3::new(0.0, 0.5, 1.0), Vector3::new(0.0, -0.5, 1.0)];
        let sp = singular_planes(&path, &centres, 200);
        assert!(!sp.crosses[0]);
        // The circle planes y = ±0.5: ts.y = −0.4 stays between them.
        assert!(sp.clear(), "{sp:?}");
        let centres = [Vector3::new(0.0, 0.5, 1.0), Vector3::new(0.0, -0.2, 1.0)];
        assert!(singular_planes(&path, &centres, 200).crosses[2]);
    }
}
