//! The planning time `t_f` of the quintic law (4.44): given in seconds, or `auto`, the
//! shortest `t_f` whose planned camera twist stays within the speed limits.
//!
//! With `s(t) = σ(t / t_f)` (σ the quintic of (4.44)–(4.45) on `[0, 1]`), the planned
//! body twist at `t` is the path's twist per unit of `s` times `ṡ = σ'(τ) / t_f`:
//! `‖v(t)‖ = d̂_i ‖dts_d/ds‖ σ'(τ) / t_f` (the path is scaled by `d_i`, which the planner
//! does not know; `d̂_i` is the loop's starting estimate, `depth.initial_scale`) and
//! `‖ω(t)‖ = ‖ω_s‖ σ'(τ) / t_f`. Both fall as `1/t_f`, so the shortest duration is
//!
//! `t_f = max_τ max(d̂_i ‖dts_d/ds‖ σ'(τ) / v_max, ‖ω_s‖ σ'(τ) / ω_max)`,
//!
//! sampled at [`DURATION_SAMPLES`] values of `τ`, and at least [`MIN_AUTO_DURATION_S`].
//! For the constant-axis rotation (4.53), `‖ω_s‖ = θ` and the angular bound is
//! `15 θ / (8 ω_max)` (σ' peaks at 15/8). The feedback term of (4.32) comes on top of
//! the planned twist; what exceeds the limits then is saturated (`control.on_limit`).

use serde::{Deserialize, Serialize};

use super::{HomographyPath, PlanningError, QuinticTimeLaw};
use crate::geometry::rotation_angle;

/// Samples of `τ ∈ [0, 1]` (both ends included) at which the planned speeds are taken.
pub const DURATION_SAMPLES: usize = 1001;

/// The shortest automatic duration (s): a plan of nearly no motion still takes a second,
/// sixty steps of the 60 Hz loop, for its reference to be followed.
pub const MIN_AUTO_DURATION_S: f64 = 1.0;

/// `[planner] duration_s`: seconds, or `"auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum DurationSpec {
    Seconds(f64),
    Auto(AutoWord),
}

impl<'de> Deserialize<'de> for DurationSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = DurationSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a duration: a number of seconds or \"auto\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<DurationSpec, E> {
                Ok(DurationSpec::Seconds(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<DurationSpec, E> {
                Ok(DurationSpec::Seconds(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<DurationSpec, E> {
                Ok(DurationSpec::Seconds(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<DurationSpec, E> {
                match v {
                    "auto" => Ok(DurationSpec::Auto(AutoWord::Auto)),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// The word `auto` (any other string is refused).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AutoWord {
    Auto,
}

impl Default for DurationSpec {
    fn default() -> Self {
        DurationSpec::Seconds(10.0)
    }
}

impl DurationSpec {
    /// The seconds given, `None` for `auto`.
    pub fn seconds(&self) -> Option<f64> {
        match *self {
            DurationSpec::Seconds(s) => Some(s),
            DurationSpec::Auto(_) => None,
        }
    }
}

impl std::fmt::Display for DurationSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DurationSpec::Seconds(s) => write!(f, "{s} s"),
            DurationSpec::Auto(_) => f.write_str("auto"),
        }
    }
}

/// The speed limits an automatic duration keeps the planned twist within.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedBudget {
    /// Largest `‖v‖` (m/s).
    pub linear: f64,
    /// Largest `‖ω‖` (rad/s).
    pub angular: f64,
    /// The estimate `d̂_i` (m) that turns the scaled path into metres.
    pub scale_m: f64,
}

/// How the plan's duration is found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlanTime {
    /// This law, whatever the path.
    Fixed(QuinticTimeLaw),
    /// The shortest law whose planned twist stays within the budget.
    Shortest(SpeedBudget),
}

impl From<QuinticTimeLaw> for PlanTime {
    fn from(law: QuinticTimeLaw) -> Self {
        PlanTime::Fixed(law)
    }
}

/// The peak planned speeds of a path per unit of `1 / t_f`: `max_τ d̂ ‖dts/ds‖ σ'(τ)`
/// (m) and `max_τ ‖ω_s‖ σ'(τ)` (rad); the planned speeds of a plan of duration `t_f`
/// are these over `t_f`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakSpeeds {
    pub linear_m: f64,
    pub angular_rad: f64,
}

/// The peak speeds of `path` (see [`PeakSpeeds`]), its translation scaled by `scale_m`.
pub fn peak_speeds<P: HomographyPath>(path: &P, scale_m: f64) -> PeakSpeeds {
    let unit = QuinticTimeLaw::new(1.0).expect("1 s is a valid duration");
    let h = 1e-6;
    let mut peak = PeakSpeeds {
        linear_m: 0.0,
        angular_rad: 0.0,
    };
    for k in 0..DURATION_SAMPLES {
        let tau = k as f64 / (DURATION_SAMPLES - 1) as f64;
        let s = unit.s(tau);
        let rate = unit.s_dot(tau);
        if rate <= 0.0 {
            continue;
        }
        let (a, b) = (path.scaled_pose(s - h), path.scaled_pose(s + h));
        let linear = (b.translation.vector - a.translation.vector).norm() / (2.0 * h);
        let relative = (a.rotation.inverse() * b.rotation).to_rotation_matrix();
        let angular = rotation_angle(relative.matrix()) / (2.0 * h);
        peak.linear_m = peak.linear_m.max(scale_m * linear * rate);
        peak.angular_rad = peak.angular_rad.max(angular * rate);
    }
    peak
}

/// What an automatic duration was limited by, for the plan's report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AutoDuration {
    pub duration_s: f64,
    /// `linear`, `angular` or `minimum` ([`MIN_AUTO_DURATION_S`]); on an arm also
    /// `joint_speed` (`feature::arm_plan`).
    pub limited_by: &'static str,
    /// The peak planned speeds at that duration (m/s, rad/s).
    pub peak_linear_m_s: f64,
    pub peak_angular_rad_s: f64,
}

/// The shortest duration of `path` within `budget` (module documentation).
pub fn shortest_duration<P: HomographyPath>(path: &P, budget: &SpeedBudget) -> AutoDuration {
    let peak = peak_speeds(path, budget.scale_m);
    let linear = peak.linear_m / budget.linear;
    let angular = peak.angular_rad / budget.angular;
    let (duration_s, limited_by) = if linear.max(angular) <= MIN_AUTO_DURATION_S {
        (MIN_AUTO_DURATION_S, "minimum")
    } else if linear >= angular {
        (linear, "linear")
    } else {
        (angular, "angular")
    };
    AutoDuration {
        duration_s,
        limited_by,
        peak_linear_m_s: peak.linear_m / duration_s,
        peak_angular_rad_s: peak.angular_rad / duration_s,
    }
}

impl PlanTime {
    /// The law for `path`, and how an automatic duration was found.
    pub fn law_for<P: HomographyPath>(
        &self,
        path: &P,
    ) -> Result<(QuinticTimeLaw, Option<AutoDuration>), PlanningError> {
        match self {
            PlanTime::Fixed(law) => Ok((*law, None)),
            PlanTime::Shortest(budget) => {
                let auto = shortest_duration(path, budget);
                Ok((QuinticTimeLaw::new(auto.duration_s)?, Some(auto)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::rodrigues;
    use crate::planning::{HelixVariant, ImagePlan, ReferencePath};
    use nalgebra::{Vector2, Vector3};

    fn budget(linear: f64, angular: f64) -> SpeedBudget {
        SpeedBudget {
            linear,
            angular,
            scale_m: 0.8,
        }
    }

    /// A pure rotation of θ: `t_f = 15 θ / (8 ω_max)`; the planned twist of the law's
    /// plan then peaks at the limit, sampled finely from the image plan itself.
    #[test]
    fn a_pure_rotation_takes_fifteen_eighths_of_its_angle_over_the_limit() {
        let theta = 2.0_f64;
        let r = rodrigues(&Vector3::new(0.2, -0.1, 1.0).normalize(), theta);
        let path = ReferencePath::new(&r, &Vector3::zeros(), &Vector3::z(), HelixVariant::Original);
        let auto = shortest_duration(&path, &budget(1.0, 0.5));
        assert_eq!(auto.limited_by, "angular");
        assert!(
            (auto.duration_s - 15.0 * theta / 8.0 / 0.5).abs() < 1e-5,
            "{auto:?}"
        );
        assert!((auto.peak_angular_rad_s - 0.5).abs() < 1e-6);
        assert_eq!(auto.peak_linear_m_s, 0.0);
    }

    proptest::proptest! {
        /// For any helix, the planned twist of the automatic duration (by finite
        /// differences of the planned pose in time) stays within both limits and meets
        /// one of them (unless the minimum duration holds).
        #[test]
        fn the_planned_twist_stays_within_the_limits(
            (r, ts, n, v) in crate::planning::fixtures::configuration(0.1..3.0),
            lin in 0.05f64..1.0,
            ang in 0.05f64..1.0,
        ) {
            let path = ReferencePath::new(&r, &ts, &n, v);
            let b = budget(lin, ang);
            let auto = shortest_duration(&path, &b);
            let plan = ImagePlan::new(path, QuinticTimeLaw::new(auto.duration_s).unwrap(), &[Vector2::zeros()]);
            let tf = auto.duration_s;
            let (mut top_v, mut top_w) = (0.0_f64, 0.0_f64);
            let dt = 1e-5 * tf;
            for k in 1..2000 {
                let t = tf * k as f64 / 2000.0;
                let s0 = plan.time_law.s(t - dt);
                let s1 = plan.time_law.s(t + dt);
                let (a, c) = (plan.path.scaled_pose(s0), plan.path.scaled_pose(s1));
                let v = b.scale_m * (c.translation.vector - a.translation.vector).norm() / (2.0 * dt);
                let w = (a.rotation.inverse() * c.rotation).angle() / (2.0 * dt);
                top_v = top_v.max(v);
                top_w = top_w.max(w);
            }
            proptest::prop_assert!(top_v <= lin * (1.0 + 1e-3), "{top_v} > {lin}");
            proptest::prop_assert!(top_w <= ang * (1.0 + 1e-3), "{top_w} > {ang}");
            if auto.limited_by != "minimum" {
                proptest::prop_assert!(top_v >= lin * 0.99 || top_w >= ang * 0.99);
            }
        }
    }

    #[test]
    fn durations_are_seconds_or_auto_in_files() {
        #[derive(Debug, Deserialize)]
        struct P {
            duration_s: DurationSpec,
        }
        let p: P = toml::from_str("duration_s = 10").unwrap();
        assert_eq!(p.duration_s.seconds(), Some(10.0));
        let p: P = toml::from_str("duration_s = \"auto\"").unwrap();
        assert_eq!(p.duration_s.seconds(), None);
        let e = toml::from_str::<P>("duration_s = \"fast\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a number of seconds or \"auto\""), "{e}");
    }
}
