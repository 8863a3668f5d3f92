//! Euler-angle conventions used in scenario files. Angles are radians here, degrees in
//! files; the convention is always named (`zyz` or `rpy`).
//!
//! - `zyz` (thesis §6.1.1, camera w.r.t. target): `R = Rz(φ) Ry(θ) Rz(ψ)`.
//! - `rpy` (thesis §6.2, end effector w.r.t. W): `R = Rz(φ) Ry(θ) Rx(ψ)`.
//!
//! In both, the triple is `(φ, θ, ψ)` in the order the thesis prints it.

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// A named Euler-angle convention.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EulerConvention {
    /// `R = Rz(φ) Ry(θ) Rz(ψ)`.
    Zyz,
    /// `R = Rz(φ) Ry(θ) Rx(ψ)` (roll–pitch–yaw as the thesis defines it in §6.2).
    Rpy,
}

fn rx(a: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Vector3::x_axis(), a).into_inner()
}
fn ry(a: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Vector3::y_axis(), a).into_inner()
}
fn rz(a: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), a).into_inner()
}

impl EulerConvention {
    /// The rotation matrix of the angles `(φ, θ, ψ)` in radians.
    pub fn to_matrix(self, angles: [f64; 3]) -> Matrix3<f64> {
        let [phi, theta, psi] = angles;
        match self {
            EulerConvention::Zyz => rz(phi) * ry(theta) * rz(psi),
            EulerConvention::Rpy => rz(phi) * ry(theta) * rx(psi),
        }
    }

    /// Angles `(φ, θ, ψ)` in radians of a rotation matrix. For `zyz`, θ ∈ [0, π]; for
    /// `rpy`, θ ∈ [−π/2, π/2]. At the singular configurations (θ = 0 or π for `zyz`,
    /// θ = ±π/2 for `rpy`) ψ is set to 0 and φ carries the whole free angle.
    pub fn from_matrix(self, r: &Matrix3<f64>) -> [f64; 3] {
        match self {
            EulerConvention::Zyz => {
                let s = (r[(0, 2)].powi(2) + r[(1, 2)].powi(2)).sqrt();
                let theta = s.atan2(r[(2, 2)]);
                if s > 1e-12 {
                    let phi = r[(1, 2)].atan2(r[(0, 2)]);
                    let psi = r[(2, 1)].atan2(-r[(2, 0)]);
                    [phi, theta, psi]
                } else if r[(2, 2)] > 0.0 {
                    [r[(1, 0)].atan2(r[(0, 0)]), 0.0, 0.0]
                } else {
                    [(-r[(0, 1)]).atan2(-r[(0, 0)]), std::f64::consts::PI, 0.0]
                }
            }
            EulerConvention::Rpy => {
                let c = (r[(0, 0)].powi(2) + r[(1, 0)].powi(2)).sqrt();
                let theta = (-r[(2, 0)]).atan2(c);
                if c > 1e-12 {
                    let phi = r[(1, 0)].atan2(r[(0, 0)]);
                    let psi = r[(2, 1)].atan2(r[(2, 2)]);
                    [phi, theta, psi]
                } else {
                    // θ = ±π/2: R = Rz(φ ∓ ψ)·Ry(±π/2); keep ψ = 0.
                    let phi = (-r[(0, 1)]).atan2(r[(1, 1)]);
                    [phi, theta, 0.0]
                }
            }
        }
    }

    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            EulerConvention::Zyz => "zyz",
            EulerConvention::Rpy => "rpy",
        }
    }
}

/// Wrap an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut x = a % two_pi;
    if x <= -std::f64::consts::PI {
        x += two_pi;
    } else if x > std::f64::consts::PI {
        x -= two_pi;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn zyz_round_trips(phi in -3.1..3.1f64, theta in -3.1..3.1f64, psi in -3.1..3.1f64) {
            let r = EulerConvention::Zyz.to_matrix([phi, theta, psi]);
            let back = EulerConvention::Zyz.from_matrix(&r);
            let r2 = EulerConvention::Zyz.to_matrix(back);
            prop_assert!((r - r2).norm() < 1e-9);
            prop_assert!(back[1] >= 0.0);
        }

        #[test]
        fn rpy_round_trips(phi in -3.1..3.1f64, theta in -1.5..1.5f64, psi in -3.1..3.1f64) {
            let r = EulerConvention::Rpy.to_matrix([phi, theta, psi]);
            let back = EulerConvention::Rpy.from_matrix(&r);
            prop_assert!((wrap_angle(back[0] - phi)).abs() < 1e-9);
            prop_assert!((back[1] - theta).abs() < 1e-9);
            prop_assert!((wrap_angle(back[2] - psi)).abs() < 1e-9);
        }
    }

    #[test]
    fn rpy_matches_definition() {
        // Rz(90°) Ry(0) Rx(0) maps x to y.
        let r = EulerConvention::Rpy.to_matrix([std::f64::consts::FRAC_PI_2, 0.0, 0.0]);
        assert!((r * Vector3::x() - Vector3::y()).norm() < 1e-12);
        // Rx(90°) maps y to z.
        let r = EulerConvention::Rpy.to_matrix([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        assert!((r * Vector3::y() - Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn singular_configurations_round_trip() {
        for conv in [EulerConvention::Zyz, EulerConvention::Rpy] {
            for theta in [
                0.0,
                std::f64::consts::PI,
                std::f64::consts::FRAC_PI_2,
                -std::f64::consts::FRAC_PI_2,
            ] {
                let r = conv.to_matrix([0.3, theta, -0.7]);
                let r2 = conv.to_matrix(conv.from_matrix(&r));
                assert!((r - r2).norm() < 1e-9, "{conv:?} θ={theta}");
            }
        }
    }
}
