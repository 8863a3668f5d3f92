//! Adaptive estimation of the point depths that the interaction matrix (4.21) needs
//! (thesis §4.2.1.1, the adaptive law of [CA01]; §6.1.2.1 for the initialisation).
//!
//! Each point keeps an estimate of its inverse depth `ρ_j = 1/Ẑ_j`. One control period
//! does two things:
//!
//! 1. **Prediction** along the camera's own motion. The point `P_j = m̃_j / ρ_j` seen
//!    at step k is carried exactly into the camera frame of step k+1 by the known
//!    displacement `prev_from_now` (the free camera integrates its commanded twist
//!    exactly; a robot would use its joint encoders). This is the integral over one
//!    period of the depth kinematics `Ż = −v_z − Z (ω_x y − ω_y x)` that follows from
//!    (4.19).
//! 2. **Adaptation** from the measured feature motion, the discrete counterpart of the
//!    gradient law of [CA01]: the predicted image point depends on `ρ_j` through
//!    `m'(ρ) = π(R m̃ + ρ t)` (π the perspective division), so the residual
//!    `r = m_meas − m'(ρ)` drives a normalized gradient step
//!    `Δρ = γ gᵀ r / (gᵀ g + μ)`, `g = ∂m'/∂ρ`. The step is zero when the camera does
//!    not translate (depth is not observable then), and the regulariser `μ` keeps noise
//!    from dominating when the translation is small.
//!
//! Initialisation (§6.1.2.1 and §4.3): the scaled reconstruction gives
//! `Z_j / d_i = 1 / (n_iᵀ m̃_j)`; the unknown `d_i` is set to 1 (`initial_scale`), so the
//! estimates start at the scaled depths and the adaptation recovers the scale. Once the
//! estimates settle, `Ẑ_j / ζ_j` estimates `d_i` and with it the target's real size.

use nalgebra::{Isometry3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Settings of the estimator (scenario `[depth]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthSettings {
    /// Adapt the depths on-line (false: keep the predicted depths only).
    pub adaptive: bool,
    /// The gain γ ∈ (0, 1] of the normalized gradient step.
    pub gain: f64,
    /// The regulariser μ (normalized image units squared per unit inverse depth²).
    pub regularization: f64,
    /// The value assumed for the unknown distance `d_i` (metres) at initialisation.
    pub initial_scale: f64,
    /// Smallest depth (metres) an estimate may take.
    pub min_depth: f64,
}

impl Default for DepthSettings {
    fn default() -> Self {
        Self {
            adaptive: true,
            gain: 0.5,
            regularization: 1e-8,
            initial_scale: 1.0,
            min_depth: 1e-3,
        }
    }
}

/// Per-point inverse-depth estimator.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthEstimator {
    settings: DepthSettings,
    inv_depth: Vec<f64>,
}

impl DepthEstimator {
    /// Start from scaled depths `ζ_j = Z_j/d_i` multiplied by `settings.initial_scale`.
    pub fn new(scaled_depths: &[f64], settings: DepthSettings) -> Self {
        let inv_depth = scaled_depths
            .iter()
            .map(|z| 1.0 / (z * settings.initial_scale))
            .collect();
        Self {
            settings,
            inv_depth,
        }
    }

    /// The current depth estimates `Ẑ_j` (metres).
    pub fn depths(&self) -> Vec<f64> {
        self.inv_depth.iter().map(|r| 1.0 / r).collect()
    }

    /// Advance one period: the camera moved by `prev_from_now` (pose of the new camera
    /// frame in the previous one) between measuring `previous` and `current`
    /// (normalized, undistorted points, same order).
    pub fn update(
        &mut self,
        previous: &[Vector2<f64>],
        current: &[Vector2<f64>],
        prev_from_now: &Isometry3<f64>,
    ) {
        let now_from_prev = prev_from_now.inverse();
        let r = now_from_prev.rotation.to_rotation_matrix().into_inner();
        let t = now_from_prev.translation.vector;
        let max_rho = 1.0 / self.settings.min_depth;
        for (j, rho) in self.inv_depth.iter_mut().enumerate() {
            let m = Vector3::new(previous[j].x, previous[j].y, 1.0);
            // ρ' · P' = R m̃ + ρ t, so the new inverse depth is ρ / (R m̃ + ρ t)_z.
            let a = r * m;
            let q = a + t * *rho;
            if q.z <= 0.0 {
                continue; // would pass behind the camera: keep the estimate
            }
            let mut rho_new = *rho;
            if self.settings.adaptive {
                let pred = Vector2::new(q.x / q.z, q.y / q.z);
                // ∂π(q)/∂ρ with ∂q/∂ρ = t
                let g = Vector2::new(
                    (t.x * q.z - q.x * t.z) / (q.z * q.z),
                    (t.y * q.z - q.y * t.z) / (q.z * q.z),
                );
                let resid = current[j] - pred;
                let step =
                    self.settings.gain * g.dot(&resid) / (g.dot(&g) + self.settings.regularization);
                rho_new = (*rho + step).clamp(1e-9, max_rho);
            }
            let qz = (a + t * rho_new).z;
            if qz > 0.0 {
                *rho = (rho_new / qz).clamp(1e-9, max_rho);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{twist_exp, Twist};
    use nalgebra::Point3;

    fn project(p: &Point3<f64>) -> Vector2<f64> {
        Vector2::new(p.x / p.z, p.y / p.z)
    }

    /// Points seen by a translating and rotating camera: estimates started at half the
    /// true depth converge to the truth.
    #[test]
    fn converges_to_true_depth() {
        let pts = [
            Point3::new(-0.2, -0.2, 1.5),
            Point3::new(0.2, -0.2, 1.6),
            Point3::new(0.2, 0.2, 1.7),
            Point3::new(-0.2, 0.2, 1.6),
        ];
        let scaled: Vec<f64> = pts.iter().map(|p| p.z / 2.0).collect();
        let mut est = DepthEstimator::new(&scaled, DepthSettings::default());
        let w = Twist::new(0.05, 0.02, -0.03, 0.01, -0.02, 0.05);
        let dt = 1.0 / 60.0;
        let step = twist_exp(&w, dt);
        let mut cam_from_world = nalgebra::Isometry3::identity();
        for _ in 0..300 {
            let prev: Vec<_> = pts.iter().map(|p| project(&(cam_from_world * p))).collect();
            cam_from_world = step.inverse() * cam_from_world;
            let cur: Vec<_> = pts.iter().map(|p| project(&(cam_from_world * p))).collect();
            est.update(&prev, &cur, &step);
        }
        for (p, z) in pts.iter().zip(est.depths()) {
            let truth = (cam_from_world * p).z;
            assert!((z - truth).abs() < 1e-6 * truth, "estimate {z} vs {truth}");
        }
    }

    /// Without translation the depth is not observable: the estimate follows the
    /// rotation's prediction only and does not drift.
    #[test]
    fn pure_rotation_keeps_estimate() {
        let p = Point3::new(0.1, 0.0, 2.0);
        let mut est = DepthEstimator::new(&[1.0], DepthSettings::default());
        let step = twist_exp(&Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.3), 1.0 / 60.0);
        let prev = vec![project(&p)];
        let cur = vec![project(&(step.inverse() * p))];
        est.update(&prev, &cur, &step);
        // rotation about the optical axis keeps Z: estimate stays at 1.
        assert!((est.depths()[0] - 1.0).abs() < 1e-12);
    }
}
