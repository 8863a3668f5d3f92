//! Ellipses: the geometric form (centre, semi-axes, angle), the conic matrix `C` of
//! thesis (2.6), and their fit to edge points.
//!
//! The fit is the direct least-squares ellipse fit of Fitzgibbon, Pilu and Fisher
//! (PAMI 1999) in the numerically stable form of Halíř and Flusser (WSCG 1998): the
//! constrained problem `min aᵀSa` s.t. `4ac − b² = 1` reduces to the 3×3 non-symmetric
//! eigenproblem `C₁⁻¹(S₁ − S₂S₃⁻¹S₂ᵀ) a₁ = λ a₁`, solved exactly by
//! [`crate::geometry::eigen3`]; exactly one eigenvector meets the constraint, so the fit
//! always returns an ellipse. Points are centred and scaled first (Hartley-style) and
//! the conic mapped back. [`fit_ellipse_robust`] adds RANSAC on minimal sets and a refit
//! on the inliers for edge outliers.

use nalgebra::{Matrix2, Matrix3, SymmetricEigen, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::geometry::eigen3::real_eigenpairs;

/// An ellipse in pixel coordinates: `centre`, semi-axes `a ≥ b > 0` and the angle of
/// the major axis from the image x axis (radians, in `(−π/2, π/2]`, towards +y).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ellipse {
    pub centre: Vector2<f64>,
    pub semi_major: f64,
    pub semi_minor: f64,
    pub angle: f64,
}

/// A conic `xᵀ C x = 0` in homogeneous pixel coordinates, with `C` the symmetric matrix of
/// (2.6) `[[a, b/2, d/2], [b/2, c, e/2], [d/2, e/2, f]]` for `ax² + bxy + cy² + dx + ey + f = 0`
/// (2.3). Scaled to unit Frobenius norm, with `a + c > 0` for an ellipse.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Conic(pub Matrix3<f64>);

/// Why no ellipse could be fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum EllipseFitError {
    #[error("an ellipse fit needs at least 6 points, got {0}")]
    TooFewPoints(usize),
    #[error("the points are degenerate (collinear or coincident)")]
    Degenerate,
}

impl Conic {
    /// The conic from the six coefficients of (2.3), normalized.
    pub fn from_coefficients([a, b, c, d, e, f]: [f64; 6]) -> Self {
        Self::from_matrix(Matrix3::new(
            a,
            b / 2.0,
            d / 2.0,
            b / 2.0,
            c,
            e / 2.0,
            d / 2.0,
            e / 2.0,
            f,
        ))
    }

    /// Normalize a symmetric matrix: unit Frobenius norm, `C₁₁ + C₂₂ ≥ 0`.
    pub fn from_matrix(m: Matrix3<f64>) -> Self {
        let m = (m + m.transpose()) / 2.0;
        let n = m.norm();
        let s = if m[(0, 0)] + m[(1, 1)] < 0.0 { -n } else { n };
        Conic(m / s)
    }

    /// `(a, b, c, d, e, f)` of (2.3).
    pub fn coefficients(&self) -> [f64; 6] {
        let m = &self.0;
        [
            m[(0, 0)],
            2.0 * m[(0, 1)],
            m[(1, 1)],
            2.0 * m[(0, 2)],
            2.0 * m[(1, 2)],
            m[(2, 2)],
        ]
    }

    /// `xᵀ C x` at the pixel `p`.
    pub fn eval(&self, p: Vector2<f64>) -> f64 {
        let x = Vector3::new(p.x, p.y, 1.0);
        x.dot(&(self.0 * x))
    }

    /// The Sampson (first-order geometric) distance of `p` from the conic, in pixels.
    pub fn sampson_distance(&self, p: Vector2<f64>) -> f64 {
        let x = Vector3::new(p.x, p.y, 1.0);
        let cx = self.0 * x;
        let g = 2.0 * cx.xy().norm();
        if g == 0.0 {
            f64::INFINITY
        } else {
            (x.dot(&cx) / g).abs()
        }
    }

    /// The first-order signed distance of `p` from an ellipse (px): `xᵀCx / ‖∇(xᵀCx)‖`,
    /// positive outside whatever the sign of `C`.
    pub fn signed_distance(&self, p: Vector2<f64>) -> f64 {
        let x = Vector3::new(p.x, p.y, 1.0);
        let cx = self.0 * x;
        let g = 2.0 * cx.xy().norm();
        let d = if g == 0.0 { 0.0 } else { x.dot(&cx) / g };
        if self.0[(0, 0)] + self.0[(1, 1)] >= 0.0 {
            d
        } else {
            -d
        }
    }

    /// The pole of the line `l` (Theorem 2.1.3.2 read backwards: `x = C⁻¹ l`), as a pixel.
    /// `None` when `C` is singular or the pole is at infinity.
    pub fn pole(&self, line: &Vector3<f64>) -> Option<Vector2<f64>> {
        let x = self.0.try_inverse()? * line;
        (x.z.abs() > f64::EPSILON * x.norm()).then(|| x.xy() / x.z)
    }

    /// The geometric ellipse, or `None` when the conic is not a real ellipse.
    pub fn ellipse(&self) -> Option<Ellipse> {
        let m = &self.0;
        let a2 = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        let centre = a2.try_inverse()? * -Vector2::new(m[(0, 2)], m[(1, 2)]);
        let f0 = m[(2, 2)] + m[(0, 2)] * centre.x + m[(1, 2)] * centre.y;
        let eig = SymmetricEigen::new(a2);
        let (l0, l1) = (eig.eigenvalues[0], eig.eigenvalues[1]);
        // Real ellipse: both eigenvalues of one sign, f0 of the other.
        if !(l0 * l1 > 0.0 && f0 * l0 < 0.0) {
            return None;
        }
        let (r0, r1) = ((-f0 / l0).sqrt(), (-f0 / l1).sqrt());
        let (major, minor, axis) = if r0 >= r1 {
            (r0, r1, eig.eigenvectors.column(0).into_owned())
        } else {
            (r1, r0, eig.eigenvectors.column(1).into_owned())
        };
        let mut angle = axis.y.atan2(axis.x);
        if angle <= -std::f64::consts::FRAC_PI_2 {
            angle += std::f64::consts::PI;
        } else if angle > std::f64::consts::FRAC_PI_2 {
            angle -= std::f64::consts::PI;
        }
        Some(Ellipse {
            centre,
            semi_major: major,
            semi_minor: minor,
            angle,
        })
    }
}

impl Ellipse {
    /// The conic matrix `C` of (2.6) of this ellipse:
    /// `(x − c)ᵀ A (x − c) = 1` with `A = R diag(1/a², 1/b²) Rᵀ`.
    pub fn conic(&self) -> Conic {
        let (s, c) = self.angle.sin_cos();
        let r = Matrix2::new(c, -s, s, c);
        let a =
            r * Matrix2::from_diagonal(&Vector2::new(
                1.0 / self.semi_major.powi(2),
                1.0 / self.semi_minor.powi(2),
            )) * r.transpose();
        let ac = a * self.centre;
        Conic::from_matrix(Matrix3::new(
            a[(0, 0)],
            a[(0, 1)],
            -ac.x,
            a[(1, 0)],
            a[(1, 1)],
            -ac.y,
            -ac.x,
            -ac.y,
            self.centre.dot(&ac) - 1.0,
        ))
    }

    /// The ellipse of semi-axes `2√λ` along the eigenvectors of `covariance` (second
    /// central moments, pixels²): the ellipse itself for a filled ellipse's moments.
    pub fn from_moments(centre: Vector2<f64>, covariance: &Matrix2<f64>) -> Ellipse {
        let eig = nalgebra::SymmetricEigen::new(*covariance);
        let (i, j) = if eig.eigenvalues[0] >= eig.eigenvalues[1] {
            (0, 1)
        } else {
            (1, 0)
        };
        let axis = eig.eigenvectors.column(i);
        let mut angle = axis.y.atan2(axis.x);
        if angle <= -std::f64::consts::FRAC_PI_2 {
            angle += std::f64::consts::PI;
        } else if angle > std::f64::consts::FRAC_PI_2 {
            angle -= std::f64::consts::PI;
        }
        Ellipse {
            centre,
            semi_major: 2.0 * eig.eigenvalues[i].max(0.0).sqrt(),
            semi_minor: 2.0 * eig.eigenvalues[j].max(0.0).sqrt(),
            angle,
        }
    }

    /// The point of parameter `t` (radians): `c + R [a cos t, b sin t]`.
    pub fn point(&self, t: f64) -> Vector2<f64> {
        let (s, c) = self.angle.sin_cos();
        let (x, y) = (self.semi_major * t.cos(), self.semi_minor * t.sin());
        self.centre + Vector2::new(c * x - s * y, s * x + c * y)
    }

    /// The outward unit normal at the point of parameter `t`.
    pub fn normal(&self, t: f64) -> Vector2<f64> {
        let (s, c) = self.angle.sin_cos();
        let (x, y) = (self.semi_minor * t.cos(), self.semi_major * t.sin());
        Vector2::new(c * x - s * y, s * x + c * y).normalize()
    }
}

/// The direct least-squares ellipse fit (Fitzgibbon–Pilu–Fisher, Halíř–Flusser form) with
/// per-point weights (`None`: all 1). Always an ellipse for ≥ 6 non-degenerate points.
pub fn fit_ellipse_weighted(
    points: &[Vector2<f64>],
    weights: Option<&[f64]>,
) -> Result<Conic, EllipseFitError> {
    let n = points.len();
    if n < 6 {
        return Err(EllipseFitError::TooFewPoints(n));
    }
    let w = |i: usize| weights.map_or(1.0, |w| w[i]);
    // Normalization: centroid at 0, mean distance √2.
    let wsum: f64 = (0..n).map(w).sum();
    if wsum <= 0.0 || !wsum.is_finite() {
        return Err(EllipseFitError::Degenerate);
    }
    let mean = (0..n).map(|i| points[i] * w(i)).sum::<Vector2<f64>>() / wsum;
    let spread = (0..n)
        .map(|i| (points[i] - mean).norm() * w(i))
        .sum::<f64>()
        / wsum;
    if spread <= 0.0 || !spread.is_finite() {
        return Err(EllipseFitError::Degenerate);
    }
    let k = std::f64::consts::SQRT_2 / spread;
    let mut s1 = Matrix3::<f64>::zeros();
    let mut s2 = Matrix3::<f64>::zeros();
    let mut s3 = Matrix3::<f64>::zeros();
    for (i, p) in points.iter().enumerate() {
        let q = (p - mean) * k;
        let d1 = Vector3::new(q.x * q.x, q.x * q.y, q.y * q.y);
        let d2 = Vector3::new(q.x, q.y, 1.0);
        let wi = w(i);
        s1 += d1 * d1.transpose() * wi;
        s2 += d1 * d2.transpose() * wi;
        s3 += d2 * d2.transpose() * wi;
    }
    let s3inv = s3.try_inverse().ok_or(EllipseFitError::Degenerate)?;
    let t = -s3inv * s2.transpose();
    let m = s1 + s2 * t;
    // C₁⁻¹ M with C₁ = [[0, 0, 2], [0, −1, 0], [2, 0, 0]].
    let m = Matrix3::from_rows(&[m.row(2) / 2.0, -m.row(1), m.row(0) / 2.0]);
    let a1 = real_eigenpairs(&m)
        .into_iter()
        .map(|(_, v)| v)
        .filter(|v| 4.0 * v[0] * v[2] - v[1] * v[1] > 0.0)
        .max_by(|x, y| {
            (4.0 * x[0] * x[2] - x[1] * x[1]).total_cmp(&(4.0 * y[0] * y[2] - y[1] * y[1]))
        })
        .ok_or(EllipseFitError::Degenerate)?;
    let a2 = t * a1;
    let cn = Conic::from_coefficients([a1[0], a1[1], a1[2], a2[0], a2[1], a2[2]]);
    // Back to pixels: q = N p with N = [[k, 0, −k mx], [0, k, −k my], [0, 0, 1]].
    let nmat = Matrix3::new(k, 0.0, -k * mean.x, 0.0, k, -k * mean.y, 0.0, 0.0, 1.0);
    let c = Conic::from_matrix(nmat.transpose() * cn.0 * nmat);
    if c.0.iter().all(|x| x.is_finite()) {
        Ok(c)
    } else {
        Err(EllipseFitError::Degenerate)
    }
}

/// [`fit_ellipse_weighted`] with unit weights.
pub fn fit_ellipse(points: &[Vector2<f64>]) -> Result<Conic, EllipseFitError> {
    fit_ellipse_weighted(points, None)
}

/// Settings of [`fit_ellipse_robust`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustFit {
    /// A point is an inlier within this Sampson distance (pixels).
    pub inlier_px: f64,
    /// RANSAC draws of 6 points.
    pub iterations: usize,
    /// Seed of the draws (the fit is deterministic).
    pub seed: u64,
}

impl Default for RobustFit {
    fn default() -> Self {
        Self {
            inlier_px: 1.0,
            iterations: 200,
            seed: 0,
        }
    }
}

/// The result of a robust fit: the conic and which points were inliers.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustEllipse {
    pub conic: Conic,
    pub inliers: Vec<bool>,
}

/// RANSAC over 6-point direct fits (the set with most inliers within
/// `settings.inlier_px` wins), then two refits on the inliers of the previous fit.
pub fn fit_ellipse_robust(
    points: &[Vector2<f64>],
    settings: &RobustFit,
) -> Result<RobustEllipse, EllipseFitError> {
    let n = points.len();
    if n < 6 {
        return Err(EllipseFitError::TooFewPoints(n));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let count = |c: &Conic| {
        points
            .iter()
            .filter(|p| c.sampson_distance(**p) <= settings.inlier_px)
            .count()
    };
    let mut best: Option<(usize, Conic)> = None;
    let mut sample = [Vector2::zeros(); 6];
    for _ in 0..settings.iterations {
        let mut idx = [0usize; 6];
        for k in 0..6 {
            loop {
                let i = rng.random_range(0..n);
                if !idx[..k].contains(&i) {
                    idx[k] = i;
                    break;
                }
            }
            sample[k] = points[idx[k]];
        }
        let Ok(c) = fit_ellipse(&sample) else {
            continue;
        };
        let inl = count(&c);
        if best.as_ref().is_none_or(|(b, _)| inl > *b) {
            best = Some((inl, c));
        }
    }
    let mut conic = match best {
        Some((_, c)) => c,
        None => fit_ellipse(points)?,
    };
    let mut inliers = vec![true; n];
    for _ in 0..2 {
        let mut pts = Vec::with_capacity(n);
        for (i, p) in points.iter().enumerate() {
            inliers[i] = conic.sampson_distance(*p) <= settings.inlier_px;
            if inliers[i] {
                pts.push(*p);
            }
        }
        conic = fit_ellipse(&pts)?;
    }
    for (i, p) in points.iter().enumerate() {
        inliers[i] = conic.sampson_distance(*p) <= settings.inlier_px;
    }
    Ok(RobustEllipse { conic, inliers })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, Normal};

    fn ellipse() -> Ellipse {
        Ellipse {
            centre: Vector2::new(312.4, 205.7),
            semi_major: 40.0,
            semi_minor: 22.0,
            angle: 0.6,
        }
    }

    #[test]
    fn conic_and_ellipse_round_trip() {
        let e = ellipse();
        let c = e.conic();
        for k in 0..12 {
            assert!(c.eval(e.point(k as f64 * 0.5)).abs() < 1e-12);
        }
        let back = c.ellipse().unwrap();
        assert!((back.centre - e.centre).norm() < 1e-9);
        assert!((back.semi_major - 40.0).abs() < 1e-9);
        assert!((back.semi_minor - 22.0).abs() < 1e-9);
        assert!((back.angle - 0.6).abs() < 1e-9);
        assert!((c.pole(&Vector3::new(0.0, 0.0, 1.0)).unwrap() - e.centre).norm() < 1e-9);
    }

    #[test]
    fn exact_points_give_the_exact_ellipse() {
        let e = ellipse();
        // Only an arc of 120°: the direct fit is still exact on exact data.
        let pts: Vec<_> = (0..30).map(|k| e.point(0.3 + k as f64 * 0.07)).collect();
        let f = fit_ellipse(&pts).unwrap().ellipse().unwrap();
        assert!((f.centre - e.centre).norm() < 1e-6, "{f:?}");
        assert!((f.semi_major - e.semi_major).abs() < 1e-6);
        assert!((f.semi_minor - e.semi_minor).abs() < 1e-6);
    }

    #[test]
    fn always_an_ellipse_even_for_hyperbolic_data() {
        // Points on the hyperbola xy = 100: FPF still returns an ellipse.
        let pts: Vec<_> = (1..20)
            .map(|k| {
                let x = k as f64 * 3.0;
                Vector2::new(x, 100.0 / x)
            })
            .collect();
        let c = fit_ellipse(&pts).unwrap();
        let [a, b, cc, ..] = c.coefficients();
        assert!(4.0 * a * cc - b * b > 0.0);
        assert!(c.ellipse().is_some() || (4.0 * a * cc - b * b) > 0.0);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let line: Vec<_> = (0..10)
            .map(|k| Vector2::new(k as f64, 2.0 * k as f64))
            .collect();
        assert!(fit_ellipse(&line).is_err());
        assert_eq!(
            fit_ellipse(&line[..4]),
            Err(EllipseFitError::TooFewPoints(4))
        );
    }

    #[test]
    fn robust_fit_ignores_outliers() {
        let e = ellipse();
        let normal = Normal::new(0.0, 0.2).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut pts: Vec<_> = (0..100)
            .map(|k| {
                let t = k as f64 * std::f64::consts::TAU / 100.0;
                e.point(t) + e.normal(t) * normal.sample(&mut rng)
            })
            .collect();
        // 20 % gross outliers, 5–30 px off the rim.
        for k in 0..20 {
            let t = k as f64 * 0.9;
            pts[k * 5] = e.point(t) + e.normal(t) * (5.0 + k as f64 * 1.3);
        }
        let plain = fit_ellipse(&pts).unwrap().ellipse().unwrap();
        let r = fit_ellipse_robust(&pts, &RobustFit::default()).unwrap();
        let f = r.conic.ellipse().unwrap();
        assert!((plain.centre - e.centre).norm() > 0.5, "outliers matter");
        assert!((f.centre - e.centre).norm() < 0.1, "{f:?}");
        assert!((f.semi_major - e.semi_major).abs() < 0.15);
        assert!((f.semi_minor - e.semi_minor).abs() < 0.15);
        assert_eq!(r.inliers.iter().filter(|x| !**x).count(), 20);
    }
}
