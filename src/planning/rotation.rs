//! The reference rotation of §4.3.2.1, (4.51)–(4.55), and its (4.78) long-way variant.

use nalgebra::{Matrix3, Vector3};

use crate::geometry::{axis_angle, rodrigues, skew};

/// `R_d(s) = I + [u]× sin(θ s) + [u]×² (1 − cos(θ s))` (4.51)–(4.53), `s ∈ [0, 1]`.
///
/// `(u, θ)` are those of `R_f^i` by (4.54) and (4.55) with the sign of (4.55) corrected
/// (`[u]× = (R_f^i − R_f^{iT}) / (2 sin θ)`; as printed it gives `−u`, see
/// `THESIS-ERRATA.md`), computed by [`crate::geometry::axis_angle`], which also handles
/// θ = π from the symmetric part. The axis is renormalized to unit length.
///
/// With the long way of (4.78), `u → −u`, `θ → 2π − θ`: the same final rotation
/// `R_d(1) = R_f^i`, reached by turning the other way round the axis. When `R_f^i = I`
/// (θ = 0, no axis) the long way is a full turn about an undefined axis; it is not
/// applied and the rotation stays the identity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceRotation {
    /// Unit axis `u` (after (4.78) when it applies); `None` for θ = 0.
    axis: Option<Vector3<f64>>,
    /// Total angle θ (after (4.78) when it applies), in `[0, 2π)`.
    angle: f64,
}

impl ReferenceRotation {
    /// The reference rotation from `R_f^i` (rotation of `C_f` w.r.t. `C_i`).
    pub fn new(r_f_i: &Matrix3<f64>, long_way: bool) -> Self {
        let (axis, theta) = axis_angle(r_f_i);
        match axis {
            None => Self {
                axis: None,
                angle: 0.0,
            },
            Some(u) => {
                let u = u.normalize();
                if long_way {
                    Self {
                        axis: Some(-u),
                        angle: 2.0 * std::f64::consts::PI - theta,
                    }
                } else {
                    Self {
                        axis: Some(u),
                        angle: theta,
                    }
                }
            }
        }
    }

    /// The unit rotation axis `u` (`None` when θ = 0).
    pub fn axis(&self) -> Option<Vector3<f64>> {
        self.axis
    }

    /// The total rotation angle θ in radians.
    pub fn angle(&self) -> f64 {
        self.angle
    }

    /// Eq. (4.53): `R_d(s)`.
    pub fn at(&self, s: f64) -> Matrix3<f64> {
        match &self.axis {
            None => Matrix3::identity(),
            Some(u) => rodrigues(u, self.angle * s),
        }
    }

    /// `dR_d/ds = θ ([u]× cos(θ s) + [u]×² sin(θ s))`, from differentiating (4.53).
    pub fn derivative(&self, s: f64) -> Matrix3<f64> {
        match &self.axis {
            None => Matrix3::zeros(),
            Some(u) => {
                let k = skew(u);
                let a = self.angle * s;
                (k * a.cos() + k * k * a.sin()) * self.angle
            }
        }
    }
}
