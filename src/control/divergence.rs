//! When a run has diverged: what grows without bound. The loop ends as `diverged` when
//!
//! - the control input or the commanded twist is not finite, or a depth is not positive
//!   ([`super::ControlError::InvalidInput`]), or
//! - a depth estimate has run to the bound of the depth filter, `depth.max_depth` or
//!   `depth.min_depth` ([`diverging_depth`]): the estimates grow (or shrink) without
//!   bound, and the filter's clamp is all that holds them.
//!
//! An image error growing without bound ends the run as `features_lost` first (the
//! points leave the image). A twist beyond the speed limits is not a divergence: it is
//! saturated, or ends the run as `speed_limit` (`control.on_limit`).

/// Relative closeness to a bound of the depth filter that counts as having reached it.
const AT_BOUND_REL: f64 = 1e-9;

/// The first depth estimate at (or beyond) a bound of the filter's range
/// `[min_depth, max_depth]`: its index, value and the bound.
pub fn diverging_depth(
    depths: &[f64],
    min_depth: f64,
    max_depth: f64,
) -> Option<(usize, f64, f64)> {
    depths.iter().enumerate().find_map(|(j, &z)| {
        if z >= max_depth * (1.0 - AT_BOUND_REL) {
            Some((j, z, max_depth))
        } else if z <= min_depth * (1.0 + AT_BOUND_REL) {
            Some((j, z, min_depth))
        } else {
            None
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_depth_at_a_bound_of_the_filter_diverges() {
        assert_eq!(diverging_depth(&[0.7, 0.8], 1e-3, 1e3), None);
        assert_eq!(diverging_depth(&[0.7, 1e3], 1e-3, 1e3), Some((1, 1e3, 1e3)));
        assert_eq!(
            diverging_depth(&[1e-3, 0.8], 1e-3, 1e3),
            Some((0, 1e-3, 1e-3))
        );
    }
}
