//! Rendered sensing of a coaxial target: each view is drawn by the renderer
//! ([`crate::scenario::coaxial_lathe`]: the dark disc on the lid, the dark strip above
//! the base, the reference stripe) and measured from its pixels by
//! [`crate::vision::coaxial_rims`] (its ellipses are direct fits of the edge points,
//! weighted towards the arcs' ends so that they follow the motion smoothly); the edge
//! points are what the maximum-likelihood refinement of [`super::refine`] sees.

use std::time::Instant;

use nalgebra::Isometry3;

use super::sensor::{CoaxialLost, CoaxialMeasurement, CoaxialSensing, RimPoints};
use super::target::CoaxialTarget;
use crate::geometry::Camera;
use crate::render::{GpuScene, RenderInfo, RenderSettings, Renderer, Scene};
use crate::sensing::SensorBusy;
use crate::vision::coaxial_rims::CoaxialRimDetector;

/// What a task needs to render its views: the scene and the render settings (an error
/// when the scenario's or the environment's backend choice is invalid).
#[derive(Debug, Clone)]
pub struct CoaxialRendering {
    pub scene: Scene,
    pub settings: Result<RenderSettings, String>,
}

/// The rendered sensor of a coaxial target.
pub struct RenderedCoaxialSensor {
    renderer: Renderer,
    scene: GpuScene,
    detector: CoaxialRimDetector,
    /// `C₁` (the circle of `P_r`) is the upper circle, on the lid.
    first_is_upper: bool,
    busy: SensorBusy,
}

impl RenderedCoaxialSensor {
    /// A renderer of `camera` with `rendering`'s scene uploaded.
    pub fn new(
        camera: &Camera,
        target: &CoaxialTarget,
        rendering: &CoaxialRendering,
    ) -> Result<Self, String> {
        let settings = rendering.settings.clone()?;
        let renderer = Renderer::new(camera, &settings).map_err(|e| e.to_string())?;
        let scene = renderer
            .upload(&rendering.scene)
            .map_err(|e| e.to_string())?;
        Ok(Self {
            renderer,
            scene,
            detector: CoaxialRimDetector::default(),
            first_is_upper: target.circles[0].height >= target.circles[1].height,
            busy: SensorBusy::default(),
        })
    }

    /// The adapter and backend the views are rendered with.
    pub fn info(&self) -> &RenderInfo {
        self.renderer.info()
    }
}

impl CoaxialSensing for RenderedCoaxialSensor {
    fn image(&self) -> Option<&image::GrayImage> {
        Some(self.renderer.last_grey())
    }

    fn busy(&self) -> Option<SensorBusy> {
        Some(self.busy)
    }

    fn measure_with_points(
        &mut self,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<(CoaxialMeasurement, RimPoints), CoaxialLost> {
        let started = Instant::now();
        let image = self
            .renderer
            .render(&self.scene, target_from_camera)
            .map_err(|e| CoaxialLost::Render(e.to_string()))?;
        let rendered = Instant::now();
        self.busy.render_s += (rendered - started).as_secs_f64();
        self.busy.frames += 1;
        let rims = self.detector.detect(image);
        self.busy.measure_s += rendered.elapsed().as_secs_f64();
        let rims = rims.map_err(|e| CoaxialLost::Image(e.to_string()))?;
        let reference_px = rims.reference;
        let [first, second] = if self.first_is_upper {
            [rims.upper, rims.lower]
        } else {
            [rims.lower, rims.upper]
        };
        Ok((
            CoaxialMeasurement {
                conics: [first.conic.0, second.conic.0],
                reference_px,
            },
            [first.points, second.points],
        ))
    }
}
