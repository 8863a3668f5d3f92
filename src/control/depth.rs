//! Adaptive estimation of the point depths that the interaction matrix (4.21) needs
//! (thesis §4.2.1.1, the adaptive law of [CA01]; §6.1.2.1 for the initialisation).
//!
//! Each point keeps a small extended Kalman filter on its state in the current camera
//! frame: the normalized image position and the inverse depth, `(x, y, ρ = 1/Z)`.
//! One control period does two things:
//!
//! 1. **Prediction** along the camera's own motion. The point `P = (x, y, 1)/ρ` is
//!    carried exactly into the camera frame of the next step by the known displacement
//!    `prev_from_now` (the free camera integrates its commanded twist exactly; a robot
//!    would use its joint encoders): with `q = R (x, y, 1) + ρ t`,
//!    `x' = q_x/q_z`, `y' = q_y/q_z`, `ρ' = ρ/q_z`. This is the integral over one period
//!    of the point kinematics (4.19) and of `Ż = −v_z − Z (ω_x y − ω_y x)`.
//! 2. **Adaptation** from the measured feature position. The predicted image position
//!    depends on `ρ` exactly when the camera translates, so the measured feature motion
//!    corrects the depth — the role of the gradient law of [CA01] — with the gain of
//!    the Kalman filter, which sets the step by the relative uncertainty of the estimate
//!    and of the measurement (σ = the pixel noise in normalized units). The correction
//!    vanishes when the camera does not translate (depth is not observable then) and
//!    stays small when the feature motion is buried in noise. Filtering the image
//!    position too keeps a noisy measurement, to which the controller has just reacted,
//!    from being the starting point of the next prediction (which would bias the depth).
//!
//! Initialisation (§6.1.2.1 and §4.3): the scaled reconstruction gives
//! `Z_j / d_i = 1 / (n_iᵀ m̃_j)`; the unknown `d_i` is set to 1 (`initial_scale`), so the
//! estimates start at the scaled depths and the adaptation recovers the scale. Once the
//! estimates settle, `Ẑ_j / ζ_j` estimates `d_i` and with it the target's real size.

use nalgebra::{Isometry3, Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Settings of the estimator (scenario `[depth]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthSettings {
    /// Adapt the depths on-line (false: keep the predicted depths only).
    pub adaptive: bool,
    /// The value assumed for the unknown distance `d_i` (metres) at initialisation.
    pub initial_scale: f64,
    /// Standard deviation of the initial inverse depths, relative to their value (1:
    /// the scale may be off by a factor of about 2).
    pub initial_uncertainty: f64,
    /// Relative random walk of the inverse depths per √second (keeps the filter
    /// responsive when the prediction is imperfect, e.g. on a robot).
    pub process_noise: f64,
    /// Pixel noise assumed by the adaptation (px); `None`: the sensing noise of the
    /// scenario, with a floor of 0.01 px.
    pub measurement_noise_px: Option<f64>,
    /// Smallest depth (metres) an estimate may take.
    pub min_depth: f64,
    /// Largest depth (metres) an estimate may take.
    pub max_depth: f64,
}

impl Default for DepthSettings {
    fn default() -> Self {
        Self {
            adaptive: true,
            initial_scale: 1.0,
            initial_uncertainty: 1.0,
            process_noise: 0.01,
            measurement_noise_px: None,
            min_depth: 1e-3,
            max_depth: 1e3,
        }
    }
}

/// Floor of the assumed pixel noise (px).
pub const MIN_MEASUREMENT_NOISE_PX: f64 = 0.01;

/// Per-point filters on `(x, y, ρ)`.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthEstimator {
    settings: DepthSettings,
    points: Vec<PointFilter>,
    /// Variance of one measured normalized coordinate.
    measurement_variance: f64,
}

/// State `(x, y, ρ)` of one point and its covariance.
#[derive(Debug, Clone, PartialEq)]
struct PointFilter {
    state: Vector3<f64>,
    cov: Matrix3<f64>,
}

impl DepthEstimator {
    /// Start from the initial normalized points and their scaled depths
    /// `ζ_j = Z_j/d_i`, multiplied by `settings.initial_scale`. `sensing_noise_px` is the
    /// pixel noise of the sensor (used unless `settings.measurement_noise_px` overrides
    /// it), `focal_px` converts pixels to normalized units.
    pub fn new(
        initial: &[Vector2<f64>],
        scaled_depths: &[f64],
        settings: DepthSettings,
        sensing_noise_px: f64,
        focal_px: f64,
    ) -> Self {
        let sigma_px = settings
            .measurement_noise_px
            .unwrap_or(sensing_noise_px)
            .max(MIN_MEASUREMENT_NOISE_PX);
        let var = (sigma_px / focal_px).powi(2);
        let points = initial
            .iter()
            .zip(scaled_depths)
            .map(|(m, z)| {
                let rho = 1.0 / (z * settings.initial_scale);
                PointFilter {
                    state: Vector3::new(m.x, m.y, rho),
                    cov: Matrix3::from_diagonal(&Vector3::new(
                        var,
                        var,
                        (rho * settings.initial_uncertainty).powi(2),
                    )),
                }
            })
            .collect();
        Self {
            settings,
            points,
            measurement_variance: var,
        }
    }

    /// The current depth estimates `Ẑ_j` (metres).
    pub fn depths(&self) -> Vec<f64> {
        self.points.iter().map(|p| 1.0 / p.state.z).collect()
    }

    /// Advance one period of `dt` seconds: the camera moved by `prev_from_now` (pose of
    /// the new camera frame in the previous one), then measured `current` (normalized,
    /// undistorted points, in the order of construction).
    pub fn update(&mut self, current: &[Vector2<f64>], prev_from_now: &Isometry3<f64>, dt: f64) {
        let now_from_prev = prev_from_now.inverse();
        let r = now_from_prev.rotation.to_rotation_matrix().into_inner();
        let t = now_from_prev.translation.vector;
        let (lo, hi) = (1.0 / self.settings.max_depth, 1.0 / self.settings.min_depth);
        for (p, meas) in self.points.iter_mut().zip(current) {
            let (x, y, rho) = (p.state.x, p.state.y, p.state.z);
            let q = r * Vector3::new(x, y, 1.0) + t * rho;
            if q.z <= 1e-9 {
                // The point would pass behind the camera: restart it from the measurement.
                p.state = Vector3::new(meas.x, meas.y, rho);
                continue;
            }
            let iz = 1.0 / q.z;
            let pred = Vector3::new(q.x * iz, q.y * iz, rho * iz);
            // F = ∂(x', y', ρ')/∂(x, y, ρ), with ∂q/∂x = R e₁, ∂q/∂y = R e₂, ∂q/∂ρ = t.
            let dq = [r.column(0).into_owned(), r.column(1).into_owned(), t];
            let mut f = Matrix3::zeros();
            for (c, d) in dq.iter().enumerate() {
                f[(0, c)] = (d.x - pred.x * d.z) * iz;
                f[(1, c)] = (d.y - pred.y * d.z) * iz;
                f[(2, c)] = -pred.z * d.z * iz;
            }
            f[(2, 2)] += iz;
            let walk = self.settings.process_noise * pred.z;
            let q_noise = Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, walk * walk * dt));
            let mut cov = f * p.cov * f.transpose() + q_noise;
            let mut state = pred;
            if self.settings.adaptive {
                // Measurement of (x, y): H = [I₂ 0].
                let s = cov.fixed_view::<2, 2>(0, 0).into_owned()
                    + nalgebra::Matrix2::identity() * self.measurement_variance;
                if let Some(s_inv) = s.try_inverse() {
                    let gain = cov.fixed_view::<3, 2>(0, 0) * s_inv;
                    let innovation = meas - Vector2::new(pred.x, pred.y);
                    state += gain * innovation;
                    let mut kh = Matrix3::zeros();
                    kh.fixed_view_mut::<3, 2>(0, 0).copy_from(&gain);
                    cov = (Matrix3::identity() - kh) * cov;
                    cov = (cov + cov.transpose()) * 0.5;
                }
            } else {
                // Depth by prediction only; the image position follows the measurement.
                state.x = meas.x;
                state.y = meas.y;
            }
            state.z = state.z.clamp(lo, hi);
            p.state = state;
            p.cov = cov;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{twist_exp, Twist};
    use nalgebra::Point3;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn project(p: &Point3<f64>) -> Vector2<f64> {
        Vector2::new(p.x / p.z, p.y / p.z)
    }

    const PTS: [[f64; 3]; 4] = [
        [-0.2, -0.2, 1.5],
        [0.2, -0.2, 1.6],
        [0.2, 0.2, 1.7],
        [-0.2, 0.2, 1.6],
    ];

    /// A camera moving with a constant twist for `steps` periods, seeing `PTS` with
    /// pixel noise `sigma_px` (f = 460 px); estimates start at half the true depths.
    fn track(steps: usize, sigma_px: f64) -> (Vec<f64>, Vec<f64>) {
        let pts: Vec<Point3<f64>> = PTS.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
        let f = 460.0;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let noise = Normal::new(0.0, sigma_px / f + 1e-300).unwrap();
        let mut see = |cam: &Isometry3<f64>| -> Vec<Vector2<f64>> {
            pts.iter()
                .map(|p| {
                    let m = project(&(cam * p));
                    if sigma_px > 0.0 {
                        m + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng))
                    } else {
                        m
                    }
                })
                .collect()
        };
        let scaled: Vec<f64> = pts.iter().map(|p| p.z / 2.0).collect();
        let mut cam_from_world = Isometry3::identity();
        let mut est = DepthEstimator::new(
            &see(&cam_from_world),
            &scaled,
            DepthSettings::default(),
            sigma_px,
            f,
        );
        let dt = 1.0 / 60.0;
        let step = twist_exp(&Twist::new(0.05, 0.02, -0.03, 0.01, -0.02, 0.05), dt);
        for _ in 0..steps {
            cam_from_world = step.inverse() * cam_from_world;
            est.update(&see(&cam_from_world), &step, dt);
        }
        let truth = pts.iter().map(|p| (cam_from_world * p).z).collect();
        (est.depths(), truth)
    }

    #[test]
    fn converges_to_true_depth() {
        let (est, truth) = track(300, 0.0);
        for (z, t) in est.iter().zip(&truth) {
            assert!((z - t).abs() < 1e-6 * t, "estimate {z} vs {t}");
        }
    }

    /// With 0.5 px of noise the estimates still approach the truth and do not drift.
    #[test]
    fn noisy_measurements_give_unbiased_depths() {
        let (est, truth) = track(600, 0.5);
        for (z, t) in est.iter().zip(&truth) {
            assert!((z - t).abs() < 0.05 * t, "estimate {z} vs {t}");
        }
    }

    /// Without translation the depth is not observable: the estimate follows the
    /// rotation's prediction only and does not drift.
    #[test]
    fn pure_rotation_keeps_estimate() {
        let p = Point3::new(0.1, 0.0, 2.0);
        let mut est =
            DepthEstimator::new(&[project(&p)], &[1.0], DepthSettings::default(), 0.0, 460.0);
        let step = twist_exp(&Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.3), 1.0 / 60.0);
        for _ in 0..60 {
            est.update(&[project(&(step.inverse() * p))], &step, 1.0 / 60.0);
        }
        // rotation about the optical axis keeps Z: estimate stays at 1.
        assert!((est.depths()[0] - 1.0).abs() < 1e-9, "{}", est.depths()[0]);
    }
}
