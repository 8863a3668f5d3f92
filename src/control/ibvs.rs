//! The IBVS control law with planning feed-forward, thesis §4.2.2.2.

use nalgebra::{DMatrix, DVector, Matrix6, Vector2, Vector6};

use super::interaction::stacked_interaction;
use super::Gain;
use crate::geometry::Twist;

/// Why no twist could be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// `Ĵ` has (numerically) lost rank: (4.32) needs six independent rows.
    #[error(
        "interaction matrix is singular (condition number {condition:.3e} exceeds {limit:.1e})"
    )]
    Singular { condition: f64, limit: f64 },
    /// A measured or planned feature, or a depth, is not finite or the depth is not positive.
    #[error("invalid control input: {0}")]
    InvalidInput(String),
}

/// Eq. (4.32): `w = Ĵ⁺ (k e + ẋ_d)` with `e = x_d − x` (4.31), the gain `k` constant
/// or adaptive (`k = λ(‖e‖∞)`, [`Gain`]), and
/// `Ĵ⁺ = (ĴᵀĴ)⁻¹ Ĵᵀ`, the left pseudo-inverse of the interaction matrix built from the
/// measured points and the estimated depths.
///
/// Without planning, `x_d = x_f` and `ẋ_d = 0` (the classic IBVS baseline).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IbvsLaw {
    /// The positive gain `k` (1/s), or ViSP's adaptive `λ(‖e‖∞)`.
    pub gain: Gain,
    /// Largest condition number of `Ĵ` accepted before reporting a singularity.
    pub max_condition: f64,
}

/// The result of one evaluation of the law.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    pub twist: Twist,
    /// `e = x_d − x`, normalized units, stacked as (4.23).
    pub error: DVector<f64>,
    /// Condition number of `Ĵ`: the Frobenius one `‖R‖_F ‖R⁻¹‖_F` of its QR factor
    /// (between the 2-norm condition number, the ratio of the extreme singular values,
    /// and 6 times it), or the 2-norm one itself when that bound exceeds
    /// `max_condition`.
    pub condition: f64,
    /// The gain `k` used (1/s).
    pub gain: f64,
}

impl IbvsLaw {
    /// The law with a constant gain `k`.
    pub fn new(gain: f64) -> Self {
        Self {
            gain: Gain::Constant(gain),
            max_condition: 1e8,
        }
    }

    /// Evaluate (4.32) for measured points `x`, planned points `x_d`, planned velocities
    /// `x_d_dot` (normalized coordinates) and estimated depths.
    pub fn compute(
        &self,
        x: &[Vector2<f64>],
        x_d: &[Vector2<f64>],
        x_d_dot: &[Vector2<f64>],
        depths: &[f64],
    ) -> Result<ControlOutput, ControlError> {
        let n = x.len();
        if x_d.len() != n || x_d_dot.len() != n || depths.len() != n {
            return Err(ControlError::InvalidInput(format!(
                "{n} measured points but {} planned, {} velocities and {} depths",
                x_d.len(),
                x_d_dot.len(),
                depths.len()
            )));
        }
        if n < 3 {
            return Err(ControlError::InvalidInput(format!(
                "{n} points cannot control 6 DOF"
            )));
        }
        for (j, z) in depths.iter().enumerate() {
            if !(z.is_finite() && *z > 0.0) {
                return Err(ControlError::InvalidInput(format!(
                    "depth of point {j} is {z}"
                )));
            }
        }
        let mut error = DVector::zeros(2 * n);
        for j in 0..n {
            let e = x_d[j] - x[j];
            if !(e.x.is_finite() && e.y.is_finite() && x_d_dot[j].iter().all(|v| v.is_finite())) {
                return Err(ControlError::InvalidInput(format!(
                    "feature {j} is not finite"
                )));
            }
            error[2 * j] = e.x;
            error[2 * j + 1] = e.y;
        }
        let gain = self.gain.value(error.amax());
        let mut rhs = DVector::zeros(2 * n);
        for j in 0..n {
            rhs[2 * j] = gain * error[2 * j] + x_d_dot[j].x;
            rhs[2 * j + 1] = gain * error[2 * j + 1] + x_d_dot[j].y;
        }
        let jac = stacked_interaction(x, depths);
        let (twist, condition) = self.solve(jac, rhs)?;
        Ok(ControlOutput {
            twist,
            error,
            condition,
            gain,
        })
    }

    /// Least-squares solution `Ĵ⁺ b` through the QR factorization `Ĵ = QR`:
    /// `x = R⁻¹ (Qᵀ b)₁…₆`, which equals `(ĴᵀĴ)⁻¹Ĵᵀ b` when `Ĵ` has full column rank and
    /// is computed without forming `ĴᵀĴ` (whose condition number is the square of
    /// `Ĵ`'s). `Q` is orthonormal, so `Ĵ` and the 6 × 6 `R` have the same singular values
    /// and condition number (an SVD of `R`, fixed-size, rather than of the 2n × 6 `Ĵ`).
    fn solve(&self, jac: DMatrix<f64>, mut b: DVector<f64>) -> Result<(Twist, f64), ControlError> {
        if jac.ncols() != 6 || jac.nrows() < 6 || b.len() != jac.nrows() {
            return Err(ControlError::InvalidInput(format!(
                "a {}×{} interaction matrix for {} errors: the law needs at least 6 rows and 6 columns",
                jac.nrows(),
                jac.ncols(),
                b.len()
            )));
        }
        let qr = jac.qr();
        let r: Matrix6<f64> = qr.r().fixed_view::<6, 6>(0, 0).into_owned();
        // κ_F = ‖R‖_F ‖R⁻¹‖_F bounds κ₂ from above (κ₂ ≤ κ_F ≤ 6 κ₂) for about a hundred
        // flops (R⁻¹ by back substitution); only when it exceeds the limit does the
        // exact κ₂ (an SVD of R, ten times the cost) decide.
        let condition = match r.solve_upper_triangular(&Matrix6::identity()) {
            Some(r_inv) => r.norm() * r_inv.norm(),
            None => f64::INFINITY,
        };
        let condition = if condition > self.max_condition {
            let s = r.singular_values();
            let (smax, smin) = (s.max(), s.min());
            if smin > 0.0 {
                smax / smin
            } else {
                f64::INFINITY
            }
        } else {
            condition
        };
        if condition.is_nan() || condition > self.max_condition {
            return Err(ControlError::Singular {
                condition,
                limit: self.max_condition,
            });
        }
        qr.q_tr_mul(&mut b);
        let qtb = Vector6::from_iterator(b.iter().take(6).copied());
        let sol = r.solve_upper_triangular(&qtb).ok_or_else(|| {
            ControlError::InvalidInput("the interaction matrix has a zero pivot".into())
        })?;
        Ok((Twist::from_iterator(sol.iter().copied()), condition))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::interaction::stacked_interaction;

    fn square() -> Vec<Vector2<f64>> {
        vec![
            Vector2::new(-0.1, -0.1),
            Vector2::new(0.1, -0.1),
            Vector2::new(0.1, 0.1),
            Vector2::new(-0.1, 0.1),
        ]
    }

    #[test]
    fn reproduces_a_consistent_feature_velocity() {
        // When x = x_d, the twist reproduces the feed-forward exactly if it is realisable.
        let x = square();
        let depths = [1.0, 1.2, 1.4, 0.9];
        let w_true = Twist::new(0.05, -0.02, 0.1, 0.01, -0.03, 0.2);
        let xdot = stacked_interaction(&x, &depths) * w_true;
        let ff: Vec<_> = (0..4)
            .map(|j| Vector2::new(xdot[2 * j], xdot[2 * j + 1]))
            .collect();
        let out = IbvsLaw::new(1.0).compute(&x, &x, &ff, &depths).unwrap();
        assert!((out.twist - w_true).norm() < 1e-12);
        assert!(out.error.norm() == 0.0);
    }

    #[test]
    fn error_term_decreases_the_error() {
        let x = square();
        let xd: Vec<_> = x
            .iter()
            .map(|m| m * 1.1 + Vector2::new(0.01, 0.0))
            .collect();
        let zero = vec![Vector2::zeros(); 4];
        let depths = [1.0; 4];
        let out = IbvsLaw::new(0.5).compute(&x, &xd, &zero, &depths).unwrap();
        // Predicted ė = −J w must point against e (local decrease of ½‖e‖², (4.35)).
        let edot = -(stacked_interaction(&x, &depths) * out.twist);
        assert!(out.error.dot(&edot) < 0.0);
    }

    #[test]
    fn coincident_points_are_singular() {
        let x = vec![Vector2::new(0.0, 0.0); 4];
        let zero = vec![Vector2::zeros(); 4];
        let r = IbvsLaw::new(1.0).compute(&x, &x, &zero, &[1.0; 4]);
        assert!(matches!(r, Err(ControlError::Singular { .. })));
    }

    #[test]
    fn rejects_bad_depth() {
        let x = square();
        let zero = vec![Vector2::zeros(); 4];
        let r = IbvsLaw::new(1.0).compute(&x, &x, &zero, &[1.0, 0.0, 1.0, 1.0]);
        assert!(matches!(r, Err(ControlError::InvalidInput(_))));
    }

    proptest::proptest! {
        /// The QR solution equals the SVD pseudo-inverse's, and the reported condition
        /// number bounds the 2-norm one within a factor 6, on the interaction matrices of
        /// random points and depths.
        #[test]
        fn qr_least_squares_equals_the_pseudo_inverse(
            pts in proptest::collection::vec((-0.5f64..0.5, -0.5f64..0.5, 0.3f64..3.0), 4..8),
            e in proptest::collection::vec(-0.1f64..0.1, 16),
        ) {
            let x: Vec<Vector2<f64>> = pts.iter().map(|p| Vector2::new(p.0, p.1)).collect();
            let z: Vec<f64> = pts.iter().map(|p| p.2).collect();
            let jac = stacked_interaction(&x, &z);
            let b = DVector::from_iterator(jac.nrows(), e.iter().take(jac.nrows()).copied());
            let svd = jac.clone().svd(true, true);
            let cond = svd.singular_values.max() / svd.singular_values.min();
            proptest::prop_assume!(cond < 1e6);
            let expected = svd.solve(&b, 0.0).unwrap();
            let (twist, condition) = IbvsLaw::new(1.0).solve(jac, b).unwrap();
            proptest::prop_assert!(
                condition >= cond * (1.0 - 1e-9) && condition <= 6.0 * cond,
                "{condition} vs κ₂ = {cond}"
            );
            for k in 0..6 {
                proptest::prop_assert!((twist[k] - expected[k]).abs() <= 1e-9 * (1.0 + expected.amax()) * cond);
            }
        }
    }
}
