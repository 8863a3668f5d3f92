//! The "plumb bob" lens distortion of Brown (thesis §2.4.4, (2.28)–(2.29)) and its
//! iterative inversion (§2.4.4.1, the Oulu procedure).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Radial `(c1, c2, c3)` and tangential `(p1, p2)` coefficients of (2.29), acting on
/// normalized image coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PlumbBob {
    #[serde(default)]
    pub c1: f64,
    #[serde(default)]
    pub c2: f64,
    #[serde(default)]
    pub c3: f64,
    #[serde(default)]
    pub p1: f64,
    #[serde(default)]
    pub p2: f64,
}

/// Why the inversion of the distortion failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum UndistortError {
    /// The fixed-point iteration did not reach the tolerance within the iteration cap.
    #[error("distortion inversion did not converge in {iterations} iterations (last step {last_step:e})")]
    NotConverged { iterations: usize, last_step: f64 },
}

impl PlumbBob {
    /// True when every coefficient is zero.
    pub fn is_identity(&self) -> bool {
        self.c1 == 0.0 && self.c2 == 0.0 && self.c3 == 0.0 && self.p1 == 0.0 && self.p2 == 0.0
    }

    /// Eqs. (2.28)–(2.29): `m_d = k_r m + d_t` with
    /// `k_r = 1 + c1 r² + c2 r⁴ + c3 r⁶` and
    /// `d_t = [2 p1 x y + p2 (r² + 2x²), p1 (r² + 2y²) + 2 p2 x y]`.
    pub fn distort(&self, m: Vector2<f64>) -> Vector2<f64> {
        let (x, y) = (m.x, m.y);
        let r2 = x * x + y * y;
        let kr = 1.0 + r2 * (self.c1 + r2 * (self.c2 + r2 * self.c3));
        let dt = Vector2::new(
            2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        );
        m * kr + dt
    }

    /// §2.4.4.1: `m = δ⁻¹(m_d)` by the fixed-point iteration
    /// `m ← (m_d − d_t(m)) / k_r(m)`, started at `m = m_d`, stopped when the step is
    /// below `tol` (normalized units) or after `max_iter` iterations (an error then).
    pub fn undistort(
        &self,
        md: Vector2<f64>,
        tol: f64,
        max_iter: usize,
    ) -> Result<Vector2<f64>, UndistortError> {
        let mut m = md;
        let mut step = f64::INFINITY;
        for _ in 0..max_iter {
            let (x, y) = (m.x, m.y);
            let r2 = x * x + y * y;
            let kr = 1.0 + r2 * (self.c1 + r2 * (self.c2 + r2 * self.c3));
            let dt = Vector2::new(
                2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
                self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
            );
            let next = (md - dt) / kr;
            step = (next - m).norm();
            m = next;
            if step < tol {
                return Ok(m);
            }
        }
        Err(UndistortError::NotConverged {
            iterations: max_iter,
            last_step: step,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn undistort_inverts_distort(x in -0.6..0.6f64, y in -0.5..0.5f64,
                                     c1 in -0.3..0.3f64, c2 in -0.1..0.1f64,
                                     p1 in -0.002..0.002f64, p2 in -0.002..0.002f64) {
            let d = PlumbBob { c1, c2, c3: 0.0, p1, p2 };
            let m = Vector2::new(x, y);
            let back = d.undistort(d.distort(m), 1e-14, 200).unwrap();
            prop_assert!((back - m).norm() < 1e-10);
        }
    }

    #[test]
    fn iteration_cap_is_reported() {
        let d = PlumbBob {
            c1: -0.9,
            c2: 0.5,
            c3: 0.0,
            p1: 0.0,
            p2: 0.0,
        };
        let r = d.undistort(Vector2::new(1.5, 1.5), 1e-15, 3);
        assert!(matches!(
            r,
            Err(UndistortError::NotConverged { iterations: 3, .. })
        ));
    }

    #[test]
    fn zero_coefficients_are_identity() {
        let d = PlumbBob::default();
        let m = Vector2::new(0.3, -0.2);
        assert_eq!(d.distort(m), m);
        assert!(d.is_identity());
    }
}
