//! The robust ellipse fit of rim points: RANSAC on small sets of edge points, each fitted
//! by the direct least-squares fit of [`crate::geometry::conic`] ([`Conic::fit`]), then
//! refits on the inliers, so that edge outliers (a neighbouring edge, a highlight, the
//! end of an arc) do not pull the ellipse.

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geometry::conic::{Conic, ConicFitError};

/// Points per RANSAC draw: one more than the five that fix a conic, so that a draw's fit
/// is already a least-squares one.
pub const SAMPLE: usize = 6;

/// Settings of [`fit_ellipse_robust`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustFit {
    /// A point is an inlier within this Sampson distance (pixels).
    pub inlier_px: f64,
    /// RANSAC draws of [`SAMPLE`] points.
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

/// RANSAC over [`SAMPLE`]-point direct fits ([`Conic::fit`]) (the set with most inliers within
/// `settings.inlier_px` wins), then two refits on the inliers of the previous fit.
pub fn fit_ellipse_robust(
    points: &[Vector2<f64>],
    settings: &RobustFit,
) -> Result<RobustEllipse, ConicFitError> {
    let n = points.len();
    if n < SAMPLE {
        return Err(ConicFitError::TooFewPoints { got: n });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let count = |c: &Conic| {
        points
            .iter()
            .filter(|p| c.sampson_distance(**p) <= settings.inlier_px)
            .count()
    };
    let mut best: Option<(usize, Conic)> = None;
    let mut sample = [Vector2::zeros(); SAMPLE];
    for _ in 0..settings.iterations {
        let mut idx = [0usize; SAMPLE];
        for k in 0..SAMPLE {
            loop {
                let i = rng.random_range(0..n);
                if !idx[..k].contains(&i) {
                    idx[k] = i;
                    break;
                }
            }
            sample[k] = points[idx[k]];
        }
        let Ok(c) = Conic::fit(&sample, None) else {
            continue;
        };
        let inl = count(&c);
        if best.as_ref().is_none_or(|(b, _)| inl > *b) {
            best = Some((inl, c));
        }
    }
    let mut conic = match best {
        Some((_, c)) => c,
        None => Conic::fit(points, None)?,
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
        conic = Conic::fit(&pts, None)?;
    }
    for (i, p) in points.iter().enumerate() {
        inliers[i] = conic.sampson_distance(*p) <= settings.inlier_px;
    }
    Ok(RobustEllipse { conic, inliers })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::conic::Ellipse;
    use rand_distr::{Distribution, Normal};

    fn ellipse() -> Ellipse {
        crate::geometry::conic::ellipse::test_ellipse()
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
        let plain = Conic::fit(&pts, None).unwrap().ellipse().unwrap();
        let r = fit_ellipse_robust(&pts, &RobustFit::default()).unwrap();
        let f = r.conic.ellipse().unwrap();
        assert!((plain.centre - e.centre).norm() > 0.5, "outliers matter");
        assert!((f.centre - e.centre).norm() < 0.1, "{f:?}");
        assert!((f.semi_major - e.semi_major).abs() < 0.15);
        assert!((f.semi_minor - e.semi_minor).abs() < 0.15);
        assert_eq!(r.inliers.iter().filter(|x| !**x).count(), 20);
    }
}
