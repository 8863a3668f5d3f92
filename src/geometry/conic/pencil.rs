//! The degenerate members of a pencil of conics. Two conics `C₁`, `C₂` span the pencil
//! `C₁ − λC₂` of the conics through their four common points; for the three roots λ of
//! the cubic `det(C₁ − λC₂) = 0` the member is a pair of lines, each through two of the
//! common points. Chapter 5 takes the vanishing line `l_∞` of the planes orthogonal to
//! the axis, the vanishing point `v_∞` and (through the polar of `v_∞`) the imaged
//! symmetry axis `l_s` from the one such member made of two real lines
//! (`THESIS-ERRATA.md`, chapter 5; `coaxial::imaged`), and builds from them the
//! quadrangle of (5.1)–(5.2); `l_∞` meets the ellipses in the imaged circular points
//! `i`, `j` of the constraints (5.5) on `ω`.

use nalgebra::{Matrix3, Vector3};

use super::intersection::orthonormal_complement;
use crate::geometry::eigen3::{cubic_real_roots, null_vector};

/// The adjugate of a 3×3 matrix.
fn adjugate(m: &Matrix3<f64>) -> Matrix3<f64> {
    let c = |i: usize, j: usize| m.column(i).cross(&m.column(j));
    Matrix3::from_rows(&[
        c(1, 2).transpose(),
        c(2, 0).transpose(),
        c(0, 1).transpose(),
    ])
}

/// A degenerate member `D = C₁ − λ C₂` of the pencil that splits into two real lines
/// through the vertex `v` (the null vector of `D`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinePair {
    /// The pencil parameter λ.
    pub lambda: f64,
    /// The two lines, `D ∝ l₁ l₂ᵀ + l₂ l₁ᵀ`, each of unit norm.
    pub lines: [Vector3<f64>; 2],
    /// Their common point (unit norm), the null vector of `D`.
    pub vertex: Vector3<f64>,
}

/// The two real lines of a symmetric rank-2 conic `D` and their common point, in closed
/// form. The nonzero eigenvalues `μ₁`, `μ₂` are nearly the roots of
/// `μ² − tr(D) μ + c₂(D)` (`c₂` the sum of the principal 2×2 minors; the third
/// eigenvalue is zero up to the rounding of the pencil's λ). The eigenvector `e₁` of the
/// larger `|μ|` is the null vector of `D − μ₁I`, well separated from the others; in the
/// plane orthogonal to it `D` is a 2×2 symmetric block, diagonalized by one Jacobi
/// rotation, whose eigenvectors are the vertex `v` (the smaller `|μ|`) and `e₂`. Real
/// lines need `μ₁μ₂ < 0`; they are `√μ₊ e₊ ± √−μ₋ e₋`. `None` for complex-conjugate
/// lines or a rank ≤ 1 `D`.
fn split_rank2(d: &Matrix3<f64>) -> Option<([Vector3<f64>; 2], Vector3<f64>)> {
    let tr = d.trace();
    let c2 = d[(0, 0)] * d[(1, 1)] - d[(0, 1)] * d[(1, 0)] + d[(0, 0)] * d[(2, 2)]
        - d[(0, 2)] * d[(2, 0)]
        + d[(1, 1)] * d[(2, 2)]
        - d[(1, 2)] * d[(2, 1)];
    if c2.is_nan() || c2 >= 0.0 {
        return None;
    }
    let guess = 0.5 * (tr + tr.signum() * (tr * tr - 4.0 * c2).sqrt());
    let e1 = null_vector(&(d - Matrix3::identity() * guess))?;
    let mu1 = e1.dot(&(d * e1));
    let (u1, u2) = orthonormal_complement(&e1);
    let (b00, b01, b11) = (u1.dot(&(d * u1)), u1.dot(&(d * u2)), u2.dot(&(d * u2)));
    let theta = 0.5 * (2.0 * b01).atan2(b00 - b11);
    let (s, c) = theta.sin_cos();
    let (p, q) = (u1 * c + u2 * s, u2 * c - u1 * s);
    let (mu_p, mu_q) = (
        b00 * c * c + 2.0 * b01 * s * c + b11 * s * s,
        b00 * s * s - 2.0 * b01 * s * c + b11 * c * c,
    );
    let ((mu2, e2), vertex) = if mu_p.abs() >= mu_q.abs() {
        ((mu_p, p), q)
    } else {
        ((mu_q, q), p)
    };
    if mu2.is_nan() || mu1 * mu2 >= 0.0 {
        return None;
    }
    let ((mu_pos, e_pos), (mu_neg, e_neg)) = if mu1 > 0.0 {
        ((mu1, e1), (mu2, e2))
    } else {
        ((mu2, e2), (mu1, e1))
    };
    let a = e_pos * mu_pos.sqrt();
    let b = e_neg * (-mu_neg).sqrt();
    Some(([(a + b).normalize(), (a - b).normalize()], vertex))
}

/// The degenerate members of the pencil `C₁ − λ C₂` that are pairs of real lines, in the
/// order of the roots of [`cubic_real_roots`].
///
/// `det(C₁ − λ C₂) = det C₁ − λ tr(adj(C₁) C₂) + λ² tr(C₁ adj(C₂)) − λ³ det C₂`; for each
/// real root λ, `D = C₁ − λC₂` has rank 2. Its nonzero eigenvalues `σ₁ > 0 > σ₂`
/// (eigenvectors `e₁`, `e₂`) give the lines `√σ₁ e₁ ± √−σ₂ e₂`; eigenvalues of one
/// sign mean a pair of complex-conjugate lines, which is skipped.
pub fn real_line_pairs(c1: &Matrix3<f64>, c2: &Matrix3<f64>) -> Vec<LinePair> {
    let k3 = -c2.determinant();
    let k2 = (c1 * adjugate(c2)).trace();
    let k1 = -(adjugate(c1) * c2).trace();
    let k0 = c1.determinant();
    if k3 == 0.0 || !k3.is_finite() {
        return Vec::new();
    }
    let mut out = Vec::new();
    for lambda in cubic_real_roots(k2 / k3, k1 / k3, k0 / k3) {
        let d = c1 - c2 * lambda;
        let d = (d + d.transpose()) * 0.5;
        if let Some(pair) = split_rank2(&d) {
            out.push(LinePair {
                lambda,
                lines: pair.0,
                vertex: pair.1,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn line_pairs_pass_through_the_common_points() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..50 {
            // Two random real lines and a conic: C₂ random, C₁ = C₂ + λ (l mᵀ + m lᵀ).
            let l = Vector3::new(rng.random(), rng.random(), rng.random::<f64>() - 0.5);
            let m = Vector3::new(rng.random(), rng.random::<f64>() - 0.5, rng.random());
            let c2 = Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, -0.5));
            let c1 = c2 * 0.7 + (l * m.transpose() + m * l.transpose()) * 0.3;
            let pairs = real_line_pairs(&c1, &c2);
            let found = pairs.iter().any(|p| {
                (p.lambda - 0.7).abs() < 1e-9
                    && p.lines
                        .iter()
                        .any(|x| x.cross(&l.normalize()).norm() < 1e-8)
                    && p.lines
                        .iter()
                        .any(|x| x.cross(&m.normalize()).norm() < 1e-8)
            });
            assert!(found, "{pairs:?}");
        }
    }

    /// Oracle for `split_rank2`: nalgebra's iterative symmetric eigen-solver.
    fn split_by_eigen(d: &Matrix3<f64>) -> Option<([Vector3<f64>; 2], Vector3<f64>)> {
        let eig = nalgebra::SymmetricEigen::new(*d);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| {
            eig.eigenvalues[a]
                .abs()
                .total_cmp(&eig.eigenvalues[b].abs())
        });
        let (a, b) = (order[1], order[2]);
        if eig.eigenvalues[a] * eig.eigenvalues[b] >= 0.0 {
            return None;
        }
        let (pos, neg) = if eig.eigenvalues[a] > 0.0 {
            (a, b)
        } else {
            (b, a)
        };
        let e1 = eig.eigenvectors.column(pos) * eig.eigenvalues[pos].sqrt();
        let e2 = eig.eigenvectors.column(neg) * (-eig.eigenvalues[neg]).sqrt();
        Some((
            [(e1 + e2).normalize(), (e1 - e2).normalize()],
            eig.eigenvectors.column(order[0]).into_owned(),
        ))
    }

    proptest::proptest! {
        /// Random rank-2 symmetric `D = μ₁ e₁e₁ᵀ + μ₂ e₂e₂ᵀ` (plus a rounding-sized third
        /// eigenvalue), with `|μ₂/μ₁|` down to 1e-9 (a near-double line): the closed form
        /// gives the eigen-solver's vertex and lines to the conditioning of the problem.
        #[test]
        fn split_rank2_matches_the_eigen_solver(
            angles in proptest::array::uniform3(-3.2..3.2f64),
            mu1 in 1e-3..1e4f64,
            log_ratio in -9.0..0.0f64,
            sign in proptest::bool::ANY,
            eps in -1e-15..1e-15f64,
        ) {
            let r = nalgebra::Rotation3::from_euler_angles(angles[0], angles[1], angles[2]);
            let mu2 = -mu1 * 10f64.powf(log_ratio);
            let (mu1, mu2) = if sign { (mu1, mu2) } else { (-mu1, -mu2) };
            let e = |i: usize| r.matrix().column(i).into_owned();
            let d = e(0) * e(0).transpose() * mu1
                + e(1) * e(1).transpose() * mu2
                + e(2) * e(2).transpose() * (eps * mu1.abs());
            let d = (d + d.transpose()) * 0.5;
            let (lines, vertex) = split_rank2(&d).expect("a real pair");
            let (want_lines, want_vertex) = split_by_eigen(&d).expect("a real pair");
            // Eigenvector sensitivity: rounding of D over the gap |μ₂|.
            let tol = 1e-13 * mu1.abs() / mu2.abs() + 1e-13;
            proptest::prop_assert!(vertex.cross(&want_vertex).norm() < tol);
            proptest::prop_assert!(vertex.cross(&e(2)).norm() < tol);
            for l in lines {
                let best = want_lines
                    .iter()
                    .map(|m| l.cross(m).norm())
                    .fold(f64::INFINITY, f64::min);
                proptest::prop_assert!(best < tol, "{l} vs {want_lines:?}");
                // Each line passes through the vertex and is a factor of D.
                proptest::prop_assert!(l.dot(&vertex).abs() < tol);
            }
            // D ∝ l₁l₂ᵀ + l₂l₁ᵀ.
            let m = lines[0] * lines[1].transpose() + lines[1] * lines[0].transpose();
            let k = (m.transpose() * d).trace() / m.norm_squared();
            proptest::prop_assert!((m * k - d).norm() < 1e-12 * d.norm());
        }

        /// A definite block (two eigenvalues of one sign) is a complex-conjugate pair.
        #[test]
        fn split_rank2_rejects_complex_pairs(
            angles in proptest::array::uniform3(-3.2..3.2f64),
            mu1 in 1e-3..1e4f64,
            ratio in 1e-6..1.0f64,
        ) {
            let r = nalgebra::Rotation3::from_euler_angles(angles[0], angles[1], angles[2]);
            let e = |i: usize| r.matrix().column(i).into_owned();
            let d = e(0) * e(0).transpose() * mu1 + e(1) * e(1).transpose() * (mu1 * ratio);
            proptest::prop_assert!(split_rank2(&((d + d.transpose()) * 0.5)).is_none());
        }
    }

    /// `sym(l mᵀ)`: the degenerate conic of the two lines `l`, `m`.
    fn line_pair(l: &Vector3<f64>, m: &Vector3<f64>) -> Matrix3<f64> {
        l * m.transpose() + m * l.transpose()
    }

    proptest! {
        /// Two conics through four real points in general position: the three degenerate
        /// members of their pencil are the three pairs of lines through them, and each
        /// line of each member contains two of the points, its vertex the other two
        /// lines' intersection.
        #[test]
        fn line_pairs_of_a_pencil_contain_its_base_points(
            xy in proptest::array::uniform8(-1.0..1.0f64),
            alpha in proptest::array::uniform2(0.2..3.0f64),
        ) {
            let p: Vec<Vector3<f64>> =
                (0..4).map(|i| Vector3::new(xy[2 * i], xy[2 * i + 1], 1.0)).collect();
            // General position: no three points nearly collinear.
            for (i, j, k) in [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)] {
                prop_assume!(p[i].cross(&p[j]).dot(&p[k]).abs() > 0.05);
            }
            prop_assume!((alpha[0] - alpha[1]).abs() > 0.1);
            let l = |i: usize, j: usize| p[i].cross(&p[j]).normalize();
            let d1 = line_pair(&l(0, 1), &l(2, 3));
            let d2 = line_pair(&l(0, 2), &l(1, 3));
            let c1 = d1 + d2 * alpha[0];
            let c2 = d1 - d2 * alpha[1];
            let pairs = real_line_pairs(&c1, &c2);
            prop_assert_eq!(pairs.len(), 3, "{:?}", pairs);
            let mut found = [false; 3];
            for pair in &pairs {
                let d = c1 - c2 * pair.lambda;
                for x in &p {
                    prop_assert!(x.dot(&(d * x)).abs() < 1e-9 * d.norm() * x.norm_squared());
                }
                for line in pair.lines {
                    let on: Vec<usize> = (0..4)
                        .filter(|&i| line.dot(&p[i]).abs() < 1e-7 * p[i].norm())
                        .collect();
                    prop_assert_eq!(on.len(), 2, "{} meets {:?}", line, on);
                    let other = if on.contains(&0) { *on.iter().find(|&&i| i != 0).unwrap() }
                        else { 6 - on.iter().sum::<usize>() };
                    found[other - 1] = true;
                    prop_assert!(line.dot(&pair.vertex).abs() < 1e-7);
                }
            }
            prop_assert!(found.iter().all(|f| *f), "{:?}", found);
        }

        /// The images of two coaxial circles: one line of a real pair is the vanishing
        /// line `K⁻ᵀ n` of their planes, and it meets both images in the same complex
        /// point, the imaged circular point (chapter 5).
        #[test]
        fn coaxial_circles_give_the_vanishing_line(
            angles in proptest::array::uniform3(-0.5..0.5f64),
            offset in proptest::array::uniform2(-0.1..0.1f64),
            depth in 0.6..2.0f64,
            radii in proptest::array::uniform2(0.03..0.12f64),
            height in 0.03..0.2f64,
        ) {
            let k = Matrix3::new(468.2, 1.0, 310.0, 0.0, 427.2, 230.0, 0.0, 0.0, 1.0);
            let camera_from_target = nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::new(offset[0], offset[1], depth),
                nalgebra::UnitQuaternion::from_euler_angles(angles[0], angles[1], angles[2]),
            );
            let image = |r: f64, h: f64| {
                crate::geometry::conic::circle_image(
                    &k, &camera_from_target, &Vector3::new(0.0, 0.0, h), r,
                ).unwrap()
            };
            let (c1, c2) = (image(radii[0], height), image(radii[1], 0.0));
            let n = camera_from_target.rotation * Vector3::z();
            let l_inf = (k.try_inverse().unwrap().transpose() * n).normalize();
            let pairs = real_line_pairs(&c1, &c2);
            let line = pairs
                .iter()
                .flat_map(|p| p.lines)
                .min_by(|a, b| a.cross(&l_inf).norm().total_cmp(&b.cross(&l_inf).norm()));
            let line = line.expect("a real pair");
            prop_assert!(line.cross(&l_inf).norm() < 1e-6, "{} vs {}", line, l_inf);
            let crate::geometry::conic::LineConicIntersection::Complex(i) =
                crate::geometry::conic::intersect_line(&c1, &line)
            else {
                return Err(TestCaseError::fail("the vanishing line misses the image"));
            };
            prop_assert!(i.relative_residual(&c2) < 1e-6);
        }
    }
}
