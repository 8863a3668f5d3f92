//! The speed limits of the commanded twist (`[control] max_linear_speed`,
//! `max_angular_speed`, `on_limit`) and what a twist beyond them does.

use serde::{Deserialize, Serialize};

use crate::geometry::Twist;

/// `[control] on_limit`: what a twist beyond the speed limits does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OnLimit {
    /// The whole twist is scaled into the limits, its direction kept (as a robot
    /// controller saturates); on an arm the joint speeds are, too (the damped least
    /// squares scale the whole `q̇` into the joints' velocity limits).
    #[default]
    Saturate,
    /// The run ends as `speed_limit`.
    Stop,
}

/// The speed limits of a camera twist `(v, ω)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimits {
    /// Largest `‖v‖` (m/s).
    pub linear: f64,
    /// Largest `‖ω‖` (rad/s).
    pub angular: f64,
}

/// A twist within the limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limited {
    pub twist: Twist,
    /// The factor the twist was scaled by (1: within the limits).
    pub scale: f64,
    /// `‖v‖`, `‖ω‖` as commanded, before the scaling.
    pub linear: f64,
    pub angular: f64,
}

impl SpeedLimits {
    /// The twist scaled by the largest factor `≤ 1` that brings both `‖v‖` and `‖ω‖`
    /// within their limits (the direction of the six-vector kept). `None` when the twist
    /// is not finite.
    pub fn saturate(&self, w: &Twist) -> Option<Limited> {
        if !w.iter().all(|x| x.is_finite()) {
            return None;
        }
        let linear = w.fixed_rows::<3>(0).norm();
        let angular = w.fixed_rows::<3>(3).norm();
        let mut scale: f64 = 1.0;
        if linear > self.linear {
            scale = scale.min(self.linear / linear);
        }
        if angular > self.angular {
            scale = scale.min(self.angular / angular);
        }
        Some(Limited {
            twist: w * scale,
            scale,
            linear,
            angular,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        /// The scaled twist is within both limits, parallel to the command, and scaled
        /// only when needed, by the largest such factor.
        #[test]
        fn saturation_keeps_the_direction_and_meets_the_limits(
            w in proptest::array::uniform6(-20.0f64..20.0),
            lin in 0.01f64..5.0,
            ang in 0.01f64..5.0,
        ) {
            let w = Twist::from_row_slice(&w);
            let limits = SpeedLimits { linear: lin, angular: ang };
            let l = limits.saturate(&w).unwrap();
            let v = l.twist.fixed_rows::<3>(0).norm();
            let o = l.twist.fixed_rows::<3>(3).norm();
            proptest::prop_assert!(v <= lin * (1.0 + 1e-12) && o <= ang * (1.0 + 1e-12));
            proptest::prop_assert!((l.twist - w * l.scale).norm() <= 1e-12 * w.norm());
            let within = l.linear <= lin && l.angular <= ang;
            proptest::prop_assert_eq!(within, l.scale == 1.0);
            if !within {
                // One of the two limits is met exactly.
                proptest::prop_assert!((v - lin).abs() < 1e-9 * lin || (o - ang).abs() < 1e-9 * ang);
            }
        }
    }

    #[test]
    fn a_twist_that_is_not_finite_is_refused() {
        let limits = SpeedLimits {
            linear: 1.0,
            angular: 1.0,
        };
        let mut w = Twist::zeros();
        w[4] = f64::NAN;
        assert!(limits.saturate(&w).is_none());
    }
}
