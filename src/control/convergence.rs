//! The stop rule of the servo loops (`[stop]`): after the planned duration `t_f`, the
//! run has converged once the image error has stayed below `stop.image_rms_px` for
//! `stop.settle_s`. What "the image error" is:
//!
//! - by default the RMS over the points of the instantaneous error (measured − planned,
//!   pixels), below the bound at every step of the window;
//! - with `stop.mean_over_settle = true`, the RMS of the error averaged over the window,
//!   step by step. Zero-mean image noise averages out of it (by `1/√N` over `N` steps),
//!   so that a noisy loop resting at its goal is seen to have converged; the
//!   instantaneous RMS of such a loop stays at the noise's level and breaks any bound
//!   below it, and the run only ends at `max_time_s`.

use std::collections::VecDeque;

use nalgebra::Vector2;

use serde::{Deserialize, Serialize};

/// `[stop]`: when a run ends.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct StopSpec {
    /// The run ends as `timeout` at this simulated time (s).
    pub max_time_s: f64,
    /// Converged when, after the planned duration, the RMS image error stays below this
    /// (pixels) ...
    pub image_rms_px: f64,
    /// ... for this long (s).
    pub settle_s: f64,
    /// Test the RMS of the error averaged over those `settle_s` instead of the
    /// instantaneous RMS at every step (`control::convergence`): for noisy sensing.
    pub mean_over_settle: bool,
}

impl Default for StopSpec {
    fn default() -> Self {
        Self {
            max_time_s: 40.0,
            image_rms_px: 1e-4,
            settle_s: 0.5,
            mean_over_settle: false,
        }
    }
}

/// The convergence test of one run (see the module documentation).
#[derive(Debug, Clone)]
pub struct Convergence {
    bound_px: f64,
    settle_s: f64,
    window: usize,
    mean: bool,
    /// Instantaneous rule: consecutive steps below the bound.
    settled: usize,
    /// Mean rule: the errors of the last `window` steps after `t_f`, and their sum.
    recent: VecDeque<Vec<Vector2<f64>>>,
    sum: Vec<Vector2<f64>>,
}

impl Convergence {
    /// The rule of `stop` for a loop stepping every `dt` seconds.
    pub fn new(stop: &StopSpec, dt: f64) -> Self {
        let window = (stop.settle_s / dt).ceil().max(1.0) as usize;
        Self {
            bound_px: stop.image_rms_px,
            settle_s: stop.settle_s,
            window,
            mean: stop.mean_over_settle,
            settled: 0,
            recent: VecDeque::with_capacity(window + 1),
            sum: Vec::new(),
        }
    }

    /// Feed one step: `after_plan` when `t ≥ t_f`, `error` the points' image errors
    /// (measured − planned, pixels). Returns the reason when the run has converged.
    pub fn observe(&mut self, after_plan: bool, error: &[Vector2<f64>]) -> Option<String> {
        let rms = |e: &[Vector2<f64>]| {
            (e.iter().map(|d| d.norm_squared()).sum::<f64>() / e.len().max(1) as f64).sqrt()
        };
        if !after_plan {
            self.settled = 0;
            self.recent.clear();
            self.sum.clear();
            return None;
        }
        if !self.mean {
            let r = rms(error);
            if r < self.bound_px {
                self.settled += 1;
            } else {
                self.settled = 0;
            }
            return (self.settled >= self.window).then(|| {
                format!(
                    "image RMS error {r:.2e} px < {:.1e} px for {:.2} s",
                    self.bound_px, self.settle_s
                )
            });
        }
        if self.sum.len() != error.len() {
            self.recent.clear();
            self.sum = vec![Vector2::zeros(); error.len()];
        }
        for (s, e) in self.sum.iter_mut().zip(error) {
            *s += e;
        }
        // The oldest step leaves the window; its buffer takes the new one (no allocation
        // per step once the window is full).
        let mut slot = if self.recent.len() == self.window {
            let mut old = self.recent.pop_front().unwrap_or_default();
            for (s, e) in self.sum.iter_mut().zip(&old) {
                *s -= e;
            }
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
        // RMS of the window's mean error, from the running sum (no buffer per step).
        let n = self.window as f64;
        let r = (self.sum.iter().map(|s| (s / n).norm_squared()).sum::<f64>()
            / self.sum.len().max(1) as f64)
            .sqrt();
        (r < self.bound_px).then(|| {
            format!(
                "image error averaged over the last {:.2} s: RMS {r:.2e} px < {:.1e} px",
                self.settle_s, self.bound_px
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn stop(mean: bool) -> StopSpec {
        StopSpec {
            max_time_s: 10.0,
            image_rms_px: 0.2,
            settle_s: 1.0,
            mean_over_settle: mean,
        }
    }

    /// A loop resting at its goal under 1 px of image noise: the instantaneous rule never
    /// fires, the mean rule does once its window (60 steps at 60 Hz) is full, not before
    /// `t_f`, and not while the error has a bias above the bound.
    #[test]
    fn the_mean_rule_sees_a_noisy_loop_at_rest_and_the_instant_rule_does_not() {
        let noise = Normal::new(0.0, 1.0).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut draw = |bias: f64| -> Vec<Vector2<f64>> {
            (0..4)
                .map(|_| Vector2::new(bias + noise.sample(&mut rng), noise.sample(&mut rng)))
                .collect()
        };
        let (mut instant, mut mean) = (
            Convergence::new(&stop(false), 1.0 / 60.0),
            Convergence::new(&stop(true), 1.0 / 60.0),
        );
        for _ in 0..600 {
            let e = draw(0.0);
            assert!(instant.observe(false, &e).is_none());
            assert!(mean.observe(false, &e).is_none());
        }
        let mut fired = None;
        for k in 0..600 {
            let e = draw(0.0);
            assert!(instant.observe(true, &e).is_none());
            if mean.observe(true, &e).is_some() && fired.is_none() {
                fired = Some(k);
            }
        }
        let k = fired.expect("the mean rule fires");
        assert!((59..200).contains(&k), "fired at step {k}");
        // A bias of 0.5 px in x on every point (RMS 0.5 px > 0.2 px) never converges.
        let mut biased = Convergence::new(&stop(true), 1.0 / 60.0);
        for _ in 0..600 {
            assert!(biased.observe(true, &draw(0.5)).is_none());
        }
    }

    /// Without noise both rules agree: converged after `settle_s` below the bound.
    #[test]
    fn without_noise_both_rules_fire_after_the_settling_time() {
        for m in [false, true] {
            let mut c = Convergence::new(&stop(m), 0.1);
            let e = vec![Vector2::new(0.1, 0.0); 4];
            let steps = (0..100).position(|_| c.observe(true, &e).is_some());
            assert_eq!(steps, Some(9), "mean = {m}");
        }
    }
}
