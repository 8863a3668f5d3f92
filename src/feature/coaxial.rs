//! The front-end of solids of revolution (thesis §5.1.3, §6.1.2): off-line, the goal and
//! initial views are measured, `K` is self-calibrated, the quadrangle plane
//! reconstructed and the coaxial helix planned; each frame the rims and the reference
//! point are measured, the quadrangle is rebuilt with `ω̂` and normalized with `K̂`
//! (5.8), and the loop's IBVS law (5.11) drives the camera along the planned quadrangle
//! trajectories.

use std::time::Instant;

use nalgebra::{Isometry3, Point3, Vector2};

use super::plan_files;
use super::reference::PathScale;
use super::{Ending, FeatureFrontEnd, Frame, OfflineTiming, Prepared, Reference, View};
use crate::coaxial::calibration::{calibrate, relative_errors, RANK_TOL};
use crate::coaxial::imaged::{axis_candidates, imaged_target_with_iac, ImagedTarget};
use crate::coaxial::reconstruction::{
    back_projected_plane_normal, reconstruct, CoaxialError, CoaxialReconstruction,
};
use crate::coaxial::refine::{
    reconstruction_from_views, refined_reconstruction, Observations, PrincipalPointPrior, ViewData,
};
use crate::coaxial::rendered::{CoaxialRendering, RenderedCoaxialSensor};
use crate::coaxial::sensor::{
    CoaxialLost, CoaxialMeasurement, CoaxialSensing, CoaxialSensor, RimPoints,
};
use crate::coaxial::target::CoaxialTarget;
use crate::geometry::{rotation_angle, Camera, Intrinsics};
use crate::observe::{CameraImage, ImageEllipse};
use crate::outcome::{
    stream_seed, CoaxialSummary, DepthSummary, PlanSummary, ReconstructionSummary, Status,
};
use crate::planning::coaxial_helix::{
    singular_planes, AxisLine, CoaxialPath, HelixAxisChoice, SingularPlanes,
};
use crate::planning::{planned_margin, ImagePlan};
use crate::render::{BackendChoice, RenderInfo};
use crate::scenario::Scenario;
use crate::sensing::{SensingKind, SensorBusy};
use crate::twoview::PlanarOptions;

/// Time samples of the planned quadrangle's field-of-view prediction.
const MARGIN_SAMPLES: usize = 401;

/// What the front-end reads from a coaxial scenario.
#[derive(Debug, Clone)]
struct Settings {
    /// The true camera (its intrinsics are only used to project, never by the method).
    camera: Camera,
    target: CoaxialTarget,
    points_per_rim: usize,
    /// σ (px) of the noise of the off-line views and of the on-line frames.
    offline_noise_px: f64,
    online_noise_px: f64,
    seed: u64,
    /// `planner.duration_s`: a law, or the shortest within the speed limits.
    plan_time: Result<crate::planning::PlanTime, crate::planning::PlanningError>,
    axis: HelixAxisChoice,
    fov_margin_px: f64,
    /// `self_calibration.principal_point_prior_px`: the refinement's prior on the
    /// principal point (none: all five parameters from the views alone, as the thesis).
    principal_point_prior: Option<PrincipalPointPrior>,
}

impl Settings {
    fn of(sc: &Scenario, target: CoaxialTarget) -> Self {
        let sensing = sc.sensing();
        let planner = sc.planner();
        Self {
            camera: sc.camera.clone(),
            target,
            points_per_rim: sc.file.target.points_per_rim.unwrap_or(100),
            offline_noise_px: sensing
                .offline_pixel_noise_px
                .unwrap_or(sensing.pixel_noise_px),
            online_noise_px: sensing.pixel_noise_px,
            seed: sc.file.seed,
            plan_time: sc.plan_time(),
            axis: planner.helix_axis,
            fov_margin_px: planner.fov_margin_px,
            principal_point_prior: sc.file.self_calibration.as_ref().and_then(|c| {
                c.principal_point_prior_px.map(|sigma| {
                    PrincipalPointPrior::image_centre(sc.camera.width, sc.camera.height, sigma)
                })
            }),
        }
    }

    /// A projected sensor with pixel noise `noise_px` from the random stream `stream`
    /// of the seed (0: the off-line views, 1: the loop's frames).
    fn projected(&self, noise_px: f64, stream: u64) -> CoaxialSensor {
        CoaxialSensor::new(
            self.camera.clone(),
            self.target,
            self.points_per_rim,
            noise_px,
            stream_seed(self.seed, stream),
        )
    }
}

/// The sensors of a coaxial target: one rendered camera for the views and the loop, or
/// two projected ones with noise streams of their own (the projected loop sensor is
/// timed here: it does not time itself).
enum Sensors {
    Projected {
        acquisition: Box<CoaxialSensor>,
        frames: Box<CoaxialSensor>,
        busy: SensorBusy,
    },
    Rendered {
        rendering: Box<CoaxialRendering>,
        sensor: Option<Box<RenderedCoaxialSensor>>,
    },
}

/// The off-line stage's result.
struct Offline {
    rec: CoaxialReconstruction,
    plan: Option<ImagePlan<CoaxialPath>>,
    singular: Option<SingularPlanes>,
    margin: Option<f64>,
    /// The plan on the arm (`feature::arm_plan`): its joint check, what `auto` became.
    arm: super::arm_plan::SingleArmCheck,
}

/// The quadrangle's pixels in the initial and goal views.
type ViewPixels = [Vec<Vector2<f64>>; 2];

/// A view measured off-line: the ellipses, `p_r`, and the rim points they were fitted to.
type Measured = (CoaxialMeasurement, RimPoints);

/// The coaxial-target front-end.
pub struct CoaxialFrontEnd<'a> {
    scenario: &'a Scenario,
    settings: Settings,
    sensors: Sensors,
    /// The quadrangle's vertices in the target frame (the depths the loop estimates).
    quadrangle: [Point3<f64>; 4],
    goal: Option<Measured>,
    initial: Option<Measured>,
    /// The poses the views were taken from (the scenario's, or those the robot reached).
    target_from_goal: Isometry3<f64>,
    target_from_initial: Isometry3<f64>,
    /// The quadrangles' pixels of the initial and goal views (for the figures).
    view_pixels: Option<[Vec<Vector2<f64>>; 2]>,
    offline: Option<Offline>,
    /// The loop's last measurement.
    last: Option<CoaxialMeasurement>,
}

impl<'a> CoaxialFrontEnd<'a> {
    /// The front-end of a coaxial scenario (`backend` overrides the scenario's for
    /// rendered sensing). Panics on a scenario without a coaxial target.
    pub fn new(scenario: &'a Scenario, backend: Option<BackendChoice>) -> Self {
        let target = scenario
            .coaxial
            .expect("the coaxial front-end of a coaxial scenario");
        let settings = Settings::of(scenario, target);
        let sensors = match scenario.sensing().kind {
            SensingKind::Rendered => Sensors::Rendered {
                rendering: Box::new(CoaxialRendering {
                    scene: crate::scenario::scenario_scene(scenario),
                    settings: crate::scenario::scenario_settings(scenario, backend)
                        .map_err(|e| e.to_string()),
                }),
                sensor: None,
            },
            SensingKind::Projected => Sensors::Projected {
                acquisition: Box::new(settings.projected(settings.offline_noise_px, 0)),
                frames: Box::new(settings.projected(settings.online_noise_px, 1)),
                busy: SensorBusy::default(),
            },
        };
        Self {
            quadrangle: target.quadrangle(),
            settings,
            sensors,
            goal: None,
            initial: None,
            target_from_goal: scenario.target_from_goal,
            target_from_initial: scenario.target_from_initial,
            view_pixels: None,
            offline: None,
            last: None,
            scenario,
        }
    }

    fn acquisition(&mut self) -> Option<&mut dyn CoaxialSensing> {
        match &mut self.sensors {
            Sensors::Projected { acquisition, .. } => Some(acquisition.as_mut()),
            Sensors::Rendered { sensor, .. } => {
                sensor.as_deref_mut().map(|s| s as &mut dyn CoaxialSensing)
            }
        }
    }
}

/// The ending of a run whose coaxial view could not be measured: an image that could
/// not be rendered is `sensing_failed`; rims or a reference point not seen,
/// `features_lost`.
fn lost(e: CoaxialLost, when: String) -> Ending {
    let status = match e {
        CoaxialLost::Render(_) => Status::SensingFailed,
        _ => Status::FeaturesLost,
    };
    Ending::new(status, format!("{when}: {e}"))
}

fn not_set_up() -> Ending {
    Ending::new(
        Status::SensingFailed,
        "rendered sensing: the camera was not set up",
    )
}

/// Normalized with `K̂` (5.8).
fn normalized(k: &Intrinsics, q: &ImagedTarget) -> Vec<Vector2<f64>> {
    q.quadrangle
        .iter()
        .map(|x| {
            let m = k.inverse() * x;
            Vector2::new(m.x / m.z, m.y / m.z)
        })
        .collect()
}

/// The off-line stage from the goal and initial views: self-calibration,
/// reconstruction, refinement and (when `planning`) the coaxial helix; the reference
/// in the sensor's own terms.
fn offline(
    settings: &Settings,
    (goal, goal_pts): &Measured,
    (initial, initial_pts): &Measured,
    planning: bool,
    scale: PathScale,
    scenario: &Scenario,
) -> Result<(Offline, Prepared, ViewPixels), Ending> {
    let cand = |m: &CoaxialMeasurement, view: &str| {
        axis_candidates(&m.conics[0], &m.conics[1])
            .map_err(|e| Ending::new(Status::ReconstructionFailed, format!("{view} view: {e}")))
    };
    let reconstruction = Instant::now();
    let (ci, cf) = (cand(initial, "initial")?, cand(goal, "goal")?);
    let noisy = settings.offline_noise_px > 0.0;
    let options = PlanarOptions {
        accept_ambiguous_pure_rotation_normal: true,
        pure_rotation_tol: if noisy { 1e-3 } else { 1e-10 },
        pure_translation_tol_rad: if noisy { 1e-3 } else { 1e-6 },
        min_normal_margin_rad: if noisy { 0.0 } else { 1e-6 },
    };
    let data = Observations::new(
        [
            ViewData {
                rims: [&initial_pts[0], &initial_pts[1]],
                reference: initial.reference_px,
            },
            ViewData {
                rims: [&goal_pts[0], &goal_pts[1]],
                reference: goal.reference_px,
            },
        ],
        settings.principal_point_prior,
    );
    let views_with = |omega: &nalgebra::Matrix3<f64>| {
        [&initial, &goal]
            .map(|m| imaged_target_with_iac(&m.conics[0], &m.conics[1], omega, m.reference_px).ok())
    };
    let (rec, fallback_model) = match reconstruct(
        (&ci, initial.reference_px),
        (&cf, goal.reference_px),
        RANK_TOL,
        &options,
    ) {
        Ok(rec) => (rec, None),
        // The calibration stands but the linear quadrangles have no physical
        // decomposition: the maximum-likelihood model from the two views instead.
        Err(e @ CoaxialError::TwoView(_)) => calibrate(&ci, &cf, RANK_TOL)
            .ok()
            .and_then(|cal| {
                let per_view = views_with(&cal.omega);
                reconstruction_from_views(
                    &cal,
                    [per_view[0].as_ref(), per_view[1].as_ref()],
                    &data,
                    &options,
                )
            })
            .map(|(rec, r)| (rec, Some(r.model)))
            .ok_or_else(|| Ending::new(Status::ReconstructionFailed, e.to_string()))?,
        Err(e) => return Err(Ending::new(Status::ReconstructionFailed, e.to_string())),
    };
    // Per-view starts for the refinement: l_∞ from the rounder ellipse and ω̂ of the
    // linear calibration.
    let per_view = views_with(&rec.calibration.omega);
    let (rec, refined) = refined_reconstruction(
        &rec,
        [per_view[0].as_ref(), per_view[1].as_ref()],
        &data,
        &options,
    );
    let k = rec.calibration.intrinsics;
    let norm = |q: &ImagedTarget| normalized(&k, q);
    let initial_normalized = norm(&rec.initial);
    // The goal image as the on-line sensor builds it (the same construction with the
    // same ω̂, `imaged_target_with_iac`), and likewise the initial one: the references
    // of the loop must be in the sensor's own terms, so that the loop, closed in the
    // image, converges where the sensor sees the goal image whatever the errors of
    // K̂ (thesis §6.1.2.1). The plan (from the refined model) is shifted onto them.
    let seen = |m: &CoaxialMeasurement| {
        imaged_target_with_iac(
            &m.conics[0],
            &m.conics[1],
            &rec.calibration.omega,
            m.reference_px,
        )
        .map(|q| norm(&q))
    };
    // The goal image itself is the model's when there is one: its conics and `p_r` are
    // the goal view de-noised by every rim point of both views and by the solid's shape.
    // The quadrangle built from the measured goal view alone inherits that view's noise
    // through (5.1)–(5.2), amplified near a singular plane (a thin `C₁`: `q_r` 1–2 px
    // off at σ = 0.2 px, docs/sweeps.md), and the loop converges wherever the sensor
    // sees its reference.
    let model = refined.map(|r| r.model).or(fallback_model);
    let goal_model = model.and_then(|m| m.view_image(1)).and_then(|(c, p)| {
        imaged_target_with_iac(&c[0], &c[1], &rec.calibration.omega, p)
            .ok()
            .map(|q| norm(&q))
    });
    let goal_normalized = goal_model
        .map(Ok)
        .unwrap_or_else(|| seen(goal))
        .unwrap_or_else(|_| norm(&rec.goal));
    let initial_seen = seen(initial).unwrap_or_else(|_| initial_normalized.clone());
    let reconstruction_s = reconstruction.elapsed().as_secs_f64();
    let planning_started = Instant::now();
    let (mut plan, mut singular, mut margin) = (None, None, None);
    let mut arm = super::arm_plan::SingleArmCheck::default();
    let mut offsets = [vec![Vector2::zeros(); 4], vec![Vector2::zeros(); 4]];
    if planning {
        let sol = rec.planar.solution;
        let r_f_i = sol.rotation_initial_from_goal();
        let ts = sol.ts_initial_from_goal();
        let axis = match settings.axis {
            HelixAxisChoice::Target => {
                let km = k.matrix();
                let n_i = back_projected_plane_normal(&km, &rec.initial.axis.symmetry_axis);
                let n_f = r_f_i * back_projected_plane_normal(&km, &rec.goal.axis.symmetry_axis);
                AxisLine::from_axial_planes(&n_i, &n_f, &ts).or_else(|_| {
                    let [o1, o2] = rec.centres_scaled;
                    AxisLine::new(o1, o1 - o2)
                })
            }
            HelixAxisChoice::Instantaneous => AxisLine::screw_axis(&r_f_i, &ts),
        }
        .map_err(|e| Ending::new(Status::PlanningFailed, e.to_string()))?;
        let path = CoaxialPath::new(&r_f_i, &ts, &sol.normal_initial, axis, settings.axis)
            .map_err(|e| Ending::new(Status::PlanningFailed, e.to_string()))?;
        let (law, _) = settings
            .plan_time
            .clone()
            .and_then(|time| time.law_for(&path))
            .map_err(|e| Ending::new(Status::PlanningFailed, e.to_string()))?;
        let mut p = ImagePlan::new(path, law, &initial_normalized);
        arm = super::arm_plan::check_single_on_the_arm(scenario, &mut p, "coaxial_helix")?;
        singular = Some(singular_planes(&path, &rec.centres_scaled, 400));
        let mut camera_hat = settings.camera.clone();
        camera_hat.intrinsics = k;
        camera_hat.distortion = None;
        margin = Some(planned_margin(&p, &camera_hat, MARGIN_SAMPLES).min_margin_px);
        let end = p.features(p.duration());
        offsets = [
            initial_seen
                .iter()
                .zip(&initial_normalized)
                .map(|(a, b)| a - b)
                .collect(),
            goal_normalized
                .iter()
                .zip(&end)
                .map(|(a, b)| a - b)
                .collect(),
        ];
        plan = Some(p);
    }
    let reference = match plan.clone() {
        Some(p) => Reference::planned(p, goal_normalized.clone(), camera_hat(settings, &k), scale)
            .with_offsets(offsets),
        None => Reference::goal(goal_normalized.clone(), camera_hat(settings, &k), scale),
    };
    let pixels = |q: &ImagedTarget| -> Vec<Vector2<f64>> {
        q.quadrangle
            .iter()
            .map(|p| Vector2::new(p.x / p.z, p.y / p.z))
            .collect()
    };
    let views = [pixels(&rec.initial), pixels(&rec.goal)];
    let prepared = Prepared {
        reference,
        initial: initial_normalized,
        scaled_depths: rec.planar.scaled_depths_initial.clone(),
        timing: OfflineTiming {
            reconstruction_s,
            planning_s: planning_started.elapsed().as_secs_f64(),
        },
    };
    Ok((
        Offline {
            rec,
            plan,
            singular,
            margin,
            arm,
        },
        prepared,
        views,
    ))
}

/// The controller's camera model: `K̂`, no distortion.
fn camera_hat(settings: &Settings, k: &Intrinsics) -> Camera {
    let mut camera = settings.camera.clone();
    camera.intrinsics = *k;
    camera.distortion = None;
    camera
}

fn k_vec(k: &Intrinsics) -> [f64; 5] {
    [k.fx, k.fy, k.skew, k.cx, k.cy]
}

/// The ellipse of a measured conic, for the recorders.
fn image_ellipse(c: &nalgebra::Matrix3<f64>) -> Option<ImageEllipse> {
    crate::geometry::conic::Conic::from_matrix(*c)
        .ellipse()
        .map(|e| ImageEllipse {
            center: [e.centre.x, e.centre.y],
            semi_axes: [e.semi_major, e.semi_minor],
            angle_rad: e.angle,
        })
}

impl FeatureFrontEnd for CoaxialFrontEnd<'_> {
    fn set_up(&mut self) -> Result<(), Ending> {
        if let Sensors::Rendered { rendering, sensor } = &mut self.sensors {
            let s =
                RenderedCoaxialSensor::new(&self.settings.camera, &self.settings.target, rendering)
                    .map_err(|e| {
                        Ending::new(Status::SensingFailed, format!("rendered sensing: {e}"))
                    })?;
            *sensor = Some(Box::new(s));
        }
        Ok(())
    }

    fn views(&self) -> &'static [View] {
        &[View::Goal, View::Initial]
    }

    fn acquire(&mut self, view: View, target_from_camera: &Isometry3<f64>) -> Result<(), Ending> {
        let sensor = self.acquisition().ok_or_else(not_set_up)?;
        let measured = sensor
            .measure_with_points(target_from_camera)
            .map_err(|e| lost(e, format!("{} view", view.name())))?;
        match view {
            View::Goal => {
                self.goal = Some(measured);
                self.target_from_goal = *target_from_camera;
            }
            View::Initial => {
                self.initial = Some(measured);
                self.target_from_initial = *target_from_camera;
            }
            View::Auxiliary => {}
        }
        Ok(())
    }

    fn prepare(&mut self, planning: bool) -> Result<Prepared, Ending> {
        let (Some(goal), Some(initial)) = (&self.goal, &self.initial) else {
            return Err(Ending::new(
                Status::SensingFailed,
                "the off-line stage needs the goal and initial views",
            ));
        };
        let scale = PathScale {
            target_from_initial: self.target_from_initial,
            d_i: self
                .settings
                .target
                .reference_plane_in_camera(&self.target_from_initial)
                .1,
        };
        let (mut offline, prepared, views) = offline(
            &self.settings,
            goal,
            initial,
            planning,
            scale,
            self.scenario,
        )?;
        let refused = offline.arm.refused.take();
        self.offline = Some(offline);
        self.view_pixels = Some(views);
        match refused {
            Some(ending) => Err(ending),
            None => Ok(prepared),
        }
    }

    fn depth_noise_model(&self) -> (f64, f64) {
        let k = self
            .offline
            .as_ref()
            .map(|o| o.rec.calibration.intrinsics)
            .unwrap_or(self.settings.camera.intrinsics);
        (0.5 * (k.fx + k.fy), self.settings.online_noise_px)
    }

    fn feature_points(&self) -> &[Point3<f64>] {
        &self.quadrangle
    }

    fn start_loop(&mut self, _whole_frames: bool) {}

    fn measure(
        &mut self,
        target_from_camera: &Isometry3<f64>,
        t_s: f64,
        frame: u64,
    ) -> Result<Frame, Ending> {
        let Some(off) = &self.offline else {
            return Err(Ending::new(
                Status::SensingFailed,
                "the loop started before the off-line stage",
            ));
        };
        let cal = off.rec.calibration;
        let measured = match &mut self.sensors {
            Sensors::Projected { frames, busy, .. } => {
                let started = Instant::now();
                let m = frames.measure(target_from_camera);
                busy.measure_s += started.elapsed().as_secs_f64();
                busy.frames += 1;
                m
            }
            Sensors::Rendered { sensor, .. } => match sensor {
                Some(s) => s.measure(target_from_camera),
                None => return Err(not_set_up()),
            },
        };
        let when = || format!("frame {frame} (t = {t_s:.3} s)");
        let meas = measured.map_err(|e| lost(e, when()))?;
        self.last = Some(meas);
        // l_∞ from the rounder ellipse and ω̂ (`imaged_target_with_iac`).
        let quad = imaged_target_with_iac(
            &meas.conics[0],
            &meas.conics[1],
            &cal.omega,
            meas.reference_px,
        )
        .map_err(|e| Ending::new(Status::Singular, format!("{}: {e}", when())))?;
        let k = cal.intrinsics;
        Ok(Frame {
            px: quad
                .quadrangle
                .iter()
                .map(|p| Vector2::new(p.x / p.z, p.y / p.z))
                .collect(),
            x: normalized(&k, &quad),
        })
    }

    fn image(&self) -> Option<CameraImage<'_>> {
        match &self.sensors {
            Sensors::Rendered {
                sensor: Some(s), ..
            } => s.image().map(CameraImage::Gray),
            _ => None,
        }
    }

    fn ellipses(&self) -> Vec<ImageEllipse> {
        self.last
            .iter()
            .flat_map(|m| m.conics.iter().filter_map(image_ellipse))
            .collect()
    }

    fn busy(&self) -> SensorBusy {
        match &self.sensors {
            Sensors::Projected { busy, .. } => *busy,
            Sensors::Rendered {
                sensor: Some(s), ..
            } => s.busy().unwrap_or_default(),
            Sensors::Rendered { sensor: None, .. } => SensorBusy::default(),
        }
    }

    fn render_info(&self) -> Option<RenderInfo> {
        match &self.sensors {
            Sensors::Rendered {
                sensor: Some(s), ..
            } => Some(s.info().clone()),
            _ => None,
        }
    }

    fn view_pixels(&self) -> Option<[&[Vector2<f64>]; 2]> {
        self.view_pixels
            .as_ref()
            .map(|[i, g]| [i.as_slice(), g.as_slice()])
    }

    fn plan_summary(&self, planning: bool) -> PlanSummary {
        let off = self.offline.as_ref();
        PlanSummary {
            enabled: planning && off.is_some(),
            variant: off
                .map(|o| {
                    let axis = if o.plan.is_some() {
                        self.settings.axis.name()
                    } else {
                        "none"
                    };
                    format!("coaxial_helix_{axis}")
                })
                .unwrap_or_else(|| "none".to_owned()),
            requested: self.settings.axis.name().to_owned(),
            min_margin_px: off.and_then(|o| o.margin),
            feasible: off.and_then(|o| {
                o.margin.map(|m| {
                    m >= self.settings.fov_margin_px && o.singular.is_none_or(|s| s.clear())
                })
            }),
            duration_s: off.and_then(|o| o.plan.as_ref().map(|p| p.duration())),
            reason: format!(
                "coaxial helix of §5.1.3.2 about the requested axis; margins predicted with the self-calibrated K{}",
                off.and_then(|o| o.arm.note.as_ref())
                    .map(|n| format!(". {n}"))
                    .unwrap_or_default()
            ),
            helix: None,
            variants: Vec::new(),
            joint_check: off.map(|o| o.arm.joint_check.clone()).unwrap_or_default(),
            collision_excluded: super::arm_plan::excluded_pairs(self.scenario),
        }
    }

    fn reconstruction_summary(&self) -> Option<ReconstructionSummary> {
        None
    }

    fn write_plan(&self, reference: &Reference, dir: &std::path::Path) -> std::io::Result<String> {
        let Some(off) = self.offline.as_ref().filter(|o| o.plan.is_some()) else {
            return Err(std::io::Error::other("the off-line stage made no plan"));
        };
        let plan = self.plan_summary(true);
        #[derive(serde::Serialize)]
        struct FovFile<'a> {
            chosen: &'a str,
            requested: &'a str,
            reason: &'a str,
            /// Predicted smallest margin of the planned quadrangle vertices (px, with K̂).
            min_margin_px: Option<f64>,
            required_margin_px: f64,
            feasible: Option<bool>,
            singular_planes: Option<SingularPlanes>,
            /// `K̂` as `[fx, fy, skew, cx, cy]`: the model the margins are predicted with.
            k_estimate: [f64; 5],
        }
        plan_files::write_common(
            dir,
            reference,
            &FovFile {
                chosen: &plan.variant,
                requested: &plan.requested,
                reason: &plan.reason,
                min_margin_px: plan.min_margin_px,
                required_margin_px: self.settings.fov_margin_px,
                feasible: plan.feasible,
                singular_planes: off.singular,
                k_estimate: k_vec(&off.rec.calibration.intrinsics),
            },
        )?;
        Ok(format!(
            "{} (min margin {:.1} px, {}): {}",
            plan.variant,
            plan.min_margin_px.unwrap_or(f64::NAN),
            if plan.feasible == Some(true) {
                "feasible"
            } else {
                "INFEASIBLE"
            },
            plan.reason
        ))
    }

    fn depth_summary(&self, _estimates: Option<&[f64]>) -> DepthSummary {
        DepthSummary {
            adaptive: self.scenario.depth().adaptive,
            scale_estimate: f64::NAN,
            true_scale: self
                .settings
                .target
                .reference_plane_in_camera(&self.target_from_initial)
                .1,
            scale_error_percent: f64::NAN,
            target_size_estimate_m: f64::NAN,
            target_size_true_m: f64::NAN,
            final_depth_error_max_m: f64::NAN,
            observable: true,
            model_error: f64::NAN,
            correction_withheld_s: 0.0,
            estimates_withheld: None,
        }
    }

    fn coaxial_summary(&self, reached: &Isometry3<f64>) -> Option<CoaxialSummary> {
        let off = self.offline.as_ref()?;
        let settings = &self.settings;
        let (g, i) = (&self.target_from_goal, &self.target_from_initial);
        let displacement_m = (g.translation.vector - i.translation.vector).norm();
        let displacement = rotation_angle(
            &(g.rotation.inverse() * i.rotation)
                .to_rotation_matrix()
                .into_inner(),
        );
        let e_t = (g.translation.vector - reached.translation.vector).norm();
        let e_r = rotation_angle(
            &(g.rotation.inverse() * reached.rotation)
                .to_rotation_matrix()
                .into_inner(),
        );
        let k = off.rec.calibration.intrinsics;
        let goal_from_initial = g.inverse() * i;
        let r_true = goal_from_initial.rotation.to_rotation_matrix().into_inner();
        let (n_true, d_i) = settings.target.reference_plane_in_camera(i);
        let ts_true = goal_from_initial.translation.vector / d_i;
        let sol = off.rec.planar.solution;
        let helix = off.plan.as_ref().map(|p| p.path.helix);
        Some(CoaxialSummary {
            k_estimate: k_vec(&k),
            k_true: k_vec(&settings.camera.intrinsics),
            k_relative_error: relative_errors(&k, &settings.camera.intrinsics),
            calibration_residual: off.rec.calibration.residual,
            calibration_conditioning: off.rec.calibration.conditioning,
            principal_point_prior_px: settings.principal_point_prior.map(|p| p.sigma_px),
            translation_error_percent: 100.0 * e_t / displacement_m,
            rotation_error_percent: 100.0 * e_r / displacement,
            displacement_m,
            displacement_deg: displacement.to_degrees(),
            helix_axis: if off.plan.is_some() {
                settings.axis.name().to_owned()
            } else {
                "none".to_owned()
            },
            helix_radius_initial: helix.map(|h| h.radius_initial),
            helix_radius_final: helix.map(|h| h.radius_final),
            helix_angle_deg: helix.map(|h| h.angle.to_degrees()),
            planned_min_margin_px: off.margin,
            singular_planes: off.singular,
            rotation_error_deg: rotation_angle(
                &(r_true.transpose() * sol.rotation_goal_from_initial),
            )
            .to_degrees(),
            normal_error_deg: sol.normal_initial.angle(&n_true).to_degrees(),
            scaled_translation_rel_error: (sol.ts_goal_from_initial - ts_true).norm()
                / ts_true.norm().max(1e-12),
        })
    }
}
