//! When a run has diverged: what grows without bound. The loop ends as `diverged` when
//!
//! - the control input or the commanded twist is not finite, or a depth is not positive
//!   ([`super::ControlError::InvalidInput`]), or
//! - a depth estimate has been at a bound of the depth filter, `depth.max_depth` or
//!   `depth.min_depth`, for [`HOLD_S`] in all ([`DepthDivergence`]): the estimates grow
//!   (or shrink) without bound, and the filter's clamp is all that holds them. A depth
//!   that touches a bound for a few steps does not count: under pixel noise the filter's
//!   first corrections, from steps of almost no motion, can throw an estimate to the
//!   bound for a few steps before the motion makes the depths observable again (0.13 s
//!   in a trial of `coaxial_online_noise.toml` at σ = 0.2 px that then converges). A
//!   diverging filter throws its estimates between the bounds and the true depths again
//!   and again (0.6 s at the bound within 2.4 s for `robot_calib_40.toml` without the
//!   model check), so the time is summed, not taken in one stretch.
//!
//! An image error growing without bound ends the run as `features_lost` first (the
//! points leave the image). A twist beyond the speed limits is not a divergence: it is
//! saturated, or ends the run as `speed_limit` (`control.on_limit`).

/// How long (s) in all a depth estimate must have been at a bound of the filter to have
/// diverged.
pub const HOLD_S: f64 = 0.5;

/// Relative closeness to a bound of the depth filter that counts as being at it.
const AT_BOUND_REL: f64 = 1e-9;

/// The depth criterion of one run (module documentation).
#[derive(Debug, Clone)]
pub struct DepthDivergence {
    min_depth: f64,
    max_depth: f64,
    hold_steps: usize,
    /// Steps each point's estimate has been at a bound.
    at_bound: Vec<usize>,
}

impl DepthDivergence {
    /// The criterion for the filter's range `[min_depth, max_depth]`, in a loop stepping
    /// every `dt` seconds.
    pub fn new(min_depth: f64, max_depth: f64, dt: f64) -> Self {
        Self {
            min_depth,
            max_depth,
            hold_steps: (HOLD_S / dt).ceil().max(1.0) as usize,
            at_bound: Vec::new(),
        }
    }

    /// Feed one step's estimates; the first point that is at a bound and has been at
    /// one for [`HOLD_S`] in all: its index, depth and the bound.
    pub fn observe(&mut self, depths: &[f64]) -> Option<(usize, f64, f64)> {
        self.at_bound.resize(depths.len(), 0);
        let mut found = None;
        for (j, (&z, n)) in depths.iter().zip(&mut self.at_bound).enumerate() {
            let bound = if z >= self.max_depth * (1.0 - AT_BOUND_REL) {
                Some(self.max_depth)
            } else if z <= self.min_depth * (1.0 + AT_BOUND_REL) {
                Some(self.min_depth)
            } else {
                None
            };
            if bound.is_some() {
                *n += 1;
            }
            if found.is_none() && bound.is_some() && *n >= self.hold_steps {
                found = bound.map(|b| (j, z, b));
            }
        }
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_depth_at_a_bound_of_the_filter_for_long_enough_diverges() {
        let mut d = DepthDivergence::new(1e-3, 1e3, 0.1);
        // Thrown to the bound for 0.3 s and back: no divergence.
        for _ in 0..3 {
            assert_eq!(d.observe(&[0.7, 1e3]), None);
        }
        for _ in 0..20 {
            assert_eq!(d.observe(&[0.7, 0.9]), None);
        }
        // Back at the bound: the time adds up to 0.5 s.
        assert_eq!(d.observe(&[0.7, 1e3]), None);
        assert_eq!(d.observe(&[0.7, 1e3]), Some((1, 1e3, 1e3)));
        let mut d = DepthDivergence::new(1e-3, 1e3, 0.1);
        let hit = (0..20).position(|_| d.observe(&[1e-3, 0.8]).is_some());
        assert_eq!(hit, Some(4));
    }
}
