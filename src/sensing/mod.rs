//! Where the features come from: `sensing = projected` (analytic projection of the
//! target with optional seeded Gaussian pixel noise, thesis §6.1) or `sensing =
//! rendered` (the wgpu camera image → the vision pipeline, thesis §4.1.1). Both give
//! pixel coordinates of the target's features in a fixed order, or say which feature
//! was lost and why.

pub(crate) mod camera_image;
pub(crate) mod occluder;
pub(crate) mod projected;
pub(crate) mod rendered;

use nalgebra::{Isometry3, Vector2};
use serde::{Deserialize, Serialize};

pub use occluder::Occluder;
pub use projected::ProjectedSensor;
pub use rendered::{RenderedSensor, TargetLayout, VisionSettings};

pub use crate::vision::{FeatureLost, LossReason};
pub use camera_image::{CameraImage, ImageEllipse};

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

/// Why a sensor gave no measurement.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensingError {
    /// A feature could not be measured (it left the image, was hidden, merged).
    #[error(transparent)]
    Lost(#[from] FeatureLost),
    /// The features were seen but could not be labelled with the target's points.
    #[error("the target's points could not be identified in the image: {0}")]
    Unidentified(String),
    /// The camera image could not be produced.
    #[error("rendering the camera image failed: {0}")]
    Render(String),
}

/// A source of feature measurements.
pub trait Sensor {
    /// Pixel coordinates of every target feature seen from `target_from_camera`.
    fn measure(
        &mut self,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<Vec<Vector2<f64>>, SensingError>;

    /// The simulation time of the next measurements (the on-line loop sets it; the
    /// off-line views have none): time-dependent scene content (an occluder) follows it.
    fn set_time(&mut self, _t_s: f64) {}

    /// The next measurement is a view of its own (an off-line view, or the first frame
    /// of the on-line loop): nothing is carried over from the previous one.
    fn new_view(&mut self) {}

    /// How far (pixels) each feature is expected to move in the image between the
    /// last measurement and the next one: the planned motion `x_d(t_{k+1}) − x_d(t_k)`.
    fn expect_motion(&mut self, _motion_px: &[Vector2<f64>]) {}

    /// Whether [`Self::image`] must give whole frames. When nobody looks at the images
    /// (`false`), a camera may read out only the regions its tracking measures; the
    /// measurements are the same either way.
    fn set_whole_frames(&mut self, _whole: bool) {}

    /// The camera image of the last measurement, when the sensor has one (and it is a
    /// whole frame).
    fn image(&self) -> Option<CameraImage<'_>> {
        None
    }

    /// The ellipses fitted in the last image (the dots' image ellipses), for the
    /// recordings' annotations.
    fn ellipses(&self) -> Vec<ImageEllipse> {
        Vec::new()
    }

    /// Wall time spent so far drawing images and measuring them.
    fn busy(&self) -> SensorBusy {
        SensorBusy::default()
    }
}

/// Wall time (s) a sensor spent, by stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SensorBusy {
    /// Producing the camera image (render + readback).
    pub render_s: f64,
    /// Measuring the features in it (detection, labelling, tracking, correction), or
    /// projecting them.
    pub measure_s: f64,
    /// Measurements made.
    pub frames: u64,
    /// Of those, frames read out as the tracker's regions only (see
    /// [`Sensor::set_whole_frames`]).
    pub region_frames: u64,
}
