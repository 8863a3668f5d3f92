//! Real eigenpairs of a general (non-symmetric) real 3×3 matrix, solved exactly: the
//! eigenvalues are the real roots of the characteristic cubic (closed form, then
//! polished by Newton's method), each eigenvector is the null vector of `M − λI`
//! taken as the largest cross product of two of its rows.
//!
//! nalgebra 0.35 only has a symmetric eigen-solver; this is what the direct ellipse
//! fit (Fitzgibbon–Pilu–Fisher in the Halíř–Flusser form,
//! [`super::conic::fit_conic_direct`]) and the pencils of conics
//! ([`super::conic::real_line_pairs`]) need. It is the one cubic and 3×3 eigen-solver
//! of the crate; the Fig. 6.18 sweep's numbers depend on its arithmetic bit for bit
//! (`docs/sweeps.md`).

use nalgebra::{Matrix3, Vector3, SVD};

/// Iteration cap of the singular value decomposition of [`null_vector`]'s fallback.
const MAX_ITER: usize = 10_000;

/// The real roots of `x³ + a x² + b x + c = 0` (1 to 3 of them; a double root of three
/// real ones is reported twice). Closed form on the depressed cubic `y³ + p y + q`
/// (`x = y − a/3`): Cardano when its discriminant is positive (one real root),
/// trigonometric otherwise (three real roots); each root is then polished by four
/// Newton steps on the cubic.
///
/// The roots are in the order of the closed form, not sorted: the trigonometric roots
/// `2r cos((φ + 2πk)/3)` for `k = 0, 1, 2` (largest, smallest, middle before the
/// polish). The pencil's candidates ([`super::conic::real_line_pairs`]) keep this
/// order. For a cubic with leading coefficient `c₃ ≠ 0`, pass
/// `(c₂/c₃, c₁/c₃, c₀/c₃)`.
pub fn cubic_real_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    let p = b - a * a / 3.0;
    let q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c;
    let shift = -a / 3.0;
    let disc = (q / 2.0).powi(2) + (p / 3.0).powi(3);
    let mut roots = if disc > 0.0 {
        let s = disc.sqrt();
        vec![(-q / 2.0 + s).cbrt() + (-q / 2.0 - s).cbrt() + shift]
    } else if p == 0.0 {
        vec![shift]
    } else {
        let r = (-p / 3.0).sqrt();
        let phi = (-q / (2.0 * r * r * r)).clamp(-1.0, 1.0).acos();
        (0..3)
            .map(|k| 2.0 * r * ((phi + 2.0 * std::f64::consts::PI * k as f64) / 3.0).cos() + shift)
            .collect()
    };
    for x in &mut roots {
        for _ in 0..4 {
            let f = ((*x + a) * *x + b) * *x + c;
            let df = (3.0 * *x + 2.0 * a) * *x + b;
            if df == 0.0 {
                break;
            }
            let step = f / df;
            if !step.is_finite() {
                break;
            }
            *x -= step;
        }
    }
    roots
}

/// The coefficients `(a, b, c)` of the characteristic polynomial
/// `det(λI − M) = λ³ + a λ² + b λ + c`: `a = −tr M`, `b` the sum of the principal 2×2
/// minors, `c = −det M`.
pub fn characteristic_cubic(m: &Matrix3<f64>) -> (f64, f64, f64) {
    let minors = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)] + m[(0, 0)] * m[(2, 2)]
        - m[(0, 2)] * m[(2, 0)]
        + m[(1, 1)] * m[(2, 2)]
        - m[(1, 2)] * m[(2, 1)];
    (-m.trace(), minors, -m.determinant())
}

/// The unit null vector of a rank-2 matrix: the longest of the cross products of two of
/// its rows. When all three are short (rank ≤ 1 up to rounding: shorter than
/// `10⁻⁶ ‖A‖²`), the right singular vector of the smallest singular value, the unit `x`
/// minimizing `‖A x‖`. `None` only when neither can be computed (non-finite entries).
pub fn null_vector(a: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let (r0, r1, r2) = (
        a.row(0).transpose(),
        a.row(1).transpose(),
        a.row(2).transpose(),
    );
    let best = [r0.cross(&r1), r1.cross(&r2), r2.cross(&r0)]
        .into_iter()
        .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    let n = best.norm();
    if n.is_finite() && n > 1e-6 * a.norm_squared() {
        Some(best / n)
    } else {
        smallest_singular_vector(a)
    }
}

/// The unit vector `x` minimizing `‖A x‖` (right singular vector of the smallest
/// singular value).
fn smallest_singular_vector(a: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let svd = SVD::try_new(*a, false, true, f64::EPSILON, MAX_ITER)?;
    let v_t = svd.v_t?;
    let (i, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    Some(v_t.row(i).transpose().into_owned())
}

/// Every real eigenpair `(λ, v)` of `m` (`m v = λ v`, `|v| = 1`): the roots of
/// [`characteristic_cubic`] by [`cubic_real_roots`], each with the [`null_vector`] of
/// `m − λI`, ascending in `λ`; a root reported twice is kept once.
pub fn real_eigenpairs(m: &Matrix3<f64>) -> Vec<(f64, Vector3<f64>)> {
    let (a, b, c) = characteristic_cubic(m);
    let mut out: Vec<(f64, Vector3<f64>)> = Vec::with_capacity(3);
    for lambda in cubic_real_roots(a, b, c) {
        if out.iter().any(|(l, _)| *l == lambda) {
            continue;
        }
        if let Some(v) = null_vector(&(m - Matrix3::identity() * lambda)) {
            out.push((lambda, v));
        }
    }
    out.sort_by(|x, y| x.0.total_cmp(&y.0));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sorted(mut r: Vec<f64>) -> Vec<f64> {
        r.sort_by(f64::total_cmp);
        r
    }

    #[test]
    fn cubic_roots_of_known_polynomials() {
        // (x − 1)(x − 2)(x + 3) = x³ − 7x + 6
        let r = sorted(cubic_real_roots(0.0, -7.0, 6.0));
        assert_eq!(r.len(), 3);
        for (got, want) in r.iter().zip([-3.0, 1.0, 2.0]) {
            assert!((got - want).abs() < 1e-14, "{r:?}");
        }
        // 2(x − 1)(x − 2)(x − 3), divided by its leading coefficient.
        let r = sorted(cubic_real_roots(-12.0 / 2.0, 22.0 / 2.0, -12.0 / 2.0));
        assert_eq!(r.len(), 3);
        for (got, want) in r.iter().zip([1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-12, "{r:?}");
        }
        // (x − 2)(x² + 1) = x³ − 2x² + x − 2: one real root.
        let r = cubic_real_roots(-2.0, 1.0, -2.0);
        assert_eq!(r.len(), 1);
        assert!((r[0] - 2.0).abs() < 1e-14);
        // (x − 1)(x² + x + 2)
        let r = cubic_real_roots(0.0, 1.0, -2.0);
        assert_eq!(r.len(), 1);
        assert!((r[0] - 1.0).abs() < 1e-14);
        // (x − 1)³
        let r = cubic_real_roots(-3.0, 3.0, -1.0);
        assert!(r.iter().all(|x| (x - 1.0).abs() < 1e-5), "{r:?}");
        // (x − 1)²(x + 2) = x³ − 3x + 2: the double root twice.
        let r = sorted(cubic_real_roots(0.0, -3.0, 2.0));
        assert_eq!(r.len(), 3);
        for (got, want) in r.iter().zip([-2.0, 1.0, 1.0]) {
            assert!((got - want).abs() < 1e-7, "{r:?}");
        }
    }

    proptest! {
        /// Every root of a cubic with three well-separated real roots is found.
        #[test]
        fn cubic_roots_of_random_cubics(
            r0 in -10.0..10.0f64,
            gaps in proptest::array::uniform2(0.1..10.0f64),
        ) {
            let want = [r0, r0 + gaps[0], r0 + gaps[0] + gaps[1]];
            let a = -(want[0] + want[1] + want[2]);
            let b = want[0] * want[1] + want[0] * want[2] + want[1] * want[2];
            let c = -want[0] * want[1] * want[2];
            let got = sorted(cubic_real_roots(a, b, c));
            prop_assert_eq!(got.len(), 3);
            for (g, w) in got.iter().zip(want) {
                prop_assert!((g - w).abs() < 1e-9 * (1.0 + w.abs()), "{got:?} vs {want:?}");
            }
        }

        #[test]
        fn eigenpairs_of_random_matrices(e in proptest::collection::vec(-3.0..3.0f64, 9)) {
            let m = Matrix3::from_row_slice(&e);
            let pairs = real_eigenpairs(&m);
            // A real 3×3 matrix has at least one real eigenvalue.
            prop_assert!(!pairs.is_empty());
            for (l, v) in pairs {
                let res = (m * v - v * l).norm();
                prop_assert!(res < 1e-8 * (1.0 + m.norm()), "λ {l}, residual {res}");
            }
        }

        /// The null vector of a random rank-2 matrix `A = B P` (`P` the projector
        /// orthogonal to `n`) is `±n`.
        #[test]
        fn null_vector_of_rank_2_matrices(
            e in proptest::collection::vec(-3.0..3.0f64, 9),
            angles in proptest::array::uniform2(-3.2..3.2f64),
        ) {
            let b = Matrix3::from_row_slice(&e);
            prop_assume!(b.determinant().abs() > 1e-2);
            let n = Vector3::new(
                angles[0].cos() * angles[1].cos(),
                angles[0].sin() * angles[1].cos(),
                angles[1].sin(),
            );
            let a = b * (Matrix3::identity() - n * n.transpose());
            let v = null_vector(&a).unwrap();
            prop_assert!((v.norm() - 1.0).abs() < 1e-12);
            prop_assert!(v.cross(&n).norm() < 1e-8, "{v} vs {n}");
        }
    }

    #[test]
    fn null_vector_of_a_rank_1_matrix_is_in_its_null_space() {
        let a = Vector3::new(1.0, 2.0, -1.0) * Vector3::new(0.5, -1.0, 2.0).transpose();
        let v = null_vector(&a).unwrap();
        assert!((a * v).norm() < 1e-12);
        assert!((v.norm() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn eigenpairs_of_a_non_symmetric_matrix() {
        // Similar to diag(1, 2, 5) through a non-orthogonal basis.
        let p = Matrix3::new(1.0, 2.0, 0.0, 0.0, 1.0, 3.0, 1.0, 0.0, 1.0);
        let m = p * Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 5.0)) * p.try_inverse().unwrap();
        let pairs = real_eigenpairs(&m);
        assert_eq!(pairs.len(), 3);
        for ((l, v), (want, col)) in pairs.iter().zip([(1.0, 0), (2.0, 1), (5.0, 2)]) {
            assert!((l - want).abs() < 1e-12);
            let c = p.column(col).normalize();
            assert!(v.cross(&c).norm() < 1e-12);
        }
    }
}
