//! The quintic time law of §4.3.1, (4.44)–(4.45).

use nalgebra::{Matrix6, Vector6};
use serde::{Deserialize, Serialize};

use super::PlanningError;

/// Eq. (4.44): `s(τ) = a τ⁵ + b τ⁴ + c τ³ + d τ² + e τ + f`, `τ = t / t_f`, with the
/// coefficients solving the 6×6 linear system of the boundary conditions (4.45)
/// (`s = ṡ = s̈ = 0` at `t = 0`, `s = 1`, `ṡ = s̈ = 0` at `t = t_f`). The solution is
/// `10τ³ − 15τ⁴ + 6τ⁵`. Outside `[0, t_f]` the law is held: `s = 0` before, `s = 1`
/// after, with zero derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuinticTimeLaw {
    duration: f64,
    /// Coefficients of `τ⁰ … τ⁵` (i.e. `f, e, d, c, b, a` of (4.44)).
    coefficients: [f64; 6],
}

/// Row of the (4.45) system: the `k`-th τ-derivative of `[1, τ, …, τ⁵]` at `tau`.
fn derivative_row(tau: f64, k: usize) -> [f64; 6] {
    let mut row = [0.0; 6];
    for (j, slot) in row.iter_mut().enumerate().skip(k) {
        let falling: f64 = (0..k).map(|i| (j - i) as f64).product();
        *slot = falling * tau.powi((j - k) as i32);
    }
    row
}

impl QuinticTimeLaw {
    /// The law for a planning time `t_f = duration_s` seconds, by solving (4.45).
    /// Derivatives w.r.t. `t` are those w.r.t. `τ` divided by `t_f`, so the zero
    /// conditions on `ṡ, s̈` are the same in `τ`.
    pub fn new(duration_s: f64) -> Result<Self, PlanningError> {
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(PlanningError::InvalidDuration(duration_s));
        }
        let rows = [
            (derivative_row(0.0, 0), 0.0),
            (derivative_row(0.0, 1), 0.0),
            (derivative_row(0.0, 2), 0.0),
            (derivative_row(1.0, 0), 1.0),
            (derivative_row(1.0, 1), 0.0),
            (derivative_row(1.0, 2), 0.0),
        ];
        let a = Matrix6::from_fn(|i, j| rows[i].0[j]);
        let b = Vector6::from_fn(|i, _| rows[i].1);
        // The matrix is a constant of the problem (det = 2·2·… ≠ 0), not an input.
        let x = a.lu().solve(&b).expect("the (4.45) system is nonsingular");
        Ok(Self {
            duration: duration_s,
            coefficients: [x[0], x[1], x[2], x[3], x[4], x[5]],
        })
    }

    /// The planning time `t_f` in seconds.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Coefficients of `τ⁰ … τ⁵`.
    pub fn coefficients(&self) -> [f64; 6] {
        self.coefficients
    }

    /// `k`-th derivative of the polynomial w.r.t. τ, at τ (not clamped).
    fn poly(&self, tau: f64, k: usize) -> f64 {
        derivative_row(tau, k)
            .iter()
            .zip(&self.coefficients)
            .map(|(r, c)| r * c)
            .sum()
    }

    /// `s(t)`: 0 for `t ≤ 0`, 1 for `t ≥ t_f`.
    pub fn s(&self, t: f64) -> f64 {
        if t <= 0.0 {
            0.0
        } else if t >= self.duration {
            1.0
        } else {
            self.poly(t / self.duration, 0)
        }
    }

    /// `ṡ(t)` in 1/s: zero outside `(0, t_f)`.
    pub fn s_dot(&self, t: f64) -> f64 {
        if t <= 0.0 || t >= self.duration {
            0.0
        } else {
            self.poly(t / self.duration, 1) / self.duration
        }
    }

    /// `s̈(t)` in 1/s²: zero outside `(0, t_f)`.
    pub fn s_ddot(&self, t: f64) -> f64 {
        if t <= 0.0 || t >= self.duration {
            0.0
        } else {
            self.poly(t / self.duration, 2) / (self.duration * self.duration)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn coefficients_solve_4_45_and_match_closed_form() {
        let law = QuinticTimeLaw::new(1.0).unwrap();
        let c = law.coefficients();
        let expected = [0.0, 0.0, 0.0, 10.0, -15.0, 6.0];
        for (got, want) in c.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{c:?}");
        }
        // Boundary conditions (4.45) from the polynomial itself.
        for (tau, k, want) in [
            (0.0, 0, 0.0),
            (0.0, 1, 0.0),
            (0.0, 2, 0.0),
            (1.0, 0, 1.0),
            (1.0, 1, 0.0),
            (1.0, 2, 0.0),
        ] {
            assert!((law.poly(tau, k) - want).abs() < 1e-12, "τ={tau} k={k}");
        }
    }

    #[test]
    fn clamps_outside_the_interval() {
        let law = QuinticTimeLaw::new(8.0).unwrap();
        assert_eq!(law.s(-1.0), 0.0);
        assert_eq!(law.s(8.0), 1.0);
        assert_eq!(law.s(100.0), 1.0);
        assert_eq!(law.s_dot(9.0), 0.0);
        assert_eq!(law.s_ddot(-0.5), 0.0);
        assert!((law.s(4.0) - 0.5).abs() < 1e-15);
        // Peak speed of the quintic: 15/8 / t_f at the midpoint.
        assert!((law.s_dot(4.0) - 15.0 / 8.0 / 8.0).abs() < 1e-14);
    }

    #[test]
    fn rejects_bad_durations() {
        for d in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(QuinticTimeLaw::new(d).is_err());
        }
    }

    proptest! {
        #[test]
        fn derivatives_match_finite_differences(tf in 0.5..30.0f64, frac in 0.01..0.99f64) {
            let law = QuinticTimeLaw::new(tf).unwrap();
            let t = frac * tf;
            let h = 1e-5 * tf;
            let fd1 = (law.s(t + h) - law.s(t - h)) / (2.0 * h);
            let fd2 = (law.s_dot(t + h) - law.s_dot(t - h)) / (2.0 * h);
            prop_assert!((fd1 - law.s_dot(t)).abs() < 1e-8 / tf);
            prop_assert!((fd2 - law.s_ddot(t)).abs() < 1e-7 / (tf * tf));
            prop_assert!((0.0..=1.0).contains(&law.s(t)));
        }
    }
}
