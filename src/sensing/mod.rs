//! Where the features come from: `sensing = projected` (analytic projection of the
//! target with optional seeded Gaussian pixel noise, thesis §6.1) or, in later builds,
//! `sensing = rendered` (wgpu image → vision pipeline). Both give pixel coordinates of
//! the target's features in a fixed order, or say which feature was lost and why.

pub mod projected;

use nalgebra::{Isometry3, Vector2};
use serde::{Deserialize, Serialize};

pub use projected::ProjectedSensor;

/// Which sensing chain a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SensingKind {
    /// Analytic projection (+ optional Gaussian noise).
    #[default]
    Projected,
    /// Rendered images and the vision pipeline.
    Rendered,
}

impl SensingKind {
    pub fn name(self) -> &'static str {
        match self {
            SensingKind::Projected => "projected",
            SensingKind::Rendered => "rendered",
        }
    }
}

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

/// A source of feature measurements.
pub trait Sensor {
    /// Pixel coordinates of every target feature seen from `target_from_camera`.
    fn measure(
        &mut self,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<Vec<Vector2<f64>>, FeatureLost>;
}
