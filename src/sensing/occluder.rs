//! A fault of the workcell: an occluding object crossing the camera's view
//! during the run (`[occluder]` in a scenario). A sphere moves at constant speed along
//! a segment of the target frame between two instants; a target point is hidden when
//! the sphere cuts the line of sight from the camera centre to it. The projected sensor
//! tests that analytically; the rendered sensor draws the sphere, and the tracker finds
//! the hidden dot missing. Either way the run ends `features_lost` with reason
//! `occluded`, naming the point and the frame.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// `[occluder]`: a sphere moving from `from_m` (at `start_s`) to `to_m` (at `end_s`),
/// resting at the ends before and after; in the target frame T.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Occluder {
    pub radius_m: f64,
    pub from_m: [f64; 3],
    pub to_m: [f64; 3],
    pub start_s: f64,
    pub end_s: f64,
}

impl Occluder {
    /// Every problem of the values, as (field, reason).
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        if !(self.radius_m.is_finite() && self.radius_m > 0.0) {
            out.push((
                "radius_m",
                format!("must be a positive finite length, got {}", self.radius_m),
            ));
        }
        for (name, p) in [("from_m", self.from_m), ("to_m", self.to_m)] {
            if !p.iter().all(|v| v.is_finite()) {
                out.push((name, format!("must be a finite point, got {p:?}")));
            }
        }
        if !(self.start_s.is_finite() && self.start_s >= 0.0) {
            out.push((
                "start_s",
                format!("must be a finite time ≥ 0, got {}", self.start_s),
            ));
        } else if !(self.end_s.is_finite() && self.end_s > self.start_s) {
            out.push((
                "end_s",
                format!(
                    "must be finite and after start_s = {}, got {}",
                    self.start_s, self.end_s
                ),
            ));
        }
        out
    }

    /// The sphere's centre at time `t` (s).
    pub fn centre_at(&self, t: f64) -> Point3<f64> {
        let s = ((t - self.start_s) / (self.end_s - self.start_s)).clamp(0.0, 1.0);
        let (a, b) = (Vector3::from(self.from_m), Vector3::from(self.to_m));
        Point3::from(a + (b - a) * s)
    }

    /// Whether the sphere at time `t` cuts the segment from the camera centre `eye` to
    /// the point `p` (both in T).
    pub fn hides(&self, eye: &Point3<f64>, p: &Point3<f64>, t: f64) -> bool {
        let c = self.centre_at(t);
        let d = p - eye;
        let len2 = d.norm_squared();
        let s = if len2 > 0.0 {
            ((c - eye).dot(&d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (eye + d * s - c).norm() < self.radius_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball() -> Occluder {
        Occluder {
            radius_m: 0.1,
            from_m: [-1.0, 0.0, -0.5],
            to_m: [1.0, 0.0, -0.5],
            start_s: 1.0,
            end_s: 3.0,
        }
    }

    #[test]
    fn moves_between_its_ends_and_rests_outside_its_interval() {
        let o = ball();
        assert_eq!(o.centre_at(0.0), Point3::new(-1.0, 0.0, -0.5));
        assert_eq!(o.centre_at(2.0), Point3::new(0.0, 0.0, -0.5));
        assert_eq!(o.centre_at(9.0), Point3::new(1.0, 0.0, -0.5));
        assert!(o.problems().is_empty());
        let bad = Occluder {
            radius_m: -1.0,
            end_s: 0.5,
            ..o
        };
        let fields: Vec<_> = bad.problems().into_iter().map(|(f, _)| f).collect();
        assert_eq!(fields, ["radius_m", "end_s"]);
    }

    #[test]
    fn hides_a_point_only_while_it_cuts_the_line_of_sight() {
        let o = ball();
        let eye = Point3::new(0.0, 0.0, -1.0);
        let p = Point3::origin();
        assert!(!o.hides(&eye, &p, 0.0), "still at its start");
        assert!(o.hides(&eye, &p, 2.0), "on the line of sight");
        assert!(!o.hides(&eye, &p, 2.2), "0.2 m aside, radius 0.1");
        // Behind the point (beyond the segment): no occlusion.
        let behind = Occluder {
            from_m: [0.0, 0.0, 0.5],
            to_m: [0.0, 0.0, 0.5],
            ..o
        };
        assert!(!behind.hides(&eye, &p, 2.0));
    }
}
