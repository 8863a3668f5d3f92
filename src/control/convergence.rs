//! The stop rule of the servo loop (`[stop]`), one for every target kind: after the
//! planned duration `t_f`, the run has converged once the image error, averaged over the
//! last `stop.settle_s`, is below `stop.image_rms_px`, up to what the error's own
//! scatter over that window allows one to tell.
//!
//! Over the window of the last `N = ⌈settle_s / period⌉` steps, with `e_jk` the image
//! error (measured − planned, pixels) of point `j` at step `k` and `ē_j` its mean:
//!
//! - `r̄ = √(mean_j ‖ē_j‖²)`, the RMS over the points of the mean error;
//! - `σ = √(Σ_jk ‖e_jk − ē_j‖² / (n (N − 1)))`, the scatter of the errors about their
//!   means (per point, both coordinates);
//! - converged when `r̄ < image_rms_px + Z σ / √N`, `Z` = [`SCATTER_Z`].
//!
//! `σ / √N` is the standard error of a mean of `N` errors scattered by `σ`: zero-mean
//! measurement noise averages out of `r̄` by `1/√N`, and what is left of it is covered
//! by the allowance, so that a noisy loop resting at its goal is seen to have converged
//! (its instantaneous error stays at the noise's level and would break any bound below
//! it). The same holds for the dithering floor of rendered sensing, where the measured
//! dots jump between sub-pixel positions as the camera creeps by fractions of a pixel.
//! Without noise the allowance is the trend's own scatter: for an error decaying as
//! `e^{−t/τ}` with `τ = settle_s` (a gain of 2 /s over the default 0.5 s window) the
//! mean is 3.5 σ and `Z σ/√N` is 11 % of it at 60 Hz, so that the run stops once the
//! mean is about 1.1 times the bound: a loop still converging is not stopped early. An
//! error that oscillates about zero faster than the window is not told from noise.

use std::collections::VecDeque;

use nalgebra::Vector2;

use serde::{Deserialize, Serialize};

/// How many standard errors of the window's mean the scatter allows above the bound.
pub const SCATTER_Z: f64 = 3.0;

/// `[stop]`: when a run ends.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct StopSpec {
    /// The run ends as `timeout` at this simulated time (s).
    pub max_time_s: f64,
    /// Converged when, after the planned duration, the RMS of the image error averaged
    /// over `settle_s` is below this (pixels), up to its scatter (module documentation).
    pub image_rms_px: f64,
    /// The window of the average (s).
    pub settle_s: f64,
}

impl Default for StopSpec {
    fn default() -> Self {
        Self {
            max_time_s: 40.0,
            image_rms_px: DEFAULT_IMAGE_RMS_PX,
            settle_s: DEFAULT_SETTLE_S,
        }
    }
}

/// Default `stop.image_rms_px`.
pub const DEFAULT_IMAGE_RMS_PX: f64 = 1e-4;
/// Default `stop.settle_s`.
pub const DEFAULT_SETTLE_S: f64 = 0.5;

/// The convergence test of one run (see the module documentation).
#[derive(Debug, Clone)]
pub struct Convergence {
    bound_px: f64,
    settle_s: f64,
    window: usize,
    /// The errors of the last `window` steps after `t_f`.
    recent: VecDeque<Vec<Vector2<f64>>>,
}

impl Convergence {
    /// The rule of `stop` for a loop stepping every `dt` seconds (a window of at least
    /// two steps, so that the scatter is defined).
    pub fn new(stop: &StopSpec, dt: f64) -> Self {
        let window = (stop.settle_s / dt).ceil().max(2.0) as usize;
        Self {
            bound_px: stop.image_rms_px,
            settle_s: stop.settle_s,
            window,
            recent: VecDeque::with_capacity(window + 1),
        }
    }

    /// Feed one step: `after_plan` when `t ≥ t_f`, `error` the points' image errors
    /// (measured − planned, pixels). Returns the reason when the run has converged.
    pub fn observe(&mut self, after_plan: bool, error: &[Vector2<f64>]) -> Option<String> {
        if !after_plan {
            self.recent.clear();
            return None;
        }
        if self.recent.front().is_some_and(|e| e.len() != error.len()) {
            self.recent.clear();
        }
        // The oldest step leaves the window; its buffer takes the new one (no allocation
        // per step once the window is full).
        let mut slot = if self.recent.len() == self.window {
            let mut old = self.recent.pop_front().unwrap_or_default();
            old.clear();
            old
        } else {
            Vec::with_capacity(error.len())
        };
        slot.extend_from_slice(error);
        self.recent.push_back(slot);
        if self.recent.len() < self.window {
            return None;
        }
        let w = self.window_statistics();
        (w.mean_rms < w.bound).then(|| {
            format!(
                "image error averaged over the last {:.2} s: RMS {:.2e} px < {:.1e} px + {SCATTER_Z} σ/√N = {:.2e} px (σ = {:.2e} px over N = {} steps)",
                self.settle_s,
                w.mean_rms,
                self.bound_px,
                w.bound - self.bound_px,
                w.scatter,
                self.window
            )
        })
    }

    /// `r̄`, `σ` and the bound `image_rms_px + Z σ / √N` of the full window.
    fn window_statistics(&self) -> WindowStatistics {
        let n_steps = self.recent.len();
        let n_points = self.recent.front().map_or(0, Vec::len).max(1);
        let mut mean = vec![Vector2::zeros(); n_points];
        for step in &self.recent {
            for (m, e) in mean.iter_mut().zip(step) {
                *m += e;
            }
        }
        for m in &mut mean {
            *m /= n_steps as f64;
        }
        let mean_rms =
            (mean.iter().map(|m| m.norm_squared()).sum::<f64>() / n_points as f64).sqrt();
        let spread: f64 = self
            .recent
            .iter()
            .flat_map(|step| step.iter().zip(&mean).map(|(e, m)| (e - m).norm_squared()))
            .sum();
        let scatter = (spread / (n_points * (n_steps - 1).max(1)) as f64).sqrt();
        WindowStatistics {
            mean_rms,
            scatter,
            bound: self.bound_px + SCATTER_Z * scatter / (n_steps as f64).sqrt(),
        }
    }
}

struct WindowStatistics {
    mean_rms: f64,
    scatter: f64,
    bound: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn stop(bound: f64) -> StopSpec {
        StopSpec {
            max_time_s: 10.0,
            image_rms_px: bound,
            settle_s: 1.0,
        }
    }

    fn draw(rng: &mut ChaCha8Rng, sigma: f64, bias: f64) -> Vec<Vector2<f64>> {
        let noise = Normal::new(0.0, sigma).unwrap();
        (0..4)
            .map(|_| Vector2::new(bias + noise.sample(rng), noise.sample(rng)))
            .collect()
    }

    /// A loop resting at its goal under 1 px of image noise, with a bound far below the
    /// noise (1e-4 px): the rule fires once its window (60 steps at 60 Hz) is full, not
    /// before `t_f`; with a bias of 1 px on every point it never does (the allowance is
    /// 3 σ/√N = 3 · √2 px / √60 = 0.55 px: a smaller bias is not told from the noise).
    #[test]
    fn a_noisy_loop_at_rest_converges_and_a_biased_one_does_not() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut c = Convergence::new(&stop(1e-4), 1.0 / 60.0);
        for _ in 0..600 {
            assert!(c.observe(false, &draw(&mut rng, 1.0, 0.0)).is_none());
        }
        let fired = (0..600).position(|_| c.observe(true, &draw(&mut rng, 1.0, 0.0)).is_some());
        let k = fired.expect("the rule fires");
        assert!((59..200).contains(&k), "fired at step {k}");
        let mut biased = Convergence::new(&stop(1e-4), 1.0 / 60.0);
        for _ in 0..600 {
            assert!(biased.observe(true, &draw(&mut rng, 1.0, 1.0)).is_none());
        }
    }

    /// The dithering floor of rendered sensing: the measured error jumps between a few
    /// sub-pixel values about a small mean. It converges when the mean is below the
    /// bound or within the scatter's allowance of it, not when it sits well above.
    #[test]
    fn a_dithering_floor_converges_when_its_mean_is_at_the_bound() {
        let floor = |k: usize, mean: f64| -> Vec<Vector2<f64>> {
            let jump = if k % 3 == 0 { 2e-4 } else { -1e-4 };
            vec![Vector2::new(mean + jump, 0.0); 4]
        };
        let mut at_bound = Convergence::new(&stop(1e-4), 1.0 / 60.0);
        assert!((0..120).any(|k| at_bound.observe(true, &floor(k, 1.2e-4)).is_some()));
        let mut above = Convergence::new(&stop(1e-4), 1.0 / 60.0);
        assert!((0..600).all(|k| above.observe(true, &floor(k, 5e-4)).is_none()));
    }

    /// Without noise: a constant error converges after `settle_s` when below the bound,
    /// never when above; an error decaying as `e^{−t}` from 1 px converges only once its
    /// mean over the window is at the bound (the allowance of its trend is a few %).
    #[test]
    fn without_noise_the_mean_over_the_window_decides() {
        let mut c = Convergence::new(&stop(0.2), 0.1);
        let e = vec![Vector2::new(0.1, 0.0); 4];
        assert_eq!(
            (0..100).position(|_| c.observe(true, &e).is_some()),
            Some(9)
        );
        let mut c = Convergence::new(&stop(0.2), 0.1);
        let e = vec![Vector2::new(0.25, 0.0); 4];
        assert!((0..100).all(|_| c.observe(true, &e).is_none()));
        let dt = 1.0 / 60.0;
        let mut c = Convergence::new(&stop(1e-3), dt);
        let k = (0..6000)
            .position(|k| {
                let e = (-(k as f64) * dt).exp();
                c.observe(true, &[Vector2::new(e, 0.0); 4]).is_some()
            })
            .unwrap();
        // The window's mean of e^{-t} over [t - 1, t] is (e − 1) e^{-t}, its scatter
        // σ = 0.49 e^{-t}, the allowance 3 σ / √60 = 0.19 e^{-t}: the rule fires when
        // (e − 1 − 0.19) e^{-t} = 1e-3, t = ln(1528) ≈ 7.33 s.
        let t = k as f64 * dt;
        assert!((7.25..7.45).contains(&t), "t = {t}");
    }
}
