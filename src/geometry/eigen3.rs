//! Real eigenpairs of a general (non-symmetric) real 3×3 matrix, solved exactly:
//! the eigenvalues are the real roots of the characteristic cubic (closed form, then
//! polished by Newton's method), each eigenvector is the null vector of `M − λI`
//! taken as the largest cross product of two of its rows.
//!
//! nalgebra 0.35 only has a symmetric eigen-solver; this is what the direct ellipse
//! fit (Fitzgibbon–Pilu–Fisher in the Halir–Flusser form) and pencils of conics need.

use nalgebra::{Matrix3, Vector3};

/// The real roots of `x³ + a x² + b x + c = 0`, ascending (1 to 3 of them; a double
/// root is reported twice). Closed form (trigonometric when there are three real
/// roots, Cardano otherwise), each root then polished by Newton steps on the cubic.
pub fn cubic_real_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    // Depressed cubic t³ + p t + q with x = t − a/3.
    let shift = a / 3.0;
    let p = b - a * a / 3.0;
    let q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c;
    let disc = (q / 2.0).powi(2) + (p / 3.0).powi(3);
    let mut roots = if p == 0.0 && q == 0.0 {
        vec![0.0; 3]
    } else if disc < 0.0 {
        // Three distinct real roots (p < 0).
        let m = 2.0 * (-p / 3.0).sqrt();
        let theta = (3.0 * q / (p * m)).clamp(-1.0, 1.0).acos() / 3.0;
        (0..3)
            .map(|k| m * (theta - 2.0 * std::f64::consts::PI * k as f64 / 3.0).cos())
            .collect()
    } else {
        let s = disc.sqrt();
        let u = (-q / 2.0 + s).cbrt();
        let v = (-q / 2.0 - s).cbrt();
        if disc == 0.0 {
            // A double root.
            vec![u + v, -(u + v) / 2.0, -(u + v) / 2.0]
        } else {
            vec![u + v]
        }
    };
    for t in &mut roots {
        *t -= shift;
        for _ in 0..4 {
            let f = ((*t + a) * *t + b) * *t + c;
            let df = (3.0 * *t + 2.0 * a) * *t + b;
            if df == 0.0 {
                break;
            }
            let step = f / df;
            if !step.is_finite() {
                break;
            }
            *t -= step;
            if step.abs() <= 1e-15 * t.abs().max(1.0) {
                break;
            }
        }
    }
    roots.sort_by(f64::total_cmp);
    roots
}

/// The coefficients `(a, b, c)` of the characteristic polynomial
/// `det(λI − M) = λ³ + a λ² + b λ + c`.
pub fn characteristic_cubic(m: &Matrix3<f64>) -> (f64, f64, f64) {
    let minors = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)] + m[(0, 0)] * m[(2, 2)]
        - m[(0, 2)] * m[(2, 0)]
        + m[(1, 1)] * m[(2, 2)]
        - m[(1, 2)] * m[(2, 1)];
    (-m.trace(), minors, -m.determinant())
}

/// A unit vector spanning the null space of `a` when `a` has rank 2: the largest of the
/// cross products of two rows. `None` when every cross product vanishes (rank ≤ 1).
pub fn null_vector(a: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let r: [Vector3<f64>; 3] = [
        a.row(0).transpose(),
        a.row(1).transpose(),
        a.row(2).transpose(),
    ];
    let best = [r[0].cross(&r[1]), r[0].cross(&r[2]), r[1].cross(&r[2])]
        .into_iter()
        .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    let n = best.norm();
    (n > 0.0 && n.is_finite()).then(|| best / n)
}

/// Every real eigenpair `(λ, v)` of `m` (`m v = λ v`, `|v| = 1`), eigenvalues ascending.
/// Eigenvalues whose eigenspace is not one-dimensional are skipped.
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
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn cubic_roots_of_known_polynomials() {
        // (x − 1)(x − 2)(x + 3) = x³ − 7x + 6
        let r = cubic_real_roots(0.0, -7.0, 6.0);
        assert_eq!(r.len(), 3);
        for (got, want) in r.iter().zip([-3.0, 1.0, 2.0]) {
            assert!((got - want).abs() < 1e-14, "{r:?}");
        }
        // (x − 2)(x² + 1) = x³ − 2x² + x − 2: one real root.
        let r = cubic_real_roots(-2.0, 1.0, -2.0);
        assert_eq!(r.len(), 1);
        assert!((r[0] - 2.0).abs() < 1e-14);
        // (x − 1)³
        let r = cubic_real_roots(-3.0, 3.0, -1.0);
        assert!(r.iter().all(|x| (x - 1.0).abs() < 1e-5), "{r:?}");
    }

    proptest! {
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
