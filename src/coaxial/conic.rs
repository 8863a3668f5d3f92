//! Projective conics (thesis §2.1.3): the image of a 3D circle, the least-squares fit of
//! an ellipse to points (`fit_conic_direct`, [FPF99] in the numerically stable form of
//! Halír–Flusser), intersections with lines, and the degenerate members of the pencil
//! `C₁ − λ C₂` of two conics.
//!
//! A conic is a symmetric 3×3 matrix `C` with `x̃ᵀ C x̃ = 0` for its points `x̃ = [u, v, 1]`
//! (pixels); lines are homogeneous 3-vectors `l` with `lᵀ x̃ = 0`.

use nalgebra::{Isometry3, Matrix3, Vector2, Vector3, SVD};

/// Iteration cap of the eigen and singular value routines.
const MAX_ITER: usize = 10_000;

/// A complex projective point `p + i q` (for example an imaged circular point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComplexPoint {
    /// Real part.
    pub re: Vector3<f64>,
    /// Imaginary part.
    pub im: Vector3<f64>,
}

impl ComplexPoint {
    /// `xᵀ A x` for a symmetric `A`, as (real, imaginary) parts:
    /// `(pᵀAp − qᵀAq, 2 pᵀAq)`.
    pub fn quadratic(&self, a: &Matrix3<f64>) -> (f64, f64) {
        let (p, q) = (self.re, self.im);
        (p.dot(&(a * p)) - q.dot(&(a * q)), 2.0 * p.dot(&(a * q)))
    }

    /// `|xᵀ A x| / (pᵀAp + qᵀAq)`: how far the point is from lying on the conic `A`,
    /// independent of the scale of `x` (0 when it lies on it).
    pub fn relative_residual(&self, a: &Matrix3<f64>) -> f64 {
        let (re, im) = self.quadratic(a);
        let (p, q) = (self.re, self.im);
        let norm = p.dot(&(a * p)).abs() + q.dot(&(a * q)).abs();
        re.hypot(im) / norm.max(f64::MIN_POSITIVE)
    }
}

/// Where a line meets a conic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LineConicIntersection {
    /// Two real points (homogeneous; equal when the line is tangent).
    Real([Vector3<f64>; 2]),
    /// A pair of complex-conjugate points `p ± i q`; the one returned is `p + i q`.
    Complex(ComplexPoint),
}

/// Two points spanning a line `l` (orthonormal, both orthogonal to `l`).
fn line_basis(l: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    orthonormal_complement(&l.normalize())
}

/// An orthonormal basis `(a, b)` of the plane orthogonal to the unit vector `n`, with
/// `a × b = n`.
fn orthonormal_complement(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let seed = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let a = n.cross(&seed).normalize();
    let b = n.cross(&a);
    (a, b)
}

/// The points of the line `l` on the conic `c`: with `x = a + t b` (a basis of `l`),
/// `(bᵀCb) t² + 2 (aᵀCb) t + aᵀCa = 0`.
pub fn intersect_line(c: &Matrix3<f64>, l: &Vector3<f64>) -> LineConicIntersection {
    let (a, b) = line_basis(l);
    let (caa, cab, cbb) = (a.dot(&(c * a)), a.dot(&(c * b)), b.dot(&(c * b)));
    // Homogeneous in (μ, ν): x = μ a + ν b, caa μ² + 2 cab μ ν + cbb ν² = 0. Solve for the
    // larger leading coefficient to stay away from the root at infinity.
    let disc = cab * cab - caa * cbb;
    let (lead, base, other) = if cbb.abs() >= caa.abs() {
        (cbb, a, b)
    } else {
        (caa, b, a)
    };
    // lead·t² + 2 cab t + tail = 0 with x = base + t other.
    if disc >= 0.0 {
        let s = disc.sqrt();
        let q = -(cab + cab.signum() * s);
        let tail = if cbb.abs() >= caa.abs() { caa } else { cbb };
        let (t1, t2) = if q == 0.0 {
            (0.0, 0.0)
        } else {
            (q / lead, tail / q)
        };
        LineConicIntersection::Real([base + other * t1, base + other * t2])
    } else {
        let s = (-disc).sqrt();
        LineConicIntersection::Complex(ComplexPoint {
            re: base + other * (-cab / lead),
            im: other * (s / lead),
        })
    }
}

/// The image of the circle of radius `radius` centred at `(0, 0, height)` in the plane
/// `z = height` of frame `T`, seen by a camera with intrinsics `k` at `target_from_camera`:
/// with the plane-to-image homography `G = K [r₁ r₂ (h r₃ + t)]` (columns of
/// `camera_from_target`), `C = G⁻ᵀ diag(1, 1, −r²) G⁻¹`, scaled to unit Frobenius norm.
/// `None` when the camera lies in the circle's plane (the image is a segment).
pub fn project_circle(
    k: &Matrix3<f64>,
    target_from_camera: &Isometry3<f64>,
    radius: f64,
    height: f64,
) -> Option<Matrix3<f64>> {
    let cft = target_from_camera.inverse();
    let r = cft.rotation.to_rotation_matrix().into_inner();
    let t = cft.translation.vector;
    let g = k * Matrix3::from_columns(&[
        r.column(0).into_owned(),
        r.column(1).into_owned(),
        r.column(2) * height + t,
    ]);
    let g_inv = g.try_inverse()?;
    let c = g_inv.transpose()
        * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -radius * radius))
        * g_inv;
    let c = (c + c.transpose()) * 0.5;
    let n = c.norm();
    (n.is_finite() && n > 0.0).then(|| c / n)
}

/// The conic through the coefficients `[a, b, c, d, e, f]` of
/// `a u² + b u v + c v² + d u + e v + f = 0`.
fn conic_from_coefficients(k: &[f64; 6]) -> Matrix3<f64> {
    let [a, b, c, d, e, f] = *k;
    Matrix3::new(
        a,
        b / 2.0,
        d / 2.0,
        b / 2.0,
        c,
        e / 2.0,
        d / 2.0,
        e / 2.0,
        f,
    )
}

/// Why an ellipse could not be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConicFitError {
    #[error("{got} points cannot fix an ellipse (at least 5 are needed)")]
    TooFewPoints { got: usize },
    #[error("point {index} is not finite")]
    NonFinite { index: usize },
    #[error("the points do not determine an ellipse ({reason})")]
    Degenerate { reason: &'static str },
}

/// Direct least-squares ellipse fit ([FPF99], the method the thesis' simulator uses in
/// §6.1.2), in the numerically stable form of Halír & Flusser (1998): minimize the
/// algebraic distance `Σ (aᵀ d_k)²` subject to `4ac − b² = 1`, which always returns an
/// ellipse. The points are first translated to their centroid and scaled to unit RMS
/// radius (Hartley's conditioning); the conic is mapped back to pixels and scaled to
/// unit Frobenius norm.
///
/// The vision pipeline (`src/vision/`) fits ellipses from image edges; this routine
/// serves the analytic (projected) sensing of coaxial targets.
pub fn fit_conic_direct(points: &[Vector2<f64>]) -> Result<Matrix3<f64>, ConicFitError> {
    if points.len() < 5 {
        return Err(ConicFitError::TooFewPoints { got: points.len() });
    }
    if let Some(index) = points
        .iter()
        .position(|p| !(p.x.is_finite() && p.y.is_finite()))
    {
        return Err(ConicFitError::NonFinite { index });
    }
    let n = points.len() as f64;
    let centroid = points.iter().sum::<Vector2<f64>>() / n;
    let rms = (points
        .iter()
        .map(|p| (p - centroid).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    if rms <= 0.0 {
        return Err(ConicFitError::Degenerate {
            reason: "all points coincide",
        });
    }
    let scale = std::f64::consts::SQRT_2 / rms;
    // Scatter matrices of the quadratic part D1 = [x², xy, y²] and linear part D2 = [x, y, 1].
    let mut s1 = Matrix3::<f64>::zeros();
    let mut s2 = Matrix3::<f64>::zeros();
    let mut s3 = Matrix3::<f64>::zeros();
    // The symmetric s1, s3 accumulate their upper triangles only (the same products in
    // the same order as the full outer products, so the same bits), s3's last column and
    // s2's are products with 1.
    for p in points {
        let q = (p - centroid) * scale;
        let d1 = [q.x * q.x, q.x * q.y, q.y * q.y];
        let d2 = [q.x, q.y];
        for i in 0..3 {
            for j in i..3 {
                s1[(i, j)] += d1[i] * d1[j];
            }
            for j in 0..2 {
                s2[(i, j)] += d1[i] * d2[j];
            }
            s2[(i, 2)] += d1[i];
        }
        s3[(0, 0)] += d2[0] * d2[0];
        s3[(0, 1)] += d2[0] * d2[1];
        s3[(1, 1)] += d2[1] * d2[1];
        s3[(0, 2)] += d2[0];
        s3[(1, 2)] += d2[1];
        s3[(2, 2)] += 1.0;
    }
    for (i, j) in [(1, 0), (2, 0), (2, 1)] {
        s1[(i, j)] = s1[(j, i)];
        s3[(i, j)] = s3[(j, i)];
    }
    let s3_inv = s3.try_inverse().ok_or(ConicFitError::Degenerate {
        reason: "the points are collinear",
    })?;
    let t = -s3_inv * s2.transpose();
    let m = s1 + s2 * t;
    // Premultiply by C1⁻¹ for C1 = [[0, 0, 2], [0, −1, 0], [2, 0, 0]].
    let m = Matrix3::new(
        m[(2, 0)] / 2.0,
        m[(2, 1)] / 2.0,
        m[(2, 2)] / 2.0,
        -m[(1, 0)],
        -m[(1, 1)],
        -m[(1, 2)],
        m[(0, 0)] / 2.0,
        m[(0, 1)] / 2.0,
        m[(0, 2)] / 2.0,
    );
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for lambda in real_eigenvalues(&m) {
        let Some(a1) = rank2_null_vector(&(m - Matrix3::identity() * lambda)) else {
            continue;
        };
        let cond = 4.0 * a1.x * a1.z - a1.y * a1.y;
        if cond > 0.0 && best.is_none_or(|(c, _)| cond > c) {
            best = Some((cond, a1));
        }
    }
    let (_, a1) = best.ok_or(ConicFitError::Degenerate {
        reason: "no ellipse-specific solution",
    })?;
    let a2 = t * a1;
    let conditioned = conic_from_coefficients(&[a1.x, a1.y, a1.z, a2.x, a2.y, a2.z]);
    // Undo the conditioning x' = S (x − c): C = Sᵀ C' S with S the 3×3 similarity.
    let s = Matrix3::new(
        scale,
        0.0,
        -scale * centroid.x,
        0.0,
        scale,
        -scale * centroid.y,
        0.0,
        0.0,
        1.0,
    );
    let c = s.transpose() * conditioned * s;
    let c = (c + c.transpose()) * 0.5;
    Ok(c / c.norm())
}

/// The null vector of a rank-2 matrix: the longest cross product of two of its rows
/// (unit norm), or [`null_vector`] (SVD) when all three are short (rank ≤ 1 up to
/// rounding). The per-frame ellipse fit calls it twice per rim.
fn rank2_null_vector(a: &Matrix3<f64>) -> Option<Vector3<f64>> {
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
        null_vector(a)
    }
}

/// The unit vector `x` minimizing `‖A x‖` (right singular vector of the smallest
/// singular value).
pub fn null_vector(a: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let svd = SVD::try_new(*a, false, true, f64::EPSILON, MAX_ITER)?;
    let v_t = svd.v_t?;
    let (i, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    Some(v_t.row(i).transpose().into_owned())
}

/// Real roots of `c₃ x³ + c₂ x² + c₁ x + c₀` (`c₃ ≠ 0`), each polished by Newton steps.
pub fn cubic_real_roots(c3: f64, c2: f64, c1: f64, c0: f64) -> Vec<f64> {
    let (a, b, c) = (c2 / c3, c1 / c3, c0 / c3);
    // Depressed cubic x = y − a/3: y³ + p y + q = 0.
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

/// Real eigenvalues of a 3×3 matrix, from its characteristic polynomial
/// `λ³ − tr(M) λ² + c₂(M) λ − det(M)`.
fn real_eigenvalues(m: &Matrix3<f64>) -> Vec<f64> {
    let tr = m.trace();
    let minors = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)] + m[(0, 0)] * m[(2, 2)]
        - m[(0, 2)] * m[(2, 0)]
        + m[(1, 1)] * m[(2, 2)]
        - m[(1, 2)] * m[(2, 1)];
    cubic_real_roots(1.0, -tr, minors, -m.determinant())
}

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
    let e1 = rank2_null_vector(&(d - Matrix3::identity() * guess))?;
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

/// The degenerate members of the pencil `C₁ − λ C₂` that are pairs of real lines.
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
    for lambda in cubic_real_roots(k3, k2, k1, k0) {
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

    use nalgebra::{Point3, Translation3, UnitQuaternion};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn k62() -> Matrix3<f64> {
        Matrix3::new(468.2, 1.0, 310.0, 0.0, 427.2, 230.0, 0.0, 0.0, 1.0)
    }

    fn pose() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.3, -0.9, 0.6),
            UnitQuaternion::from_euler_angles(1.9, 0.2, 0.1),
        )
    }

    fn pixel(k: &Matrix3<f64>, tfc: &Isometry3<f64>, p: Point3<f64>) -> Vector2<f64> {
        let q = k * (tfc.inverse() * p).coords;
        Vector2::new(q.x / q.z, q.y / q.z)
    }

    #[test]
    fn projected_circle_contains_the_projected_points() {
        let (k, tfc) = (k62(), pose());
        let c = project_circle(&k, &tfc, 0.1, 0.25).unwrap();
        for a in 0..12 {
            let phi = a as f64 * 0.5;
            let px = pixel(
                &k,
                &tfc,
                Point3::new(0.1 * phi.cos(), 0.1 * phi.sin(), 0.25),
            );
            let x = Vector3::new(px.x, px.y, 1.0);
            assert!(x.dot(&(c * x)).abs() / (c.norm() * x.norm_squared()) < 1e-14);
        }
    }

    #[test]
    fn direct_fit_recovers_the_projected_circle() {
        let (k, tfc) = (k62(), pose());
        let truth = project_circle(&k, &tfc, 0.1, 0.25).unwrap();
        // A partial arc (as under self-occlusion), exact points.
        let pts: Vec<Vector2<f64>> = (0..40)
            .map(|j| {
                let phi = -1.0 + 2.5 * j as f64 / 39.0;
                pixel(
                    &k,
                    &tfc,
                    Point3::new(0.1 * phi.cos(), 0.1 * phi.sin(), 0.25),
                )
            })
            .collect();
        let fit = fit_conic_direct(&pts).unwrap();
        let sign = if (fit.transpose() * truth).trace() < 0.0 {
            -1.0
        } else {
            1.0
        };
        assert!((fit * sign - truth).norm() < 1e-9, "{fit} vs {truth}");
        // Noisy points: the fitted ellipse passes within a fraction of a pixel.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let noisy: Vec<Vector2<f64>> = pts
            .iter()
            .map(|p| p + Vector2::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2)))
            .collect();
        let fit = fit_conic_direct(&noisy).unwrap();
        let c = truth_center(&truth);
        let cf = truth_center(&fit);
        assert!(
            (c - cf).norm() < 3.0,
            "centre {} vs {}",
            c.transpose(),
            cf.transpose()
        );
        assert!(matches!(
            fit_conic_direct(&pts[..4]),
            Err(ConicFitError::TooFewPoints { got: 4 })
        ));
    }

    fn truth_center(c: &Matrix3<f64>) -> Vector2<f64> {
        let x = c.try_inverse().unwrap() * Vector3::z();
        Vector2::new(x.x / x.z, x.y / x.z)
    }

    #[test]
    fn cubic_roots() {
        let r = cubic_real_roots(2.0, -12.0, 22.0, -12.0); // 2(x−1)(x−2)(x−3)
        let mut r = r.clone();
        r.sort_by(f64::total_cmp);
        assert_eq!(r.len(), 3);
        for (a, b) in r.iter().zip([1.0, 2.0, 3.0]) {
            assert!((a - b).abs() < 1e-12);
        }
        let r = cubic_real_roots(1.0, 0.0, 1.0, -2.0); // (x−1)(x²+x+2)
        assert_eq!(r.len(), 1);
        assert!((r[0] - 1.0).abs() < 1e-14);
    }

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

    #[test]
    fn line_intersections() {
        let c = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)); // unit circle
        match intersect_line(&c, &Vector3::new(1.0, 0.0, -0.5)) {
            LineConicIntersection::Real(p) => {
                for x in p {
                    let x = x / x.z;
                    assert!(
                        (x.x - 0.5).abs() < 1e-12 && (x.y.abs() - 0.75f64.sqrt()).abs() < 1e-12
                    );
                }
            }
            other => panic!("{other:?}"),
        }
        match intersect_line(&c, &Vector3::new(0.0, 0.0, 1.0)) {
            // The line at infinity meets the circle at the circular points (1, ±i, 0).
            LineConicIntersection::Complex(z) => {
                assert!(z.relative_residual(&c) < 1e-12);
                assert!(
                    z.relative_residual(&Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -4.0)))
                        < 1e-12
                );
            }
            other => panic!("{other:?}"),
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
}
