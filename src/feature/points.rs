//! The front-end of point targets (thesis §4.3): the off-line stage ("Off-Line Steps"
//! 1–5: the views, the two-view geometry and the planned image trajectories), and each
//! frame the target's points measured by the sensor and normalized with the
//! controller's camera model.
//!
//! A planar target (`kind = "planar"`) is reconstructed from the goal, auxiliary and
//! initial views: pixel homography → Euclidean homography → decomposition →
//! disambiguation by the auxiliary view (§3.3.1–§3.3.3). A non-planar one
//! (`kind = "points"`) from the goal and initial views alone: the homographies of two
//! virtual planes through triples of its points (§3.3.1.1), each decomposed, the
//! solution whose rotation both planes share (§3.3.3), and every point's depth
//! triangulated; its path is planned with the first virtual plane and each point
//! follows it at its own depth ([`ImagePlan::with_scaled_depths`]).

use nalgebra::{Isometry3, Point3, Vector2, Vector3};

use super::plan_files;
use super::reference::PathScale;
use super::{Ending, FeatureFrontEnd, Frame, OfflineTiming, Prepared, Reference, View};
use crate::geometry::{rotation_angle, Camera};
use crate::observe::{CameraImage, ImageEllipse};
use crate::outcome::{
    stream_seed, DepthSummary, LostFeature, PlanSummary, ReconstructionSummary, Status,
    VirtualPlanesSummary,
};
use crate::planning::{
    choose_plan_at_depths, HelixVariant, ImagePlan, PlanChoice, PlanningError, ReferencePath,
};
use crate::render::{BackendChoice, RenderInfo};
use crate::scenario::{Scenario, TargetKind};
use crate::sensing::{
    FeatureLost, ProjectedSensor, RenderedSensor, SensingError, SensingKind, Sensor, SensorBusy,
};
use crate::twoview::{
    self, Decomposition, GeneralReconstruction, MotionKind, PlanarOptions, PlanarReconstruction,
    TwoViewError,
};

/// Pixel coordinates of the target points in the views (same order).
#[derive(Debug, Clone, PartialEq)]
pub struct Views {
    pub initial: Vec<Vector2<f64>>,
    pub goal: Vec<Vector2<f64>>,
    /// Empty for a non-planar target (not taken).
    pub auxiliary: Vec<Vector2<f64>>,
}

/// The two-view geometry of a point target.
#[derive(Debug, Clone)]
pub enum PointGeometry {
    /// A planar target, disambiguated by the auxiliary view (§3.3.3).
    Planar(PlanarReconstruction),
    /// A non-planar target: two virtual planes (§3.3.1.1, §3.3.3).
    General(GeneralReconstruction),
}

impl PointGeometry {
    /// The chosen `{R_i^f, ts_i^f, n_i}` (of the first virtual plane for a non-planar
    /// target).
    pub fn solution(&self) -> &Decomposition {
        match self {
            PointGeometry::Planar(r) => &r.solution,
            PointGeometry::General(r) => &r.solution,
        }
    }

    /// `ζ_j = Z_i^j / d_i` of every point.
    pub fn scaled_depths_initial(&self) -> &[f64] {
        match self {
            PointGeometry::Planar(r) => &r.scaled_depths_initial,
            PointGeometry::General(r) => &r.scaled_depths_initial,
        }
    }

    pub fn motion(&self) -> MotionKind {
        match self {
            PointGeometry::Planar(r) => r.motion,
            PointGeometry::General(r) => r.motion,
        }
    }

    /// The scaled depths the plan needs: `None` for points on the plane of `n_i`.
    fn plan_depths(&self) -> Option<&[f64]> {
        match self {
            PointGeometry::Planar(_) => None,
            PointGeometry::General(r) => Some(&r.scaled_depths_initial),
        }
    }

    /// The reference triple of the plane of `n_i` (a non-planar target's first virtual
    /// plane).
    pub fn plane_triple(&self) -> Option<[usize; 3]> {
        match self {
            PointGeometry::Planar(_) => None,
            PointGeometry::General(r) => Some(r.reference[0]),
        }
    }
}

/// What the off-line stage produced.
#[derive(Debug, Clone)]
pub struct OfflineTask {
    pub views: Views,
    /// Undistorted normalized points of the initial view.
    pub initial_normalized: Vec<Vector2<f64>>,
    /// Undistorted normalized points of the goal view: `x_f`.
    pub goal_normalized: Vec<Vector2<f64>>,
    pub reconstruction: PointGeometry,
    /// The chosen plan, `None` when planning is disabled.
    pub plan: Option<PlanChoice>,
    /// Wall time (s) of the reconstruction and of the planning.
    pub reconstruction_s: f64,
    pub planning_s: f64,
    /// On the robot: the joint-space check of each variant tried (`feature::arm_plan`).
    pub joint_check: Vec<crate::robot::JointCheck>,
}

/// Why the off-line stage failed.
#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    #[error("{view} view: {error}")]
    Sensing {
        view: &'static str,
        error: SensingError,
    },
    #[error("{view} view: point {feature}: {reason}")]
    Undistort {
        view: &'static str,
        feature: usize,
        reason: String,
    },
    #[error("two-view reconstruction: {0}")]
    Reconstruction(#[from] TwoViewError),
    #[error("planning: {0}")]
    Planning(#[from] PlanningError),
}

impl OfflineError {
    /// The status a run ends with when its off-line stage fails so.
    pub fn status(&self) -> Status {
        match self {
            OfflineError::Sensing { error, .. } => sensing_status(error),
            OfflineError::Undistort { .. } => Status::FeaturesLost,
            OfflineError::Reconstruction(_) => Status::ReconstructionFailed,
            OfflineError::Planning(_) => Status::PlanningFailed,
        }
    }
}

/// The status of a sensing error: a lost feature is `features_lost`; an image that
/// could not be made, or whose features could not be labelled, is `sensing_failed`.
pub fn sensing_status(error: &SensingError) -> Status {
    match error {
        SensingError::Lost(_) => Status::FeaturesLost,
        SensingError::Render(_) | SensingError::Unidentified(_) => Status::SensingFailed,
    }
}

/// Undistorted normalized coordinates of pixel points.
pub fn normalize_points(
    camera: &Camera,
    px: &[Vector2<f64>],
    view: &'static str,
) -> Result<Vec<Vector2<f64>>, OfflineError> {
    px.iter()
        .enumerate()
        .map(|(j, p)| {
            camera
                .pixel_to_normalized(*p)
                .map_err(|e| OfflineError::Undistort {
                    view,
                    feature: j,
                    reason: e.to_string(),
                })
        })
        .collect()
}

/// The sensor of the off-line views (goal, auxiliary, initial), with the off-line noise
/// and its own random stream; `servocell plan` and `servocell run` see the same views.
pub fn acquisition_sensor(scenario: &Scenario) -> ProjectedSensor {
    let sensing = scenario.sensing();
    let sigma = sensing
        .offline_pixel_noise_px
        .unwrap_or(sensing.pixel_noise_px);
    ProjectedSensor::new(
        scenario.camera.clone(),
        scenario.points.clone(),
        sigma,
        stream_seed(scenario.file.seed, 0),
    )
    .with_solid(scenario.solid())
}

fn acquire(
    sensor: &mut dyn Sensor,
    pose: &Isometry3<f64>,
    view: &'static str,
) -> Result<Vec<Vector2<f64>>, OfflineError> {
    sensor.new_view();
    sensor
        .measure(pose)
        .map_err(|error| OfflineError::Sensing { view, error })
}

/// The off-line steps after acquisition: reconstruction and planning from the three
/// views, with the controller's camera model (`camera.controller_intrinsics`).
pub fn prepare_views(
    scenario: &Scenario,
    views: Views,
    plan: bool,
) -> Result<OfflineTask, OfflineError> {
    let Views {
        initial,
        goal,
        auxiliary,
    } = views;
    let camera = &scenario.controller_camera;
    let initial_normalized = normalize_points(camera, &initial, "initial")?;
    let goal_normalized = normalize_points(camera, &goal, "goal")?;
    // The reconstruction works on undistorted points: map them back to ideal pixels.
    let k = &camera.intrinsics;
    let ideal = |m: &[Vector2<f64>]| -> Vec<Vector2<f64>> {
        m.iter().map(|p| k.normalized_to_pixel(*p)).collect()
    };
    let started = std::time::Instant::now();
    let reconstruction = if scenario.file.target.kind == TargetKind::Points {
        PointGeometry::General(twoview::reconstruct_general(
            k,
            &ideal(&initial_normalized),
            &ideal(&goal_normalized),
        )?)
    } else {
        let aux_normalized = normalize_points(camera, &auxiliary, "auxiliary")?;
        let options = PlanarOptions {
            accept_ambiguous_pure_rotation_normal: true,
            ..Default::default()
        };
        PointGeometry::Planar(twoview::reconstruct_planar_with(
            k,
            &ideal(&initial_normalized),
            &ideal(&goal_normalized),
            &ideal(&aux_normalized),
            &options,
        )?)
    };
    let reconstruction_s = started.elapsed().as_secs_f64();
    let started = std::time::Instant::now();
    let plan = if plan {
        let spec = scenario.planner();
        let sol = reconstruction.solution();
        Some(choose_plan_at_depths(
            &sol.rotation_initial_from_goal(),
            &sol.ts_initial_from_goal(),
            &sol.normal_initial,
            &initial_normalized,
            reconstruction.plan_depths(),
            scenario.plan_time()?,
            camera,
            spec.fov_margin_px,
            spec.variant,
        )?)
    } else {
        None
    };
    Ok(OfflineTask {
        views: Views {
            initial,
            goal,
            auxiliary,
        },
        initial_normalized,
        goal_normalized,
        reconstruction,
        plan,
        reconstruction_s,
        planning_s: started.elapsed().as_secs_f64(),
        joint_check: Vec::new(),
    })
}

/// The sensors of a planar target: one rendered camera for the off-line views and the
/// loop, or two projected ones whose noise is drawn from streams of their own.
enum Sensors {
    Projected {
        acquisition: Box<ProjectedSensor>,
        frames: Box<ProjectedSensor>,
    },
    /// Set up by [`FeatureFrontEnd::set_up`].
    Rendered {
        backend: Option<BackendChoice>,
        sensor: Option<Box<RenderedSensor>>,
    },
}

/// The planar point-target front-end.
pub struct PointsFrontEnd<'a> {
    scenario: &'a Scenario,
    sensors: Sensors,
    goal: Option<Vec<Vector2<f64>>>,
    auxiliary: Option<Vec<Vector2<f64>>>,
    initial: Option<Vec<Vector2<f64>>>,
    task: Option<OfflineTask>,
}

impl PointsFrontEnd<'_> {
    /// Ground truth of the plane the reconstruction's `n_i` and `d_i` refer to: the
    /// target's plane, or a non-planar target's first virtual plane once chosen.
    fn true_plane(&self) -> (Vector3<f64>, f64) {
        true_plane_of(self.scenario, self.task.as_ref().map(|t| &t.reconstruction))
    }
}

/// Ground truth of the plane `geometry`'s `n_i` and `d_i` refer to (see
/// [`PointsFrontEnd::true_plane`]).
fn true_plane_of(scenario: &Scenario, geometry: Option<&PointGeometry>) -> (Vector3<f64>, f64) {
    match geometry.and_then(PointGeometry::plane_triple) {
        Some(triple) => scenario.true_initial_plane_through(triple),
        None => scenario.true_initial_plane(),
    }
}

impl<'a> PointsFrontEnd<'a> {
    /// The front-end of a planar scenario (`backend` overrides the scenario's for
    /// rendered sensing).
    pub fn new(scenario: &'a Scenario, backend: Option<BackendChoice>) -> Self {
        let sensors = match scenario.sensing().kind {
            SensingKind::Rendered => Sensors::Rendered {
                backend,
                sensor: None,
            },
            SensingKind::Projected => Sensors::Projected {
                acquisition: Box::new(acquisition_sensor(scenario)),
                frames: Box::new(
                    ProjectedSensor::new(
                        scenario.camera.clone(),
                        scenario.points.clone(),
                        scenario.sensing().pixel_noise_px,
                        stream_seed(scenario.file.seed, 1),
                    )
                    .with_occluder(scenario.file.occluder)
                    .with_solid(scenario.solid()),
                ),
            },
        };
        Self {
            scenario,
            sensors,
            goal: None,
            auxiliary: None,
            initial: None,
            task: None,
        }
    }

    fn acquisition(&mut self) -> Option<&mut dyn Sensor> {
        match &mut self.sensors {
            Sensors::Projected { acquisition, .. } => Some(acquisition.as_mut()),
            Sensors::Rendered { sensor, .. } => sensor.as_deref_mut().map(|s| s as &mut dyn Sensor),
        }
    }

    fn frames(&self) -> Option<&dyn Sensor> {
        match &self.sensors {
            Sensors::Projected { frames, .. } => Some(frames.as_ref()),
            Sensors::Rendered { sensor, .. } => sensor.as_deref().map(|s| s as &dyn Sensor),
        }
    }

    fn frames_mut(&mut self) -> Option<&mut dyn Sensor> {
        match &mut self.sensors {
            Sensors::Projected { frames, .. } => Some(frames.as_mut()),
            Sensors::Rendered { sensor, .. } => sensor.as_deref_mut().map(|s| s as &mut dyn Sensor),
        }
    }
}

fn not_set_up() -> Ending {
    Ending::new(
        Status::SensingFailed,
        "rendered sensing: the camera was not set up",
    )
}

impl FeatureFrontEnd for PointsFrontEnd<'_> {
    fn set_up(&mut self) -> Result<(), Ending> {
        let scenario = self.scenario;
        if let Sensors::Rendered { backend, sensor } = &mut self.sensors {
            let s = crate::scenario::rendered_sensor(scenario, *backend).map_err(|e| {
                Ending::new(Status::SensingFailed, format!("rendered sensing: {e}"))
            })?;
            *sensor = Some(Box::new(s));
        }
        Ok(())
    }

    fn views(&self) -> &'static [View] {
        if self.scenario.file.target.kind == TargetKind::Points {
            &[View::Goal, View::Initial]
        } else {
            &[View::Goal, View::Auxiliary, View::Initial]
        }
    }

    fn acquire(&mut self, view: View, target_from_camera: &Isometry3<f64>) -> Result<(), Ending> {
        let sensor = self.acquisition().ok_or_else(not_set_up)?;
        let px = acquire(sensor, target_from_camera, view.name())
            .map_err(|e| Ending::new(e.status(), e.to_string()))?;
        match view {
            View::Goal => self.goal = Some(px),
            View::Auxiliary => self.auxiliary = Some(px),
            View::Initial => self.initial = Some(px),
        }
        Ok(())
    }

    fn prepare(&mut self, planning: bool) -> Result<Prepared, Ending> {
        let needs_auxiliary = self.views().contains(&View::Auxiliary);
        let auxiliary = self.auxiliary.take().or((!needs_auxiliary).then(Vec::new));
        let (Some(initial), Some(goal), Some(auxiliary)) =
            (self.initial.take(), self.goal.take(), auxiliary)
        else {
            return Err(Ending::new(
                Status::SensingFailed,
                "the off-line stage needs the goal, auxiliary and initial views",
            ));
        };
        let views = Views {
            initial,
            goal,
            auxiliary,
        };
        let mut task = prepare_views(self.scenario, views, planning)
            .map_err(|e| Ending::new(e.status(), e.to_string()))?;
        if let Err(ending) = super::arm_plan::check_on_the_arm(self.scenario, &mut task) {
            self.task = Some(task);
            return Err(ending);
        }
        let sc = self.scenario;
        let (_, d_i) = true_plane_of(sc, Some(&task.reconstruction));
        let scale = PathScale {
            target_from_initial: sc.target_from_initial,
            d_i,
        };
        let camera = sc.controller_camera.clone();
        let reference = match &task.plan {
            Some(choice) => {
                let planned = Reference::planned(
                    choice.plan.clone(),
                    task.goal_normalized.clone(),
                    camera,
                    scale,
                );
                match &task.reconstruction {
                    // The virtual-plane plan ends at the initial points moved by the
                    // estimated motion with their triangulated depths: from measured
                    // points (rendered, noisy) a few hundredths of a pixel off the
                    // measured goal, an image no pose gives, where the loop would settle
                    // on a least-squares residual. The offsets end it on the measured
                    // goal (and start it on the measured initial points).
                    PointGeometry::General(_) => {
                        let plan = &choice.plan;
                        let start = plan.features(0.0);
                        let end = plan.features(plan.duration());
                        let offsets = [
                            task.initial_normalized
                                .iter()
                                .zip(&start)
                                .map(|(a, b)| a - b)
                                .collect(),
                            task.goal_normalized
                                .iter()
                                .zip(&end)
                                .map(|(a, b)| a - b)
                                .collect(),
                        ];
                        planned.with_offsets(offsets)
                    }
                    PointGeometry::Planar(_) => planned,
                }
            }
            None => Reference::goal(task.goal_normalized.clone(), camera, scale),
        };
        let prepared = Prepared {
            reference,
            initial: task.initial_normalized.clone(),
            scaled_depths: task.reconstruction.scaled_depths_initial().to_vec(),
            timing: OfflineTiming {
                reconstruction_s: task.reconstruction_s,
                planning_s: task.planning_s,
            },
        };
        self.task = Some(task);
        Ok(prepared)
    }

    fn depth_noise_model(&self) -> (f64, f64) {
        let k = &self.scenario.controller_camera.intrinsics;
        (0.5 * (k.fx + k.fy), self.scenario.sensing().pixel_noise_px)
    }

    fn feature_points(&self) -> &[Point3<f64>] {
        &self.scenario.points
    }

    fn start_loop(&mut self, whole_frames: bool) {
        if let Some(sensor) = self.frames_mut() {
            sensor.new_view();
            sensor.set_whole_frames(whole_frames);
        }
    }

    fn measure(
        &mut self,
        target_from_camera: &Isometry3<f64>,
        t_s: f64,
        frame: u64,
    ) -> Result<Frame, Ending> {
        let sensor = self.frames_mut().ok_or_else(not_set_up)?;
        sensor.set_time(t_s);
        let px = match sensor.measure(target_from_camera) {
            Ok(px) => px,
            Err(SensingError::Lost(lost)) => return Err(lost_point(lost, frame, t_s)),
            Err(e) => {
                return Err(Ending::new(
                    sensing_status(&e),
                    format!("frame {frame} (t = {t_s:.3} s): {e}"),
                ))
            }
        };
        let x = normalize_points(&self.scenario.controller_camera, &px, "current")
            .map_err(|e| Ending::new(Status::FeaturesLost, format!("frame {frame}: {e}")))?;
        Ok(Frame { px, x })
    }

    fn expect_motion(&mut self, motion_px: &[Vector2<f64>]) {
        if let Some(sensor) = self.frames_mut() {
            sensor.expect_motion(motion_px);
        }
    }

    fn wants_motion(&self) -> bool {
        true
    }

    fn image(&self) -> Option<CameraImage<'_>> {
        self.frames().and_then(|s| s.image())
    }

    fn ellipses(&self) -> Vec<ImageEllipse> {
        self.frames().map(|s| s.ellipses()).unwrap_or_default()
    }

    fn busy(&self) -> SensorBusy {
        self.frames().map(|s| s.busy()).unwrap_or_default()
    }

    fn render_info(&self) -> Option<RenderInfo> {
        match &self.sensors {
            Sensors::Rendered {
                sensor: Some(s), ..
            } => Some(s.render_info().clone()),
            _ => None,
        }
    }

    fn view_pixels(&self) -> Option<[&[Vector2<f64>]; 2]> {
        self.task
            .as_ref()
            .map(|t| [t.views.initial.as_slice(), t.views.goal.as_slice()])
    }

    fn write_plan(&self, reference: &Reference, dir: &std::path::Path) -> std::io::Result<String> {
        let (Some(task), Some(choice)) = (
            self.task.as_ref(),
            self.task.as_ref().and_then(|t| t.plan.as_ref()),
        ) else {
            return Err(std::io::Error::other("the off-line stage made no plan"));
        };
        #[derive(serde::Serialize)]
        struct FovFile<'a> {
            chosen: &'a str,
            requested: String,
            reason: &'a str,
            variants: &'a [crate::planning::FovReport],
        }
        let chosen = choice.chosen();
        plan_files::write_common(
            dir,
            reference,
            &FovFile {
                chosen: chosen.variant.name(),
                requested: self.scenario.planner().variant.to_string(),
                reason: &choice.reason,
                variants: &choice.reports,
            },
        )?;
        std::fs::create_dir_all(dir.join("variants"))?;
        let sol = task.reconstruction.solution();
        for v in HelixVariant::ALL {
            let path = ReferencePath::new(
                &sol.rotation_initial_from_goal(),
                &sol.ts_initial_from_goal(),
                &sol.normal_initial,
                v,
            );
            let mut plan = ImagePlan::new(path, choice.plan.time_law, &task.initial_normalized);
            if let Some(z) = task.reconstruction.plan_depths() {
                plan = plan.with_scaled_depths(z);
            }
            let variant = Reference::planned(
                plan,
                task.goal_normalized.clone(),
                reference.camera().clone(),
                PathScale {
                    target_from_initial: self.scenario.target_from_initial,
                    d_i: self.true_plane().1,
                },
            );
            plan_files::write_image_trajectories(
                &dir.join("variants").join(format!("{}.csv", v.name())),
                &variant,
            )?;
        }
        Ok(format!(
            "variant {} (min margin {:.1} px, {}): {}",
            chosen.variant.name(),
            chosen.min_margin_px,
            if chosen.feasible {
                "feasible"
            } else {
                "INFEASIBLE"
            },
            choice.reason
        ))
    }

    fn plan_summary(&self, planning: bool) -> PlanSummary {
        let requested = self.scenario.planner().variant.to_string();
        match self.task.as_ref().and_then(|o| o.plan.as_ref()) {
            Some(choice) => {
                let chosen = choice.chosen();
                PlanSummary {
                    enabled: true,
                    variant: chosen.variant.name().to_owned(),
                    requested,
                    min_margin_px: Some(chosen.min_margin_px),
                    feasible: Some(chosen.feasible),
                    duration_s: Some(choice.plan.duration()),
                    reason: choice.reason.clone(),
                    helix: Some(chosen.helix),
                    variants: choice.reports.clone(),
                    joint_check: self
                        .task
                        .as_ref()
                        .map(|t| t.joint_check.clone())
                        .unwrap_or_default(),
                    collision_excluded: super::arm_plan::excluded_pairs(self.scenario),
                }
            }
            None => PlanSummary {
                enabled: false,
                variant: "none".to_owned(),
                requested,
                min_margin_px: None,
                feasible: None,
                duration_s: None,
                reason: if planning {
                    "the off-line stage failed before planning".to_owned()
                } else {
                    "planning disabled: x_d = x_f, ẋ_d = 0".to_owned()
                },
                helix: None,
                variants: Vec::new(),
                joint_check: Vec::new(),
                collision_excluded: Vec::new(),
            },
        }
    }

    fn reconstruction_summary(&self) -> Option<ReconstructionSummary> {
        let o = self.task.as_ref()?;
        let sc = self.scenario;
        let initial_from_goal = sc.target_from_initial.inverse() * sc.target_from_goal;
        let r_true = initial_from_goal.rotation.to_rotation_matrix().into_inner();
        let (n_true, d_i) = self.true_plane();
        let ts_true = initial_from_goal.translation.vector / d_i;
        let sol = o.reconstruction.solution();
        let r_est = sol.rotation_initial_from_goal();
        let ts_est = sol.ts_initial_from_goal();
        let mut summary = ReconstructionSummary {
            motion: match o.reconstruction.motion() {
                MotionKind::General => "general",
                MotionKind::PureRotation => "pure_rotation",
                MotionKind::PureTranslation => "pure_translation",
            }
            .to_owned(),
            rotation_error_deg: rotation_angle(&(r_true.transpose() * r_est)).to_degrees(),
            normal_error_deg: sol.normal_initial.angle(&n_true).to_degrees(),
            scaled_translation_rel_error: if ts_true.norm() > 0.0 {
                (ts_est - ts_true).norm() / ts_true.norm()
            } else {
                ts_est.norm()
            },
            disambiguation_margin_deg: None,
            normal_consistency_deg: None,
            candidates: 0,
            transfer_rms_px: 0.0,
            normal_ambiguous: false,
            virtual_planes: None,
        };
        match &o.reconstruction {
            PointGeometry::Planar(rec) => {
                summary.disambiguation_margin_deg = rec.normal_margin_rad.map(f64::to_degrees);
                summary.normal_consistency_deg = rec.normal_angle_error_rad.map(f64::to_degrees);
                summary.candidates = rec.candidates;
                summary.transfer_rms_px = rec.transfer_rms_px;
                summary.normal_ambiguous = rec.normal_ambiguous;
            }
            PointGeometry::General(rec) => {
                summary.candidates = 1 + rec.runner_up_disagreement_rad.is_some() as usize;
                summary.disambiguation_margin_deg = rec
                    .runner_up_disagreement_rad
                    .map(|r| (r - rec.rotation_disagreement_rad).to_degrees());
                let initial_from_target = sc.target_from_initial.inverse();
                let depth_error = sc
                    .points
                    .iter()
                    .zip(&rec.scaled_depths_initial)
                    .map(|(p, z)| {
                        let truth = (initial_from_target * p).z / d_i;
                        100.0 * ((z - truth) / truth).abs()
                    })
                    .fold(0.0, f64::max);
                summary.virtual_planes = Some(VirtualPlanesSummary {
                    planes: rec.conditioning,
                    rotation_disagreement_deg: rec.rotation_disagreement_rad.to_degrees(),
                    runner_up_disagreement_deg: rec.runner_up_disagreement_rad.map(f64::to_degrees),
                    scaled_depth_error_max_percent: depth_error,
                });
            }
        }
        Some(summary)
    }

    fn depth_summary(&self, estimates: Option<&[f64]>) -> DepthSummary {
        let sc = self.scenario;
        let (_, true_scale) = self.true_plane();
        let points: Vec<Vector3<f64>> = sc.points.iter().map(|p| p.coords).collect();
        let target_size_true_m = max_pairwise(&points);
        let mut summary = DepthSummary {
            adaptive: sc.depth().adaptive,
            scale_estimate: f64::NAN,
            true_scale,
            scale_error_percent: f64::NAN,
            target_size_estimate_m: f64::NAN,
            target_size_true_m,
            final_depth_error_max_m: f64::NAN,
            observable: false,
            model_error: f64::NAN,
            correction_withheld_s: 0.0,
            estimates_withheld: None,
        };
        let Some(o) = &self.task else {
            return summary;
        };
        let rec = &o.reconstruction;
        let sol = rec.solution();
        let zeta_i = rec.scaled_depths_initial();
        // ζ_f = Z_f / d_i of each point, from the scaled motion (3.16):
        // `ζ_f m̃_f = ζ_i R_i^f m̃_i + ts_i^f`; on a plane `ζ_f = ζ_i (H m̃_i)_3`. At the
        // goal `Ẑ_j / ζ_f^j` estimates d_i.
        let zeta_f: Vec<f64> = match rec {
            PointGeometry::Planar(p) => o
                .initial_normalized
                .iter()
                .zip(zeta_i)
                .map(|(m, zeta)| zeta * (p.homography * crate::geometry::homogeneous(*m)).z)
                .collect(),
            PointGeometry::General(_) => o
                .initial_normalized
                .iter()
                .zip(zeta_i)
                .map(|(m, zeta)| {
                    (sol.rotation_goal_from_initial * crate::geometry::homogeneous(*m) * *zeta
                        + sol.ts_goal_from_initial)
                        .z
                })
                .collect(),
        };
        let ratios: Vec<f64> = zeta_f
            .iter()
            .zip(estimates.unwrap_or_default())
            .map(|(zf, z)| z / zf)
            .collect();
        let scale_estimate = ratios.iter().sum::<f64>() / ratios.len().max(1) as f64;
        let scaled_points: Vec<_> = o
            .initial_normalized
            .iter()
            .zip(zeta_i)
            .map(|(m, zeta)| crate::geometry::homogeneous(*m) * *zeta)
            .collect();
        summary.scale_estimate = scale_estimate;
        summary.scale_error_percent = 100.0 * (scale_estimate - true_scale) / true_scale;
        summary.target_size_estimate_m = max_pairwise(&scaled_points) * scale_estimate;
        summary.observable = sol.ts_initial_from_goal().norm() > 1e-6;
        summary
    }
}

/// The ending of a run whose point `lost.feature` could not be measured.
fn lost_point(lost: FeatureLost, frame: u64, t: f64) -> Ending {
    Ending {
        status: Status::FeaturesLost,
        detail: format!(
            "point {} {} at frame {frame} (t = {t:.3} s)",
            lost.feature,
            lost.reason.describe()
        ),
        lost: Some(LostFeature {
            feature: format!("point {}", lost.feature),
            index: lost.feature,
            frame,
            time_s: t,
            reason: lost.reason,
        }),
    }
}

/// The largest distance between two of the points.
pub fn max_pairwise(p: &[Vector3<f64>]) -> f64 {
    let mut best: f64 = 0.0;
    for a in 0..p.len() {
        for b in a + 1..p.len() {
            best = best.max((p[a] - p[b]).norm());
        }
    }
    best
}
