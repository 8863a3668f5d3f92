//! Why a feature could not be measured in a frame (the tracker's and the sensors'
//! answer).

use serde::Serialize;

/// Why a feature could not be measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LossReason {
    /// The point projects outside the image.
    OutOfView,
    /// The point is behind the camera (or on its focal plane).
    BehindCamera,
    /// The feature was not found where it was predicted (hidden, or too faint or too
    /// small to be detected).
    Occluded,
    /// The feature's image merged with another feature's.
    Merged,
}

impl LossReason {
    /// What happened to the feature, in words ("point 2 left the image").
    pub fn describe(self) -> &'static str {
        match self {
            LossReason::OutOfView => "left the image",
            LossReason::BehindCamera => "went behind the camera",
            LossReason::Occluded => "was occluded (not found in its search window)",
            LossReason::Merged => "merged with another feature",
        }
    }
}

/// A feature that could not be measured in a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("feature point {feature} lost ({reason:?})")]
pub struct FeatureLost {
    pub feature: usize,
    pub reason: LossReason,
}
