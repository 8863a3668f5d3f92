//! `sensing = rendered`: the camera image drawn by the wgpu renderer ([`crate::render`])
//! and measured by the vision pipeline ([`crate::vision`]), as on the thesis' robot
//! (§4.1.1: features extraction, matching, tracking).
//!
//! - A **new view** (each off-line view, and the first frame of the on-line loop) is
//!   rendered in colour; every dot of the whole image is detected, the marker is found
//!   by its colour ([`crate::vision::colour`]; by its hole for a grey image) and the
//!   dots are labelled: a planar target's by the rule of
//!   [`crate::vision::correspondence`]; a non-planar target's dots, on the differently
//!   shaded faces of its solid, are detected by tiles ([`crate::vision::tiles`]) and
//!   labelled by the target's known layout ([`crate::vision::solid_layout`]), the
//!   points its solid hides reported as occluded.
//! - The **following frames** are rendered in grey and tracked
//!   ([`crate::vision::tracking`]): each dot is searched in a window around its
//!   prediction (its last position moved by the planned image motion given by
//!   [`Sensor::expect_motion`], else by its last motion). When no one looks at the
//!   images ([`Sensor::set_whole_frames`]), only the tracker's windows are drawn and
//!   read back, as a camera's region-of-interest readout; the pixels there are those of
//!   the whole frame, so the measurements are identical (test
//!   `region_readout_measures_as_whole_frames`). A search that must leave its region
//!   (a dot cut by its window) takes the whole frame. A whole frame that someone looks
//!   at is kept in colour when the frames carry no pixel noise (the grey image is then
//!   its luminance, measured alike); with noise, the noisy grey image the vision saw.
//!
//! The pixels returned are the measured (distorted, when the lens is) centroids
//! (a planar target's corrected for the perspective bias, [`crate::vision::perspective`];
//! a non-planar target's as measured: the bias of a few hundredths of a pixel is the
//! same in the goal image, where the loop ends); the
//! loop undistorts and normalizes them with the camera model (§2.4.4.1), exactly as it
//! does for the projected sensor.

use image::{GrayImage, RgbImage};
use nalgebra::{Isometry3, Vector2};

use std::time::Instant;

use super::CameraImage;
use super::{SensingError, Sensor, SensorBusy};
use crate::render::effects::luminance;
use crate::render::{GpuScene, RenderError, RenderInfo, Renderer};
use crate::vision::colour::{has_colour, mark_colour_markers};
use crate::vision::perspective::corrected_centres;
use crate::vision::solid_layout::{LabellingError, SolidLayout};
use crate::vision::tiles::{detect_by_tiles, TileSettings};
use crate::vision::tracking::Prior;
use crate::vision::{
    Dot, DotDetector, DotSettings, FeatureLost, LossReason, PlanarLayout, Tracker, TrackerSettings,
    Window,
};

/// How a rendered sensor labels the dots of a new view.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetLayout {
    /// Dots on a plane: the hull rule ([`crate::vision::correspondence`]).
    Planar(PlanarLayout),
    /// Points on a solid: the known layout ([`crate::vision::solid_layout`]).
    Solid(SolidLayout),
}

impl From<PlanarLayout> for TargetLayout {
    fn from(l: PlanarLayout) -> Self {
        Self::Planar(l)
    }
}

impl From<SolidLayout> for TargetLayout {
    fn from(l: SolidLayout) -> Self {
        Self::Solid(l)
    }
}

/// A labelling failure as the loop reports it: a point hidden by the target's solid or
/// outside the image is a lost feature (by index and reason), anything else an
/// unidentified view.
fn labelling_error(e: LabellingError, cut: usize) -> SensingError {
    let lost = |points: &[usize], reason| {
        SensingError::Lost(FeatureLost {
            feature: points[0],
            reason,
        })
    };
    match &e {
        LabellingError::Hidden { points } if !points.is_empty() => {
            lost(points, LossReason::Occluded)
        }
        LabellingError::OutOfView { points } if !points.is_empty() => {
            lost(points, LossReason::OutOfView)
        }
        _ => unidentified(&e, cut),
    }
}

/// Dots that could not be labelled, with the number of blobs cut by the image border
/// (left out of the labelling) when there are any.
fn unidentified(e: &dyn std::fmt::Display, cut: usize) -> SensingError {
    SensingError::Unidentified(if cut > 0 {
        format!("{e} ({cut} more cut by the image border)")
    } else {
        e.to_string()
    })
}

/// Settings of the vision chain of a rendered sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VisionSettings {
    pub tracker: TrackerSettings,
    /// Least red − green excess (grey levels) of the colour marker
    /// ([`crate::vision::colour::red_excess`]).
    pub min_marker_excess: f64,
}

impl Default for VisionSettings {
    fn default() -> Self {
        let dots = DotSettings {
            // Grazing views (thesis §6.1.1 Simulation II's goal view) image the dots
            // as sub-pixel-thin slivers 15–20 px long.
            max_aspect: 60.0,
            min_area_px: 3.0,
            min_fill: 0.5,
            max_fill: 1.6,
            weak_coverage: Some(0.25),
            ..DotSettings::default()
        };
        Self {
            tracker: TrackerSettings {
                dots,
                // The loop predicts each dot by its planned image motion, within a pixel
                // or two: a window of 1.5 radii (plus the motion) holds it, and the
                // regions drawn for tracking are then half the size of 2.5 radii'.
                window_radii: 1.5,
                ..TrackerSettings::default()
            },
            min_marker_excess: crate::vision::colour::MIN_MARKER_EXCESS,
        }
    }
}

/// The rendered camera and its vision pipeline.
pub struct RenderedSensor {
    renderer: Renderer,
    scene: GpuScene,
    layout: TargetLayout,
    settings: VisionSettings,
    detector: DotDetector,
    tracker: Option<Tracker>,
    planned_motion: Option<Vec<Vector2<f64>>>,
    dots: Vec<Dot>,
    rgb: RgbImage,
    grey: GrayImage,
    busy: SensorBusy,
    /// Whole frames wanted (else the tracker's regions only, when the renderer can).
    whole_frames: bool,
    /// The last frame holds only the tracker's regions.
    partial: bool,
    /// `rgb` is the last frame in colour (a new view, or a tracked whole frame without
    /// pixel noise).
    colour_frame: bool,
    /// The scenario's occluder (the scene's first extra mesh) and the time it is at.
    occluder: Option<super::Occluder>,
}

impl RenderedSensor {
    /// A sensor drawing `scene` (already uploaded to `renderer`) and labelling its dots
    /// with `layout`.
    pub fn new(
        renderer: Renderer,
        scene: GpuScene,
        layout: impl Into<TargetLayout>,
        settings: VisionSettings,
    ) -> Self {
        let layout = layout.into();
        let (w, h) = (renderer.camera().width, renderer.camera().height);
        Self {
            renderer,
            scene,
            layout,
            detector: DotDetector::new(settings.tracker.dots),
            settings,
            tracker: None,
            planned_motion: None,
            dots: Vec::new(),
            rgb: RgbImage::new(w, h),
            grey: GrayImage::new(w, h),
            busy: SensorBusy::default(),
            whole_frames: true,
            partial: false,
            colour_frame: false,
            occluder: None,
        }
    }

    /// Move `occluder` through the rendered view at the loop's times.
    pub fn set_occluder(&mut self, occluder: Option<super::Occluder>) {
        self.occluder = occluder;
    }

    /// The adapter and backend the frames are rendered with.
    pub fn render_info(&self) -> &RenderInfo {
        self.renderer.info()
    }

    /// The dots matched in the last frame, in target order.
    pub fn dots(&self) -> &[Dot] {
        match &self.tracker {
            Some(t) => t.dots(),
            None => &[],
        }
    }

    /// The measured pixels of the tracked dots: the images of the dots' centres
    /// ([`crate::vision::perspective`]: centroids corrected for the perspective bias with
    /// the vanishing line of the target plane estimated from the same frame), or the
    /// centroids when no vanishing line can be estimated.
    fn centres(&self) -> Vec<Vector2<f64>> {
        let dots = self.dots();
        match &self.layout {
            TargetLayout::Planar(layout) => corrected_centres(layout.points(), dots, 2)
                .unwrap_or_else(|| dots.iter().map(|d| d.centre).collect()),
            TargetLayout::Solid(_) => dots.iter().map(|d| d.centre).collect(),
        }
    }

    fn render_error(e: RenderError) -> SensingError {
        SensingError::Render(e.to_string())
    }

    /// Detect and label every dot of a new view; start tracking them.
    fn detect_view(&mut self, pose: &Isometry3<f64>) -> Result<Vec<Vector2<f64>>, SensingError> {
        let start = Instant::now();
        let rgb = self
            .renderer
            .render_rgb(&self.scene, pose)
            .map_err(Self::render_error)?;
        self.rgb.copy_from_slice(rgb);
        self.colour_frame = true;
        luminance(&self.rgb, &mut self.grey);
        let rendered = Instant::now();
        self.busy.render_s += (rendered - start).as_secs_f64();
        let out = self.label_view();
        self.busy.measure_s += rendered.elapsed().as_secs_f64();
        out
    }

    /// Detect and label the dots of the new view in `self.rgb` / `self.grey`.
    fn label_view(&mut self) -> Result<Vec<Vector2<f64>>, SensingError> {
        self.dots.clear();
        let colour = has_colour(&self.rgb, 2);
        match &self.layout {
            TargetLayout::Planar(_) => {
                let window = Window::full(&self.grey);
                let levels = self
                    .detector
                    .detect(&self.grey, &window, &mut self.dots)
                    .ok_or_else(|| {
                        SensingError::Unidentified(
                            "the image has too little contrast to hold dots".into(),
                        )
                    })?;
                if colour {
                    mark_colour_markers(
                        &self.rgb,
                        &self.grey,
                        &levels,
                        &mut self.dots,
                        self.settings.min_marker_excess,
                        self.settings.tracker.dots.pad_px,
                    );
                }
            }
            TargetLayout::Solid(_) => {
                let tiles = TileSettings {
                    min_marker_excess: self.settings.min_marker_excess,
                    ..TileSettings::default()
                };
                detect_by_tiles(
                    &mut self.detector,
                    &self.grey,
                    colour.then_some(&self.rgb),
                    &tiles,
                    &mut self.dots,
                );
            }
        }
        // Blobs cut by the image border (the background beyond the board's corner, a
        // dot leaving the view) cannot be measured: they are left out of the labelling.
        let cut = self.dots.iter().filter(|d| d.at_image_border).count();
        self.dots.retain(|d| !d.at_image_border);
        let order = match &self.layout {
            TargetLayout::Planar(layout) => layout
                .order(&self.dots)
                .map_err(|e| unidentified(&e, cut))?,
            TargetLayout::Solid(layout) => layout
                .order(&self.dots)
                .map_err(|e| labelling_error(e, cut))?,
        };
        let ordered: Vec<Dot> = order.iter().map(|&i| self.dots[i]).collect();
        // The labelled dots are measured once more by the tracker, in the same image: its
        // windowed thresholds (not the whole image's) weigh the pixels, so that a view
        // and the tracked frames that reach it measure a dot alike.
        let mut tracker = Tracker::new(self.settings.tracker, &ordered);
        let still = vec![Vector2::zeros(); ordered.len()];
        let prior = Prior {
            planned_motion: Some(&still),
            vanishing_line: None,
        };
        tracker.track(&self.grey, &prior).map_err(|e| e.lost)?;
        self.tracker = Some(tracker);
        Ok(self.centres())
    }
}

impl Sensor for RenderedSensor {
    fn measure(
        &mut self,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<Vec<Vector2<f64>>, SensingError> {
        self.busy.frames += 1;
        self.partial = false;
        self.colour_frame = false;
        let Some(tracker) = self.tracker.as_mut() else {
            return self.detect_view(target_from_camera);
        };
        let prior = Prior {
            planned_motion: self.planned_motion.as_deref(),
            vanishing_line: None,
        };
        let (w, h) = (self.grey.width(), self.grey.height());
        let regions = if self.whole_frames || !self.renderer.draws_regions() {
            None
        } else {
            tracker.regions(&prior, w, h)
        };
        let mut tracked = None;
        if let Some(regions) = &regions {
            let start = Instant::now();
            let grey = self
                .renderer
                .render_regions(&self.scene, target_from_camera, regions)
                .map_err(Self::render_error)?;
            if let Some(grey) = grey {
                // Tracked in the renderer's buffer: a partial frame is nobody's image.
                let rendered = Instant::now();
                self.busy.render_s += (rendered - start).as_secs_f64();
                tracked = tracker
                    .track_within(grey, &prior, Some(regions))
                    .map(|t| t.map(|_| ()))
                    .map_err(|e| e.lost)
                    .transpose();
                self.partial = tracked.is_some();
                self.busy.region_frames += u64::from(self.partial);
                self.busy.measure_s += rendered.elapsed().as_secs_f64();
            }
        }
        let tracked = match tracked {
            Some(t) => t,
            None => {
                let start = Instant::now();
                // A frame someone looks at is kept in colour when that is what the grey
                // one is the luminance of (no pixel noise): the measurement is the same.
                if self.whole_frames && !self.renderer.has_noise() {
                    let grey = self
                        .renderer
                        .render_with_colour(&self.scene, target_from_camera)
                        .map_err(Self::render_error)?;
                    self.grey.copy_from_slice(grey);
                    self.rgb.copy_from_slice(self.renderer.last_rgb());
                    self.colour_frame = true;
                } else {
                    let grey = self
                        .renderer
                        .render(&self.scene, target_from_camera)
                        .map_err(Self::render_error)?;
                    self.grey.copy_from_slice(grey);
                }
                let rendered = Instant::now();
                self.busy.render_s += (rendered - start).as_secs_f64();
                let t = tracker
                    .track(&self.grey, &prior)
                    .map(|_| ())
                    .map_err(|e| e.lost);
                self.busy.measure_s += rendered.elapsed().as_secs_f64();
                t
            }
        };
        self.planned_motion = None;
        let start = Instant::now();
        let out = tracked.map(|()| self.centres());
        self.busy.measure_s += start.elapsed().as_secs_f64();
        Ok(out?)
    }

    fn set_whole_frames(&mut self, whole: bool) {
        self.whole_frames = whole;
    }

    fn set_time(&mut self, t_s: f64) {
        if let Some(o) = &self.occluder {
            self.scene
                .set_mesh_pose(0, Isometry3::from(o.centre_at(t_s).coords));
        }
    }

    fn new_view(&mut self) {
        self.tracker = None;
        self.planned_motion = None;
    }

    fn expect_motion(&mut self, motion_px: &[Vector2<f64>]) {
        self.planned_motion = Some(motion_px.to_vec());
    }

    fn image(&self) -> Option<CameraImage<'_>> {
        match (self.partial, self.colour_frame) {
            (true, _) => None,
            (false, true) => Some(CameraImage::Rgb(&self.rgb)),
            (false, false) => Some(CameraImage::Gray(&self.grey)),
        }
    }

    fn busy(&self) -> SensorBusy {
        self.busy
    }

    fn ellipses(&self) -> Vec<super::ImageEllipse> {
        self.dots()
            .iter()
            .map(|d| {
                let e = d.moment_ellipse();
                super::ImageEllipse {
                    center: [e.centre.x, e.centre.y],
                    semi_axes: [e.semi_major, e.semi_minor],
                    angle_rad: e.angle,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensing::ProjectedSensor;

    fn scenario(path: &str) -> crate::scenario::Scenario {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
        crate::scenario::Scenario::load(&p).expect("shipped scenario")
    }

    /// Every view of the shipped planar scenarios: the labelled, measured dots lie
    /// where the analytic projection puts the points (mean < 0.05 px, max <
    /// 0.15 px), Simulation II's grazing goal view included (its dots are imaged as
    /// slivers 0.8–0.9 px thick and 20–27 px long; the renderer samples their
    /// coverage, [`crate::render::dot_image`]: with the first-order coverage of thicker
    /// dots this view was off by 0.14 px on average, 0.24 px at most). Without the
    /// perspective correction the initial views would be off by up to 0.24 px.
    #[test]
    fn views_of_the_shipped_scenarios_are_measured_at_the_projections() {
        for path in ["scenarios/sim1_planar.toml", "scenarios/sim2_planar.toml"] {
            let s = scenario(path);
            let mut sensor = crate::scenario::rendered_sensor(&s, None).expect("a renderer");
            let exact = ProjectedSensor::new(s.camera.clone(), s.points.clone(), 0.0, 0);
            let views = [
                ("initial", s.target_from_initial),
                ("goal", s.target_from_goal),
                ("auxiliary", s.target_from_auxiliary.unwrap()),
            ];
            for (name, pose) in views {
                sensor.new_view();
                let m = sensor
                    .measure(&pose)
                    .unwrap_or_else(|e| panic!("{path} {name}: {e}"));
                let truth = exact.project_exact(&pose).unwrap();
                let err: Vec<f64> = m.iter().zip(&truth).map(|(a, b)| (a - b).norm()).collect();
                let mean = err.iter().sum::<f64>() / err.len() as f64;
                let max = err.iter().copied().fold(0.0, f64::max);
                eprintln!("{path} {name}: mean {mean:.4} px, max {max:.4} px");
                assert!(
                    mean < 0.05 && max < 0.15,
                    "{path} {name}: errors {err:.4?} px"
                );
            }
        }
    }

    /// A new view after tracking starts again from detection: a pose far from the last
    /// one is measured correctly, and tracking then carries on from it.
    #[test]
    fn a_new_view_is_detected_afresh_and_then_tracked() {
        let s = scenario("scenarios/sim1_planar.toml");
        let mut sensor = crate::scenario::rendered_sensor(&s, None).expect("a renderer");
        let exact = ProjectedSensor::new(s.camera.clone(), s.points.clone(), 0.0, 0);
        sensor.measure(&s.target_from_initial).unwrap();
        sensor.new_view();
        let goal = sensor.measure(&s.target_from_goal).unwrap();
        let truth = exact.project_exact(&s.target_from_goal).unwrap();
        for (a, b) in goal.iter().zip(&truth) {
            assert!((a - b).norm() < 0.05, "{a} vs {b}");
        }
        // A small step: tracked (no new view), still at the projections.
        let step = s.target_from_goal * Isometry3::translation(0.002, -0.001, 0.003);
        let tracked = sensor.measure(&step).unwrap();
        let truth = exact.project_exact(&step).unwrap();
        for (a, b) in tracked.iter().zip(&truth) {
            assert!((a - b).norm() < 0.05, "{a} vs {b}");
        }
        // Without pixel noise the frame is kept in colour, its luminance the grey image
        // the dots were measured in.
        match sensor.image() {
            Some(CameraImage::Rgb(rgb)) => {
                let mut grey = GrayImage::new(rgb.width(), rgb.height());
                luminance(rgb, &mut grey);
                assert_eq!(grey, sensor.grey, "the colour frame is the measured one");
                assert!(has_colour(rgb, 2), "the marker is in colour");
            }
            other => panic!(
                "expected a colour frame, got {:?}",
                other.map(|i| i.dimensions())
            ),
        }
    }
}

#[cfg(test)]
mod solid_tests {
    use super::*;
    use crate::sensing::ProjectedSensor;

    fn cube_scenario() -> crate::scenario::Scenario {
        let p =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/sim_nonplanar.toml");
        crate::scenario::Scenario::load(&p).expect("shipped scenario")
    }

    /// The two views of `sim_nonplanar` rendered: the dots on the cube's three faces
    /// (shaded differently) are all found, labelled by the layout and measured near the
    /// analytic projections of the points (centroids, without the perspective correction
    /// of planar boards): mean 0.011 and 0.018 px, max 0.028 px on llvmpipe.
    #[test]
    fn a_solid_targets_views_are_labelled_and_measured() {
        let s = cube_scenario();
        let mut sensor = crate::scenario::rendered_sensor(&s, None).expect("a renderer");
        let exact = ProjectedSensor::new(s.camera.clone(), s.points.clone(), 0.0, 0);
        for (name, pose) in [
            ("initial", s.target_from_initial),
            ("goal", s.target_from_goal),
        ] {
            sensor.new_view();
            let m = sensor
                .measure(&pose)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let truth = exact.project_exact(&pose).unwrap();
            let err: Vec<f64> = m.iter().zip(&truth).map(|(a, b)| (a - b).norm()).collect();
            let mean = err.iter().sum::<f64>() / err.len() as f64;
            let max = err.iter().copied().fold(0.0, f64::max);
            eprintln!("{name}: mean {mean:.4} px, max {max:.4} px");
            assert!(mean < 0.05 && max < 0.1, "{name}: errors {err:.4?} px");
        }
    }

    /// A view from which the cube hides a face: the points on it are reported as
    /// occluded (by index), not matched to other dots.
    #[test]
    fn points_hidden_by_the_solid_are_reported_occluded() {
        let s = cube_scenario();
        let mut sensor = crate::scenario::rendered_sensor(&s, None).expect("a renderer");
        // Seen from +x, +z and a little −y: the +y face (points 4–7) is turned away.
        let eye = nalgebra::Vector3::new(0.5, -0.05, 0.45);
        let z = (-eye).normalize();
        let x = nalgebra::Vector3::x().cross(&z).normalize();
        let y = z.cross(&x);
        let r = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
        let pose = Isometry3::from_parts(
            nalgebra::Translation3::from(eye),
            nalgebra::UnitQuaternion::from_rotation_matrix(&r),
        );
        sensor.new_view();
        match sensor.measure(&pose) {
            Err(SensingError::Lost(FeatureLost {
                feature,
                reason: LossReason::Occluded,
            })) => assert!((4..8).contains(&feature), "point {feature}"),
            other => panic!("{other:?}"),
        }
    }
}
