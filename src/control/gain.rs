//! The gain `λ` (the `k` of (4.32)): constant, or ViSP's adaptive gain
//! (`vpAdaptiveGain`): high near the goal, where the error is small and a constant
//! gain's exponential convergence is slow, and low far from it, where a high gain would
//! command large twists.

use serde::{Deserialize, Serialize};

/// `[control] gain`: a number (a constant `λ`, 1/s) or a table
/// `{ at_zero, at_infinity, slope_at_zero }` for the adaptive gain
///
/// `λ(‖e‖) = (λ₀ − λ∞) exp(−λ'₀ ‖e‖ / (λ₀ − λ∞)) + λ∞`
///
/// with `λ₀ = λ(0)` (`at_zero`, 1/s), `λ∞ = λ(∞)` (`at_infinity`, 1/s) and `λ'₀` the
/// slope of `λ` at `‖e‖ = 0` (`slope_at_zero`, taken positive: `λ` falls from `λ₀`
/// by `λ'₀` per unit of error). `‖e‖` is the infinity norm of the error `e = x_d − x`
/// of (4.31) in normalized image coordinates, as ViSP's `vpServo` evaluates it on its
/// task error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Gain {
    Constant(f64),
    Adaptive(AdaptiveGain),
}

impl<'de> Deserialize<'de> for Gain {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Gain;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a gain: a number (1/s) or a table { at_zero, at_infinity, slope_at_zero }",
                )
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Gain, E> {
                Ok(Gain::Constant(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Gain, E> {
                Ok(Gain::Constant(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Gain, E> {
                Ok(Gain::Constant(v as f64))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Gain, A::Error> {
                AdaptiveGain::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    .map(Gain::Adaptive)
            }
        }
        d.deserialize_any(V)
    }
}

/// The parameters of ViSP's adaptive gain (see [`Gain`]).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveGain {
    /// `λ₀ = λ(0)`, 1/s.
    pub at_zero: f64,
    /// `λ∞ = λ(∞)`, 1/s.
    pub at_infinity: f64,
    /// `λ'₀`, the (positive) rate at which `λ` falls from `λ₀` per unit of `‖e‖∞`.
    pub slope_at_zero: f64,
}

impl Default for Gain {
    fn default() -> Self {
        Gain::Constant(1.0)
    }
}

impl Gain {
    /// `λ` for an error of infinity norm `error_norm` (normalized coordinates).
    pub fn value(&self, error_norm: f64) -> f64 {
        match *self {
            Gain::Constant(k) => k,
            Gain::Adaptive(AdaptiveGain {
                at_zero,
                at_infinity,
                slope_at_zero,
            }) => {
                let a = at_zero - at_infinity;
                if a == 0.0 {
                    return at_infinity;
                }
                a * (-slope_at_zero * error_norm / a).exp() + at_infinity
            }
        }
    }

    /// The largest value the gain takes (for the stability of the sampled loop,
    /// `λ_max · period < 1`).
    pub fn largest(&self) -> f64 {
        match *self {
            Gain::Constant(k) => k,
            Gain::Adaptive(g) => g.at_zero.max(g.at_infinity),
        }
    }

    /// Why the gain is unusable, if it is: `(field, reason)`, the field relative to
    /// `control.gain`.
    pub fn problem(&self) -> Option<(&'static str, String)> {
        let bad = |v: f64| !(v.is_finite() && v > 0.0);
        match *self {
            Gain::Constant(k) if bad(k) => {
                Some(("", format!("must be a positive finite number, got {k}")))
            }
            Gain::Constant(_) => None,
            Gain::Adaptive(g) => {
                if bad(g.at_zero) {
                    Some((
                        ".at_zero",
                        format!("must be a positive finite number, got {}", g.at_zero),
                    ))
                } else if bad(g.at_infinity) {
                    Some((
                        ".at_infinity",
                        format!("must be a positive finite number, got {}", g.at_infinity),
                    ))
                } else if !(g.slope_at_zero.is_finite() && g.slope_at_zero >= 0.0) {
                    Some((
                        ".slope_at_zero",
                        format!("must be a finite number ≥ 0, got {}", g.slope_at_zero),
                    ))
                } else if g.at_zero < g.at_infinity {
                    Some((
                        ".at_zero",
                        format!(
                        "λ(0) = {} must be at least λ(∞) = {} (the gain falls as the error grows)",
                        g.at_zero, g.at_infinity
                    ),
                    ))
                } else {
                    None
                }
            }
        }
    }

    /// `constant` or `adaptive`.
    pub fn kind(&self) -> &'static str {
        match self {
            Gain::Constant(_) => "constant",
            Gain::Adaptive(_) => "adaptive",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ViSP's `vpAdaptiveGain(4, 0.4, 30)`: λ(0) = 4, λ(∞) = 0.4, slope −30 at 0.
    #[test]
    fn the_adaptive_gain_has_its_three_defining_values() {
        let g = Gain::Adaptive(AdaptiveGain {
            at_zero: 4.0,
            at_infinity: 0.4,
            slope_at_zero: 30.0,
        });
        assert!((g.value(0.0) - 4.0).abs() < 1e-12);
        assert!((g.value(1e3) - 0.4).abs() < 1e-12);
        let h = 1e-7;
        let slope = (g.value(h) - g.value(0.0)) / h;
        assert!((slope + 30.0).abs() < 1e-4, "{slope}");
        // Decreasing in between.
        assert!(g.value(0.05) < g.value(0.01) && g.value(0.05) > 0.4);
        assert_eq!(g.largest(), 4.0);
        assert!(g.problem().is_none());
    }

    #[test]
    fn a_gain_is_a_number_or_a_table_in_files() {
        #[derive(Debug, Deserialize)]
        struct C {
            gain: Gain,
        }
        let c: C = toml::from_str("gain = 0.5").unwrap();
        assert_eq!(c.gain, Gain::Constant(0.5));
        let c: C =
            toml::from_str("gain = { at_zero = 4.0, at_infinity = 0.4, slope_at_zero = 30.0 }")
                .unwrap();
        assert_eq!(c.gain.kind(), "adaptive");
        let bad = Gain::Adaptive(AdaptiveGain {
            at_zero: 0.1,
            at_infinity: 0.4,
            slope_at_zero: 30.0,
        });
        assert_eq!(bad.problem().unwrap().0, ".at_zero");
        let e = toml::from_str::<C>("gain = \"fast\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a number (1/s) or a table"), "{e}");
        let e = toml::from_str::<C>("gain = { at_zero = 4.0 }")
            .unwrap_err()
            .to_string();
        assert!(e.contains("at_infinity"), "{e}");
    }
}
