//! The solid-of-revolution target of thesis §5.1.1: two coaxial circles on the `z` axis
//! of the target frame `T` and a reference point `P_r` on the first circle, the
//! reference quadrangle `P_r, O₁, O₂, Q_r` on the plane `π_r` through the axis and `P_r`,
//! and the self-occlusion of the rims by the object.
//!
//! Object model for self-occlusion: the solid convex frustum (truncated cone, closed
//! by the two discs) whose rims are the two circles. A rim point `X` is seen from the
//! camera centre `C` when the segment `CX` does not enter the solid; on a convex body
//! that is the case exactly when `C` is strictly outside one of the two faces meeting
//! at the rim: `(C − X)·n > 0` for the disc normal `n = ±z` or for the lateral-surface
//! normal `n = [cos φ, sin φ, −dr/dz]`. The profile between the rims (a bottle's
//! shoulder, a vase's belly) is not modelled.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// One circle of the target: radius `radius` (m), centred on the axis at `z = height`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    pub radius: f64,
    pub height: f64,
}

impl Circle {
    /// The point of the circle at azimuth `phi` (rad) from the `x` axis of `T`.
    pub fn point(&self, phi: f64) -> Point3<f64> {
        self.point_cs(phi.cos(), phi.sin())
    }

    /// [`Self::point`] from `cos φ`, `sin φ` (the sensor keeps a table of them).
    pub fn point_cs(&self, cos: f64, sin: f64) -> Point3<f64> {
        Point3::new(self.radius * cos, self.radius * sin, self.height)
    }

    /// The centre `O` on the axis.
    pub fn centre(&self) -> Point3<f64> {
        Point3::new(0.0, 0.0, self.height)
    }

    /// The circle's image (pixels) in a camera of intrinsic matrix `k` at
    /// `target_from_camera`: [`crate::geometry::conic::circle_image`] of the circle in the
    /// plane `z = height` of `T`, unit Frobenius norm, negative inside. `None` when the
    /// camera lies in the circle's plane.
    pub fn image(
        &self,
        k: &Matrix3<f64>,
        target_from_camera: &Isometry3<f64>,
    ) -> Option<Matrix3<f64>> {
        crate::geometry::conic::circle_image(
            k,
            &target_from_camera.inverse(),
            &self.centre().coords,
            self.radius,
        )
    }
}

/// Two coaxial circles plus a reference point on the first (§5.1.1, Fig. 5.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoaxialTarget {
    /// `C₁` (carrying `P_r`) and `C₂`.
    pub circles: [Circle; 2],
    /// Azimuth (rad) of `P_r` on `C₁`.
    pub reference_azimuth: f64,
}

/// The 3D reference quadrangle in `T`, in the order of (5.6): `P_r, O₁, O₂, Q_r`.
pub type Quadrangle3 = [Point3<f64>; 4];

impl CoaxialTarget {
    /// `P_r`.
    pub fn reference_point(&self) -> Point3<f64> {
        self.circles[0].point(self.reference_azimuth)
    }

    /// `P_r, O₁, O₂, Q_r` with `Q_r` on `C₂` at the azimuth of `P_r` (`O₁→P_r` and
    /// `O₂→Q_r` have the same direction).
    pub fn quadrangle(&self) -> Quadrangle3 {
        self.quadrangle_at(self.reference_azimuth)
    }

    /// The quadrangle of the axial plane at azimuth `phi` (the synthetic view of
    /// Fig. 5.3 uses `phi + π`).
    pub fn quadrangle_at(&self, phi: f64) -> Quadrangle3 {
        let [c1, c2] = self.circles;
        [c1.point(phi), c1.centre(), c2.centre(), c2.point(phi)]
    }

    /// Unit normal of `π_r` in `T` (the plane through the axis and `P_r`).
    pub fn reference_plane_normal(&self) -> Vector3<f64> {
        Vector3::new(
            -self.reference_azimuth.sin(),
            self.reference_azimuth.cos(),
            0.0,
        )
    }

    /// Whether the rim point of circle `which` (0 or 1) at azimuth `phi` is visible
    /// from the camera centre `c` (in `T`) under the frustum model of the module doc.
    pub fn rim_point_visible(&self, which: usize, phi: f64, c: &Point3<f64>) -> bool {
        self.face_margin(which, phi, c) > 0.0
    }

    /// [`Self::rim_point_visible`] from `cos φ`, `sin φ`.
    pub fn rim_point_visible_cs(&self, which: usize, cos: f64, sin: f64, c: &Point3<f64>) -> bool {
        self.face_margin_cs(which, cos, sin, c) > 0.0
    }

    /// `max((C − X)·n_disc, (C − X)·n_lateral)`: positive when the rim point is seen.
    pub fn face_margin(&self, which: usize, phi: f64, c: &Point3<f64>) -> f64 {
        self.face_margin_cs(which, phi.cos(), phi.sin(), c)
    }

    /// [`Self::face_margin`] from `cos φ`, `sin φ`.
    pub fn face_margin_cs(&self, which: usize, cos: f64, sin: f64, c: &Point3<f64>) -> f64 {
        let this = self.circles[which];
        let other = self.circles[1 - which];
        let x = this.point_cs(cos, sin);
        let d = c - x;
        let dz = other.height - this.height;
        // Disc normal: away from the other circle.
        let cap = if dz > 0.0 { -d.z } else { d.z };
        // Lateral normal: outward radial, tilted by the slope of the profile.
        let slope = (other.radius - this.radius) / dz;
        let lateral = Vector3::new(cos, sin, -slope).dot(&d);
        cap.max(lateral)
    }

    /// `n` points evenly spaced in azimuth on circle `which` that are visible from the
    /// camera at `target_from_camera`, in `T`.
    pub fn visible_rim(
        &self,
        which: usize,
        n: usize,
        target_from_camera: &Isometry3<f64>,
    ) -> Vec<Point3<f64>> {
        let c = Point3::from(target_from_camera.translation.vector);
        (0..n)
            .map(|j| std::f64::consts::TAU * j as f64 / n as f64)
            .filter(|phi| self.rim_point_visible(which, *phi, &c))
            .map(|phi| self.circles[which].point(phi))
            .collect()
    }

    /// Problems with the geometry, as `(field, reason)` (fields relative to the target).
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        for (k, c) in self.circles.iter().enumerate() {
            let field = if k == 0 { "circles[0]" } else { "circles[1]" };
            if !(c.radius.is_finite() && c.radius > 0.0) {
                out.push((field, format!("radius must be > 0 (got {})", c.radius)));
            }
            if !c.height.is_finite() {
                out.push((field, format!("height must be finite (got {})", c.height)));
            }
        }
        let dz = (self.circles[0].height - self.circles[1].height).abs();
        if dz.is_finite() && dz <= 1e-6 {
            out.push((
                "circles",
                "the two circles must lie in different planes (heights differ by ≤ 1 µm)".into(),
            ));
        }
        if !self.reference_azimuth.is_finite() {
            out.push(("reference_azimuth_deg", "must be finite".into()));
        }
        out
    }

    /// Ground truth of the virtual plane `π_r` seen from `target_from_camera`: the unit
    /// normal `n` in the camera frame pointing away from the camera (`nᵀP = d > 0` on
    /// the plane) and the distance `d` (m).
    pub fn reference_plane_in_camera(
        &self,
        target_from_camera: &Isometry3<f64>,
    ) -> (Vector3<f64>, f64) {
        let n_t = self.reference_plane_normal();
        let c = target_from_camera.translation.vector;
        // Plane through the origin of T: n_tᵀ X = 0. Signed distance of the camera: n_tᵀc.
        let s = n_t.dot(&c);
        let n_t = if s > 0.0 { -n_t } else { n_t };
        (target_from_camera.rotation.inverse() * n_t, s.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn bottle() -> CoaxialTarget {
        CoaxialTarget {
            circles: [
                Circle {
                    radius: 0.05,
                    height: 0.2,
                },
                Circle {
                    radius: 0.08,
                    height: 0.0,
                },
            ],
            reference_azimuth: 0.3,
        }
    }

    #[test]
    fn occlusion_follows_the_frustum() {
        let t = bottle();
        // From the side at mid height, the far half of both rims is hidden.
        let side = Point3::new(2.0, 0.0, 0.1);
        assert!(t.rim_point_visible(0, 0.0, &side));
        assert!(!t.rim_point_visible(0, std::f64::consts::PI, &side));
        assert!(!t.rim_point_visible(1, std::f64::consts::PI, &side));
        // From above, the whole top rim is seen, the bottom rim's far side is not.
        let above = Point3::new(0.5, 0.0, 1.0);
        assert!((0..36).all(|k| t.rim_point_visible(0, k as f64 * 0.17, &above)));
        assert!(!t.rim_point_visible(1, std::f64::consts::PI, &above));
        // A ray test on the frustum agrees with the face test.
        for k in 0..72 {
            let phi = k as f64 * std::f64::consts::TAU / 72.0;
            for (which, c) in [(0, side), (1, side), (0, above), (1, above)] {
                let x = t.circles[which].point(phi);
                if t.face_margin(which, phi, &c).abs() < 0.02 {
                    continue; // grazing: the sampled ray test cannot tell
                }
                // Uniform samples, and log-spaced ones near X where grazing rays enter.
                let hidden = (1..200)
                    .map(|s| s as f64 / 200.0)
                    .chain((10..90).map(|k| 1.0 - 10f64.powf(-(k as f64) / 10.0)))
                    .any(|s| inside(&t, &(c + (x - c) * s), 1e-12));
                assert_eq!(
                    !hidden,
                    t.rim_point_visible(which, phi, &c),
                    "{which} {phi}"
                );
            }
        }
        let pose =
            Isometry3::from_parts(Translation3::from(side.coords), UnitQuaternion::identity());
        let seen = t.visible_rim(0, 100, &pose).len();
        assert!(seen > 40 && seen < 60, "{seen}");
    }

    fn inside(t: &CoaxialTarget, p: &Point3<f64>, eps: f64) -> bool {
        let [a, b] = t.circles;
        let (lo, hi) = if a.height < b.height { (a, b) } else { (b, a) };
        if p.z <= lo.height + eps || p.z >= hi.height - eps {
            return false;
        }
        let r = lo.radius + (hi.radius - lo.radius) * (p.z - lo.height) / (hi.height - lo.height);
        (p.x * p.x + p.y * p.y).sqrt() < r - eps
    }

    #[test]
    fn quadrangle_and_plane() {
        let t = bottle();
        let q = t.quadrangle();
        let n = t.reference_plane_normal();
        for p in q {
            assert!(n.dot(&p.coords).abs() < 1e-15);
        }
        assert!(((q[0] - q[1]).normalize() - (q[3] - q[2]).normalize()).norm() < 1e-15);
        let pose = Isometry3::from_parts(
            Translation3::new(0.0, -1.0, 0.1),
            UnitQuaternion::identity(),
        );
        let (n_c, d) = t.reference_plane_in_camera(&pose);
        for p in q {
            let pc = pose.inverse() * p;
            assert!((n_c.dot(&pc.coords) - d).abs() < 1e-12);
        }
        assert!(d > 0.0);
    }
}
