//! The four helices of §4.3.3 and how a scenario asks for one.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Which of the §4.3.3 modifications of the reference helix to apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HelixVariant {
    /// The helix of (4.56)–(4.71) with the rotation (4.53): the screw motion `C_i → C_f`.
    Original,
    /// (4.76)–(4.77): the helix mirrored in the plane of `G` with normal `v_p`
    /// (`S = diag(−1, 1, 1, 1)` between `M_G^{Ci}` and `M_E^G`).
    ConvexityFlip,
    /// (4.78): `u → −u`, `θ → 2π − θ` for both the rotation and the helix (the long way
    /// round the same screw axis).
    LongWay,
    /// Both modifications.
    LongWayConvexityFlip,
}

impl HelixVariant {
    /// Every variant, in the order used to break ties.
    pub const ALL: [HelixVariant; 4] = [
        HelixVariant::Original,
        HelixVariant::ConvexityFlip,
        HelixVariant::LongWay,
        HelixVariant::LongWayConvexityFlip,
    ];

    /// The name used in files (`original`, `convexity_flip`, `long_way`,
    /// `long_way_convexity_flip`).
    pub fn name(self) -> &'static str {
        match self {
            HelixVariant::Original => "original",
            HelixVariant::ConvexityFlip => "convexity_flip",
            HelixVariant::LongWay => "long_way",
            HelixVariant::LongWayConvexityFlip => "long_way_convexity_flip",
        }
    }

    /// True when (4.78) applies.
    pub fn long_way(self) -> bool {
        matches!(
            self,
            HelixVariant::LongWay | HelixVariant::LongWayConvexityFlip
        )
    }

    /// True when (4.76)–(4.77) apply.
    pub fn convexity_flip(self) -> bool {
        matches!(
            self,
            HelixVariant::ConvexityFlip | HelixVariant::LongWayConvexityFlip
        )
    }

    /// The variant with the given modifications.
    pub fn from_flags(long_way: bool, convexity_flip: bool) -> Self {
        match (long_way, convexity_flip) {
            (false, false) => HelixVariant::Original,
            (false, true) => HelixVariant::ConvexityFlip,
            (true, false) => HelixVariant::LongWay,
            (true, true) => HelixVariant::LongWayConvexityFlip,
        }
    }
}

impl fmt::Display for HelixVariant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for HelixVariant {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        HelixVariant::ALL.into_iter().find(|v| v.name() == s).ok_or_else(|| {
            format!(
                "unknown helix variant {s:?}; expected one of original, convexity_flip, long_way, long_way_convexity_flip"
            )
        })
    }
}

/// How the planner picks the helix variant: `auto` (by predicted image margin, see
/// [`super::choose_plan`]) or one variant by name. In files it is a single string.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum VariantChoice {
    /// Choose by field-of-view prediction.
    #[default]
    Auto,
    /// Use this variant whatever the prediction says (the prediction is still reported).
    Fixed(HelixVariant),
}

impl fmt::Display for VariantChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VariantChoice::Auto => f.write_str("auto"),
            VariantChoice::Fixed(v) => f.write_str(v.name()),
        }
    }
}

impl FromStr for VariantChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "auto" {
            return Ok(VariantChoice::Auto);
        }
        s.parse::<HelixVariant>().map(VariantChoice::Fixed).map_err(|_| {
            format!(
                "unknown helix choice {s:?}; expected auto, original, convexity_flip, long_way or long_way_convexity_flip"
            )
        })
    }
}

impl TryFrom<String> for VariantChoice {
    type Error = String;

    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<VariantChoice> for String {
    fn from(c: VariantChoice) -> String {
        c.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_serde() {
        for v in HelixVariant::ALL {
            let json = serde_json::to_string(&v).unwrap();
            assert_eq!(json, format!("\"{}\"", v.name()));
            assert_eq!(serde_json::from_str::<HelixVariant>(&json).unwrap(), v);
            assert_eq!(v.name().parse::<HelixVariant>().unwrap(), v);
            assert_eq!(
                HelixVariant::from_flags(v.long_way(), v.convexity_flip()),
                v
            );
            let c = VariantChoice::Fixed(v);
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(serde_json::from_str::<VariantChoice>(&json).unwrap(), c);
        }
        assert_eq!(
            serde_json::from_str::<VariantChoice>("\"auto\"").unwrap(),
            VariantChoice::Auto
        );
        assert!(serde_json::from_str::<VariantChoice>("\"longway\"").is_err());
        assert!("flip".parse::<HelixVariant>().is_err());
    }
}
