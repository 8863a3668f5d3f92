//! Scenario files: parsing (serde, unknown fields rejected) and validation into a
//! [`Scenario`] the run can use. Every error names the file, the field and the reason.

pub mod auxiliary;
mod explain;
pub(crate) mod file;
mod nonplanar;
mod robot;
pub(crate) mod scene;
pub mod textured;
mod visibility;
mod workcell;

pub use explain::{explain_poses, look_at_of};
pub use robot::RobotScenario;
pub use scene::{
    coaxial_lathe, render_view, rendered_sensor, scenario_scene, scenario_settings, ViewKind,
};

use std::fmt;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::control::DepthSettings;
use crate::geometry::{Camera, EulerConvention, Intrinsics};
use crate::platform::PlatformKind;
use crate::sensing::SensingKind;

pub use file::{
    BoxSpec, CameraSpec, ControlSpec, ExpectSpec, IntrinsicsSpec, PlannerSpec, PoseSpec,
    RenderSpec, RobotSpec, ScenarioFile, SelfCalibrationSpec, SensingSpec, StopSpec, TargetKind,
    TargetSpec,
};

/// One problem with one field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError {
    /// Dotted path of the field, e.g. `camera.fx` or `poses.goal`.
    pub field: String,
    pub reason: String,
}

/// Why a scenario cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{file}: cannot read the scenario: {source}")]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    #[error("{file}: {}", ScenarioError::list(.errors))]
    Invalid {
        file: PathBuf,
        errors: Vec<FieldError>,
    },
}

impl ScenarioError {
    fn list(errors: &[FieldError]) -> String {
        let lines: Vec<String> = errors
            .iter()
            .map(|e| format!("field `{}`: {}", e.field, e.reason))
            .collect();
        if lines.len() == 1 {
            lines[0].clone()
        } else {
            format!("{} problems:\n  {}", lines.len(), lines.join("\n  "))
        }
    }
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "field `{}`: {}", self.field, self.reason)
    }
}

/// A checked scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub source: PathBuf,
    pub file: ScenarioFile,
    pub camera: Camera,
    /// Target points in the target frame.
    pub points: Vec<Point3<f64>>,
    pub target_from_initial: Isometry3<f64>,
    pub target_from_goal: Isometry3<f64>,
    pub target_from_auxiliary: Option<Isometry3<f64>>,
    /// The auxiliary view chosen automatically (`poses.auxiliary` absent, planar
    /// targets: [`auxiliary::choose`]); `None` when the file gives one.
    pub auxiliary_choice: Option<auxiliary::AuxiliaryChoice>,
    /// Convention in which the final attitude error is reported (the goal pose's).
    pub goal_euler: EulerConvention,
    /// The solid-of-revolution target (`target.kind = "coaxial"`); `points` then holds
    /// its reference quadrangle `P_r, O₁, O₂, Q_r`.
    pub coaxial: Option<crate::coaxial::CoaxialTarget>,
    /// The natural planar target (`target.kind = "textured"`); `points` then holds the
    /// corners of its image.
    pub texture: Option<textured::TexturedTarget>,
    /// The camera model the planner and the controller use: `camera` with
    /// `camera.controller_intrinsics` when given (thesis §6.2.4).
    pub controller_camera: Camera,
    /// The robot setup (`platform = "robot"`).
    pub robot: Option<RobotScenario>,
    /// Non-fatal problems found at validation, the scenario file's own first, then the
    /// robot model's (replaced meshes, held joints, masses from geometry, unknown effort
    /// limits); the summary's `warnings`.
    pub warnings: Vec<String>,
    /// How many of `warnings` are the scenario file's own.
    own_warnings: usize,
}

impl Scenario {
    /// Read, parse and validate a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            file: path.to_owned(),
            source,
        })?;
        let s = Self::from_toml(&text, path)?;
        let (own, urdf) = s.warnings.split_at(s.own_warnings);
        for w in own {
            tracing::warn!("{}: {w}", path.display());
        }
        if let Some(r) = &s.robot {
            for w in urdf {
                tracing::warn!(
                    "{}: {w}",
                    crate::robot::shown_path(&r.config.model.file).display()
                );
            }
        }
        Ok(s)
    }

    /// Parse and validate scenario text; `path` names it in errors and gives the
    /// default name.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            file: path.to_owned(),
            message: parse_message(&e, text),
        })?;
        Self::from_file(file, path)
    }

    /// Validate a parsed file.
    pub fn from_file(file: ScenarioFile, path: &Path) -> Result<Self, ScenarioError> {
        Self::checked(file, path, false).map(|(s, _)| s)
    }

    /// Read a scenario to look at it (`servocell render`): a file whose views are wrong
    /// (a point outside the image or behind the camera, an auxiliary view that cannot
    /// serve) still gives the scenario, with its errors; a file whose camera, target or
    /// poses cannot be built at all is an error as [`Scenario::load`] gives it.
    pub fn load_for_viewing(path: &Path) -> Result<(Self, Vec<FieldError>), ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            file: path.to_owned(),
            source,
        })?;
        let file: ScenarioFile = toml::from_str(&text).map_err(|e| ScenarioError::Parse {
            file: path.to_owned(),
            message: parse_message(&e, &text),
        })?;
        Self::checked(file, path, true)
    }

    /// Validation; `lenient`: the errors are returned beside the scenario whenever its
    /// camera, target and poses could be built.
    fn checked(
        file: ScenarioFile,
        path: &Path,
        lenient: bool,
    ) -> Result<(Self, Vec<FieldError>), ScenarioError> {
        let mut errs = Vec::new();
        let name = file.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into())
        });
        if name.is_empty() || name.contains(['/', '\\']) || name == "." || name == ".." {
            errs.push(fe("name", format!("`{name}` cannot name an output folder")));
        }
        let camera = check_camera(&file.camera, &mut errs);
        let coaxial = if file.target.kind == TargetKind::Coaxial {
            check_coaxial(&file.target, &mut errs)
        } else {
            None
        };
        textured::check_unused(&file.target, &mut errs);
        let texture = if file.target.kind == TargetKind::Textured {
            textured::check(&file.target, path, &mut errs)
        } else {
            None
        };
        let points = match file.target.kind {
            TargetKind::Coaxial => coaxial.map(|c| c.quadrangle().to_vec()),
            TargetKind::Textured => texture.as_ref().map(|t| t.corners()),
            _ => check_target(&file.target, &mut errs),
        };
        let mut initial = check_pose(&file.poses.initial, "poses.initial", &mut errs);
        let mut goal = check_pose(&file.poses.goal, "poses.goal", &mut errs);
        let mut auxiliary = file
            .poses
            .auxiliary
            .as_ref()
            .map(|p| check_pose(p, "poses.auxiliary", &mut errs));
        let controller_camera = camera.as_ref().map(|c| {
            let mut cc = c.clone();
            if let Some(k) = &file.camera.controller_intrinsics {
                cc.intrinsics = Intrinsics {
                    fx: k.fx,
                    fy: k.fy,
                    skew: k.skew,
                    cx: k.cx,
                    cy: k.cy,
                };
                for (field, reason) in cc.intrinsics.problems() {
                    errs.push(fe(&format!("camera.controller_intrinsics.{field}"), reason));
                }
            }
            cc
        });
        let mut robot = None;
        if file.platform == PlatformKind::Robot && errs.is_empty() {
            let target = points.as_deref().unwrap_or_default();
            if let Some(r) = robot::check_robot(&file, path, target, coaxial.as_ref(), &mut errs) {
                initial = Some(r.target_from_initial);
                goal = Some(r.target_from_goal);
                auxiliary = r.target_from_auxiliary.map(Some);
                robot = Some(r.robot);
            }
        }
        let mut warnings = Vec::new();
        if let (Some(boxes), Some(points)) = (&file.target.boxes, &points) {
            nonplanar::check_boxes(file.target.kind, boxes, points, &mut errs);
        }
        if file.poses.auxiliary.is_some() && file.target.kind == TargetKind::Points {
            warnings.push(
                "poses.auxiliary is not used by `points` targets: the second virtual plane chooses between the decompositions (thesis §3.3.3)".to_owned(),
            );
        }
        if file.target.kind == TargetKind::Points && file.sensing.kind == SensingKind::Rendered {
            nonplanar::check_rendered_target(&file, &mut errs);
        }
        check_numbers(&file, &mut errs);
        if let Some(o) = &file.occluder {
            for (field, reason) in o.problems() {
                errs.push(fe(&format!("occluder.{field}"), reason));
            }
            if coaxial.is_some() {
                errs.push(fe(
                    "occluder",
                    "occluders are implemented for planar targets only".into(),
                ));
            }
        }
        if let Some(c) = &file.self_calibration {
            if file.target.kind != TargetKind::Coaxial {
                errs.push(fe(
                    "self_calibration",
                    "the camera is self-calibrated for coaxial targets only (planar targets use `camera` or `camera.controller_intrinsics`)".into(),
                ));
            }
            if let Some(s) = c.principal_point_prior_px {
                if !(s.is_finite() && s > 0.0) {
                    errs.push(fe(
                        "self_calibration.principal_point_prior_px",
                        format!("must be a standard deviation in pixels (finite, > 0), got {s}"),
                    ));
                }
            }
        }
        if file.sensing.kind == SensingKind::Rendered {
            if let Some(t) = &coaxial {
                if t.circles[0].height < t.circles[1].height {
                    errs.push(fe(
                        "target.circles",
                        "`rendered` sensing draws the reference point on the lid, the upper circle: list the upper circle first (it carries P_r)".into(),
                    ));
                }
            } else if let Some(points) = &points {
                let m = file.render.marker_point;
                if m >= points.len() {
                    errs.push(fe(
                        "render.marker_point",
                        format!(
                            "must index one of the {} target points, got {m}",
                            points.len()
                        ),
                    ));
                } else if file.target.kind == TargetKind::Planar {
                    if let Err(e) = crate::vision::PlanarLayout::new(points, m) {
                        errs.push(fe(
                            "render.marker_point",
                            format!("the vision cannot label this target's dots: {e}"),
                        ));
                    }
                }
            }
        }
        // A robot pose that failed its check has no camera pose to test.
        let robot_failed = file.platform == PlatformKind::Robot && robot.is_none();
        if let (Some(camera), Some(target)) = (&camera, &coaxial) {
            if camera.distortion.is_some() {
                errs.push(fe(
                    "camera.distortion",
                    "coaxial targets assume an undistorted pinhole camera (the self-calibration estimates K only)".into(),
                ));
            }
            for (field, pose) in [("poses.initial", initial), ("poses.goal", goal)] {
                if let (Some(pose), false) = (pose, robot_failed) {
                    let mut s = crate::coaxial::sensor::CoaxialSensor::new(
                        camera.clone(),
                        *target,
                        file.target.points_per_rim.unwrap_or(100),
                        0.0,
                        0,
                    );
                    if let Err(e) = crate::coaxial::sensor::CoaxialSensing::measure(&mut s, &pose) {
                        errs.push(fe(
                            field,
                            format!("the coaxial target cannot be measured in this view: {e}"),
                        ));
                    }
                    // Rendered, the upper circle is the edge of the disc on the lid.
                    let lid = target.circles[0].height.max(target.circles[1].height);
                    let above = pose.translation.vector.z - lid;
                    if file.sensing.kind == SensingKind::Rendered && above <= 0.0 {
                        errs.push(fe(
                            field,
                            format!(
                                "`rendered` sensing measures the upper circle on the lid, seen from above: the camera is {:.3} m below the lid's plane (z = {lid} m in T)",
                                -above
                            ),
                        ));
                    }
                }
            }
        }
        // Visibility of the target in the three views.
        if let (Some(camera), Some(points), false) = (&camera, &points, robot_failed) {
            let views = [
                ("poses.initial", initial),
                ("poses.goal", goal),
                ("poses.auxiliary", auxiliary.flatten()),
            ];
            for (field, pose) in views {
                if let Some(pose) = pose {
                    let solid = nonplanar::solid_of(&file.target);
                    if let Some(m) =
                        visibility::view_problems(camera, points, solid.as_ref(), &pose)
                    {
                        errs.push(fe(field, m));
                    }
                }
            }
        }
        // The two-view checks on exact projections, once every view is in sight.
        let exact_views = match (&camera, &points, initial, goal, errs.is_empty()) {
            (Some(c), Some(p), Some(i), Some(g), true) => Some((c, p, i, g)),
            _ => None,
        };
        if let (Some((camera, points, initial, goal)), TargetKind::Points) =
            (exact_views, file.target.kind)
        {
            nonplanar::check_general_views(camera, points, &initial, &goal, &mut errs);
            if let (SensingKind::Rendered, Some(believed), true) =
                (file.sensing.kind, &controller_camera, errs.is_empty())
            {
                let layout = crate::vision::solid_layout::SolidLayout::new(
                    points.clone(),
                    file.render.marker_point,
                    believed.clone(),
                    nonplanar::solid_of(&file.target),
                );
                nonplanar::check_labelling(
                    &layout,
                    camera,
                    &[("poses.initial", &initial), ("poses.goal", &goal)],
                    &mut errs,
                );
            }
        }
        let mut auxiliary_choice = None;
        if let (Some((camera, points, initial, goal)), TargetKind::Planar | TargetKind::Textured) =
            (exact_views, file.target.kind)
        {
            match auxiliary.flatten() {
                Some(given) => auxiliary::check_given(
                    camera,
                    points,
                    (&initial, &goal, &given),
                    robot.as_ref(),
                    &mut errs,
                    &mut warnings,
                ),
                None => {
                    match auxiliary::choose_for(camera, points, &initial, &goal, robot.as_mut()) {
                        Ok(choice) => {
                            auxiliary = Some(Some(choice.target_from_camera));
                            auxiliary_choice = Some(choice);
                        }
                        Err(reason) => errs.push(fe("poses.auxiliary", reason)),
                    }
                }
            }
        }
        if file.target.kind == TargetKind::Textured && !lenient {
            errs.push(fe(
                "target.kind",
                "textured targets are drawn (`servocell render`) but not yet servoed: no feature front-end measures their corners".into(),
            ));
        }
        let buildable = camera.is_some()
            && points.is_some()
            && initial.is_some()
            && goal.is_some()
            && controller_camera.is_some()
            && (file.target.kind != TargetKind::Coaxial || coaxial.is_some())
            && (file.target.kind != TargetKind::Textured || texture.is_some())
            && (file.platform != PlatformKind::Robot || robot.is_some());
        let shown_anyway = lenient && buildable;
        if !errs.is_empty() && !shown_anyway {
            return Err(ScenarioError::Invalid {
                file: path.to_owned(),
                errors: errs,
            });
        }
        let own_warnings = warnings.len();
        if let Some(r) = &robot {
            warnings.extend(r.config.model.warnings.iter().cloned());
        }
        let scenario = Scenario {
            name,
            source: path.to_owned(),
            warnings,
            own_warnings,
            goal_euler: file.poses.goal.convention(),
            camera: camera.expect("checked"),
            points: points.expect("checked"),
            target_from_initial: initial.expect("checked"),
            target_from_goal: goal.expect("checked"),
            target_from_auxiliary: auxiliary.flatten(),
            auxiliary_choice,
            coaxial,
            texture,
            controller_camera: controller_camera.expect("checked"),
            robot,
            file,
        };
        Ok((scenario, errs))
    }

    /// Ground truth of the initial view's plane (planar targets lie in z = 0 of the
    /// target frame): the unit normal `n_i` in `C_i` with `n_iᵀ P = d_i > 0` for plane
    /// points `P`, and the distance `d_i` (m), the scale the reconstruction cannot see.
    pub fn true_initial_plane(&self) -> (Vector3<f64>, f64) {
        let c = self.target_from_initial.translation.vector;
        let n_target = if c.z < 0.0 {
            Vector3::z()
        } else {
            -Vector3::z()
        };
        (
            self.target_from_initial.rotation.inverse() * n_target,
            c.z.abs(),
        )
    }

    /// Ground truth of the plane through the target points `triple` (a non-planar
    /// target's virtual plane, thesis §3.3.1.1) seen from the initial camera: its unit
    /// normal `n_i` in `C_i` with `n_iᵀ P = d_i > 0` on the plane, and `d_i` (m).
    pub fn true_initial_plane_through(&self, triple: [usize; 3]) -> (Vector3<f64>, f64) {
        let initial_from_target = self.target_from_initial.inverse();
        let [a, b, c] = triple.map(|j| initial_from_target * self.points[j]);
        let mut n = (b - a).cross(&(c - a)).normalize();
        let mut d = n.dot(&a.coords);
        if d < 0.0 {
            n = -n;
            d = -d;
        }
        (n, d)
    }

    /// The solid carrying a non-planar target's points (`[[target.boxes]]`), if any.
    pub fn solid(&self) -> Option<crate::geometry::Solid> {
        nonplanar::solid_of(&self.file.target)
    }

    pub fn planner(&self) -> &PlannerSpec {
        &self.file.planner
    }
    pub fn control(&self) -> &ControlSpec {
        &self.file.control
    }
    pub fn depth(&self) -> &DepthSettings {
        &self.file.depth
    }
    /// How the planner finds its duration: `planner.duration_s` seconds, or the
    /// shortest within `[control]`'s speed limits with `d̂_i = depth.initial_scale`.
    pub fn plan_time(&self) -> Result<crate::planning::PlanTime, crate::planning::PlanningError> {
        use crate::planning::{PlanTime, QuinticTimeLaw, SpeedBudget};
        Ok(match self.planner().duration_s.seconds() {
            Some(s) => PlanTime::Fixed(QuinticTimeLaw::new(s)?),
            None => PlanTime::Shortest(SpeedBudget {
                linear: self.control().max_linear_speed,
                angular: self.control().max_angular_speed,
                scale_m: self.depth().initial_scale,
            }),
        })
    }
    pub fn stop(&self) -> &StopSpec {
        &self.file.stop
    }
    pub fn sensing(&self) -> &SensingSpec {
        &self.file.sensing
    }
}

/// Build the pose `target_from_camera` of a pose spec (no checks).
/// The corners of a square of side `side` centred at T's origin in the plane z = 0,
/// ordered (−,−), (+,−), (+,+), (−,+) (`target.square_side_m`).
pub fn square_corners(side: f64) -> Vec<Point3<f64>> {
    let h = side / 2.0;
    vec![
        Point3::new(-h, -h, 0.0),
        Point3::new(h, -h, 0.0),
        Point3::new(h, h, 0.0),
        Point3::new(-h, h, 0.0),
    ]
}

pub fn pose_of(p: &PoseSpec) -> Isometry3<f64> {
    if let Some(l) = &p.look_at {
        return look_at_pose(l).unwrap_or_else(|_| Isometry3::identity());
    }
    let a = p.angles_deg.unwrap_or_default().map(f64::to_radians);
    let r = p.convention().to_matrix(a);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = p.position_m.unwrap_or_default();
    Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), q)
}

/// The camera pose of a look-at: `z` along `at − eye`, `y` (down in the image) opposite
/// to the part of `up` across the optical axis, `x = y × z`; or why there is none.
pub fn look_at_pose(l: &file::LookAtSpec) -> Result<Isometry3<f64>, String> {
    let (eye, at, up) = (
        Vector3::from(l.eye_m),
        Vector3::from(l.at_m),
        Vector3::from(l.up),
    );
    if !(eye
        .iter()
        .chain(at.iter())
        .chain(up.iter())
        .all(|v| v.is_finite()))
    {
        return Err("eye_m, at_m and up must be finite".into());
    }
    let d = at - eye;
    if d.norm() < 1e-9 {
        return Err(format!(
            "at_m {:?} is the eye itself: the optical axis is undefined",
            l.at_m
        ));
    }
    let z = d.normalize();
    let across = up - z * up.dot(&z);
    if up.norm() == 0.0 || across.norm() < 1e-6 * up.norm() {
        return Err(format!(
            "up {:?} is along the optical axis (from eye_m to at_m): it sets no roll; give a direction across it",
            l.up
        ));
    }
    let y = -across.normalize();
    let x = y.cross(&z);
    let r = Rotation3::from_basis_unchecked(&[x, y, z]);
    Ok(Isometry3::from_parts(
        Translation3::from(eye),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}

pub(crate) fn fe(field: &str, reason: String) -> FieldError {
    FieldError {
        field: field.to_owned(),
        reason,
    }
}

/// toml's message names the offending key; add the line, the column and the table it
/// sits in, so that the user can find it.
fn parse_message(e: &toml::de::Error, text: &str) -> String {
    let msg = e.message().trim().to_owned();
    let Some(span) = e.span() else {
        return format!("parse error: {msg}");
    };
    let start = span.start.min(text.len());
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    let table = before
        .lines()
        .rev()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .find(|l| l.starts_with('[') && l.ends_with(']'))
        .map(|l| format!(" in table {l}"))
        .unwrap_or_default();
    format!("parse error at line {line}, column {column}{table}: {msg}")
}

fn check_camera(c: &CameraSpec, errs: &mut Vec<FieldError>) -> Option<Camera> {
    let k = Intrinsics {
        fx: c.fx,
        fy: c.fy,
        skew: c.skew,
        cx: c.cx,
        cy: c.cy,
    };
    let mut ok = true;
    for (field, reason) in k.problems() {
        errs.push(fe(&format!("camera.{field}"), reason));
        ok = false;
    }
    for (name, v) in [("width", c.width), ("height", c.height)] {
        if v == 0 {
            errs.push(fe(
                &format!("camera.{name}"),
                "must be at least 1 pixel".into(),
            ));
            ok = false;
        }
    }
    if let Some(d) = &c.distortion {
        for (name, v) in [
            ("c1", d.c1),
            ("c2", d.c2),
            ("c3", d.c3),
            ("p1", d.p1),
            ("p2", d.p2),
        ] {
            if !v.is_finite() {
                errs.push(fe(
                    &format!("camera.distortion.{name}"),
                    format!("must be finite, got {v}"),
                ));
                ok = false;
            }
        }
    }
    ok.then(|| Camera {
        intrinsics: k,
        width: c.width,
        height: c.height,
        distortion: c.distortion.filter(|d| !d.is_identity()),
    })
}

fn check_coaxial(
    t: &TargetSpec,
    errs: &mut Vec<FieldError>,
) -> Option<crate::coaxial::CoaxialTarget> {
    if t.points.is_some() || t.square_side_m.is_some() {
        errs.push(fe(
            "target",
            "a coaxial target is described by `circles` and `reference_azimuth_deg`, not `points` or `square_side_m`".into(),
        ));
    }
    if t.points_per_rim.is_some_and(|n| n < 10) {
        errs.push(fe("target.points_per_rim", "must be at least 10".into()));
    }
    let Some(circles) = &t.circles else {
        errs.push(fe(
            "target.circles",
            "missing: two circles `{ radius, height }`".into(),
        ));
        return None;
    };
    if circles.len() != 2 {
        errs.push(fe(
            "target.circles",
            format!("exactly two circles are needed, got {}", circles.len()),
        ));
        return None;
    }
    let target = crate::coaxial::CoaxialTarget {
        circles: [circles[0], circles[1]],
        reference_azimuth: t.reference_azimuth_deg.unwrap_or(0.0).to_radians(),
    };
    let problems = target.problems();
    for (field, reason) in &problems {
        errs.push(fe(&format!("target.{field}"), reason.clone()));
    }
    problems.is_empty().then_some(target)
}

fn check_target(t: &TargetSpec, errs: &mut Vec<FieldError>) -> Option<Vec<Point3<f64>>> {
    let points: Vec<Point3<f64>> = match (&t.points, t.square_side_m) {
        (Some(_), Some(_)) => {
            errs.push(fe(
                "target",
                "give either `points` or `square_side_m`, not both".into(),
            ));
            return None;
        }
        (None, None) => {
            errs.push(fe("target", "missing `points` (or `square_side_m`)".into()));
            return None;
        }
        (None, Some(side)) => {
            if !(side.is_finite() && side > 0.0) {
                errs.push(fe(
                    "target.square_side_m",
                    format!("must be a positive finite length, got {side}"),
                ));
                return None;
            }
            square_corners(side)
        }
        (Some(pts), None) => pts.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
    };
    let before = errs.len();
    for (j, p) in points.iter().enumerate() {
        if !p.coords.iter().all(|v| v.is_finite()) {
            errs.push(fe(
                &format!("target.points[{j}]"),
                "coordinates must be finite".into(),
            ));
        } else if t.kind == TargetKind::Planar && p.z != 0.0 {
            errs.push(fe(
                &format!("target.points[{j}]"),
                format!(
                    "planar targets lie in z = 0 of the target frame, got z = {}",
                    p.z
                ),
            ));
        }
    }
    if errs.len() > before {
        return None;
    }
    let needed = if t.kind == TargetKind::Points {
        crate::twoview::general::GENERAL_MIN_POINTS
    } else {
        4
    };
    if points.len() < needed {
        let why = if t.kind == TargetKind::Points {
            " (the virtual-plane method of thesis §3.3.1.1: three points define the plane, five more its homography)"
        } else {
            ""
        };
        errs.push(fe(
            "target.points",
            format!(
                "at least {needed} points are needed{why}, got {}",
                points.len()
            ),
        ));
        return None;
    }
    let scale = points
        .iter()
        .map(|p| p.coords.norm())
        .fold(0.0, f64::max)
        .max(1e-12);
    for a in 0..points.len() {
        for b in a + 1..points.len() {
            if (points[a] - points[b]).norm() < 1e-9 * scale.max(1.0) {
                errs.push(fe(
                    &format!("target.points[{b}]"),
                    format!("duplicates point {a}"),
                ));
                return None;
            }
        }
    }
    if t.kind == TargetKind::Points {
        let flatness = nonplanar::coplanarity(&points);
        if flatness < 1e-6 {
            errs.push(fe(
                "target.points",
                format!(
                    "all {} points lie in one plane (out-of-plane spread {flatness:.1e} of the target's size): use kind = \"planar\" with the points in z = 0",
                    points.len()
                ),
            ));
            return None;
        }
        // The virtual-plane method needs no general position beyond its triples
        // (checked on the views).
        return Some(points);
    }
    // No three points collinear (§4.3: "without any point collinear with other two").
    for a in 0..points.len() {
        for b in a + 1..points.len() {
            for c in b + 1..points.len() {
                let area = (points[b] - points[a])
                    .cross(&(points[c] - points[a]))
                    .norm();
                if area < 1e-9 * scale * scale {
                    errs.push(fe(
                        "target.points",
                        format!("points {a}, {b} and {c} are collinear"),
                    ));
                    return None;
                }
            }
        }
    }
    Some(points)
}

/// [`check_pose`] for a pose that must be written by position and Euler angles (a frame
/// in W, an end-effector pose): a `look_at` is refused.
pub(crate) fn check_frame_pose(
    p: &PoseSpec,
    field: &str,
    errs: &mut Vec<FieldError>,
) -> Option<Isometry3<f64>> {
    if p.look_at.is_some() {
        errs.push(fe(
            &format!("{field}.look_at"),
            "a look-at places a camera; this pose (a frame in W) takes `position_m`, `euler` and `angles_deg`".into(),
        ));
        return None;
    }
    check_pose(p, field, errs)
}

pub(crate) fn check_pose(
    p: &PoseSpec,
    field: &str,
    errs: &mut Vec<FieldError>,
) -> Option<Isometry3<f64>> {
    let euler_given = p.position_m.is_some() || p.euler.is_some() || p.angles_deg.is_some();
    if let Some(l) = &p.look_at {
        if euler_given {
            errs.push(fe(
                field,
                "give either `look_at` or `position_m`, `euler` and `angles_deg`, not both".into(),
            ));
            return None;
        }
        return match look_at_pose(l) {
            Ok(pose) => Some(pose),
            Err(reason) => {
                errs.push(fe(&format!("{field}.look_at"), reason));
                None
            }
        };
    }
    let mut ok = true;
    for (name, given) in [
        ("position_m", p.position_m.is_some()),
        ("euler", p.euler.is_some()),
        ("angles_deg", p.angles_deg.is_some()),
    ] {
        if !given {
            errs.push(fe(
                &format!("{field}.{name}"),
                "missing (a pose is `position_m`, `euler` and `angles_deg`, or a `look_at`)".into(),
            ));
            ok = false;
        }
    }
    if !ok {
        return None;
    }
    if !p
        .position_m
        .unwrap_or_default()
        .iter()
        .all(|v| v.is_finite())
    {
        errs.push(fe(&format!("{field}.position_m"), "must be finite".into()));
        return None;
    }
    if !p
        .angles_deg
        .unwrap_or_default()
        .iter()
        .all(|v| v.is_finite())
    {
        errs.push(fe(&format!("{field}.angles_deg"), "must be finite".into()));
        return None;
    }
    Some(pose_of(p))
}

fn check_numbers(f: &ScenarioFile, errs: &mut Vec<FieldError>) {
    let positive = |errs: &mut Vec<FieldError>, field: &str, v: f64| {
        if !(v.is_finite() && v > 0.0) {
            errs.push(fe(
                field,
                format!("must be a positive finite number, got {v}"),
            ));
        }
    };
    let non_negative = |errs: &mut Vec<FieldError>, field: &str, v: f64| {
        if !(v.is_finite() && v >= 0.0) {
            errs.push(fe(field, format!("must be a finite number ≥ 0, got {v}")));
        }
    };
    if let Some(d) = f.planner.duration_s.seconds() {
        positive(errs, "planner.duration_s", d);
    }
    if let Some(r) = f.record.image_rate_hz {
        positive(errs, "record.image_rate_hz", r);
    }
    non_negative(errs, "planner.fov_margin_px", f.planner.fov_margin_px);
    if let Some((sub, why)) = f.control.gain.problem() {
        errs.push(fe(&format!("control.gain{sub}"), why));
    }
    positive(errs, "control.rate_hz", f.control.rate_hz);
    positive(errs, "control.max_linear_speed", f.control.max_linear_speed);
    positive(
        errs,
        "control.max_angular_speed",
        f.control.max_angular_speed,
    );
    positive(errs, "control.max_condition", f.control.max_condition);
    let top_gain = f.control.gain.largest();
    if top_gain.is_finite() && f.control.rate_hz.is_finite() && top_gain / f.control.rate_hz >= 1.0
    {
        errs.push(fe(
            "control.gain",
            format!(
                "gain × period = {:.3} must be below 1 for the sampled loop to be stable",
                top_gain / f.control.rate_hz
            ),
        ));
    }
    positive(errs, "depth.initial_scale", f.depth.initial_scale);
    positive(
        errs,
        "depth.initial_uncertainty",
        f.depth.initial_uncertainty,
    );
    non_negative(errs, "depth.process_noise", f.depth.process_noise);
    if let Some(v) = f.depth.measurement_noise_px {
        non_negative(errs, "depth.measurement_noise_px", v);
    }
    positive(
        errs,
        "depth.model_check_memory_s",
        f.depth.model_check_memory_s,
    );
    non_negative(errs, "depth.max_depth_bias", f.depth.max_depth_bias);
    positive(errs, "depth.min_depth", f.depth.min_depth);
    positive(errs, "depth.max_depth", f.depth.max_depth);
    if f.depth.min_depth.is_finite()
        && f.depth.max_depth.is_finite()
        && f.depth.min_depth >= f.depth.max_depth
    {
        errs.push(fe(
            "depth.max_depth",
            format!("must exceed depth.min_depth = {}", f.depth.min_depth),
        ));
    }
    check_render(&f.render, errs);
    positive(errs, "stop.max_time_s", f.stop.max_time_s);
    positive(errs, "stop.image_rms_px", f.stop.image_rms_px);
    non_negative(errs, "stop.settle_s", f.stop.settle_s);
    non_negative(errs, "sensing.pixel_noise_px", f.sensing.pixel_noise_px);
    if let Some(v) = f.sensing.offline_pixel_noise_px {
        non_negative(errs, "sensing.offline_pixel_noise_px", v);
    }
    if let Some(e) = &f.expect {
        if let Some(s) = &e.status {
            if !crate::outcome::Status::NAMES.contains(&s.as_str()) {
                errs.push(fe(
                    "expect.status",
                    format!(
                        "unknown status `{s}`; one of {}",
                        crate::outcome::Status::NAMES.join(", ")
                    ),
                ));
            }
        }
        for (name, v) in [
            ("expect.translation_norm_mm", e.translation_norm_mm),
            ("expect.rotation_angle_deg", e.rotation_angle_deg),
            ("expect.max_tracking_px", e.max_tracking_px),
        ] {
            if let Some(v) = v {
                positive(errs, name, v);
            }
        }
    }
}

fn check_render(r: &RenderSpec, errs: &mut Vec<FieldError>) {
    for (name, v) in [
        ("render.dot_radius_m", r.dot_radius_m),
        ("render.board_margin_m", r.board_margin_m),
    ] {
        if let Some(v) = v {
            let ok = if name.ends_with("margin_m") {
                v.is_finite() && v >= 0.0
            } else {
                v.is_finite() && v > 0.0
            };
            if !ok {
                errs.push(fe(
                    name,
                    format!(
                        "must be a finite length {} 0, got {v}",
                        if name.ends_with("margin_m") {
                            "≥"
                        } else {
                            ">"
                        }
                    ),
                ));
            }
        }
    }
    for (name, c) in [
        ("render.board_colour", r.board_colour),
        ("render.dot_colour", r.dot_colour),
        ("render.marker_colour", r.marker_colour),
        ("render.background", r.background),
    ] {
        if !c.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)) {
            errs.push(fe(
                name,
                format!("each channel must be in [0, 1] (linear RGB), got {c:?}"),
            ));
        }
    }
    if let Some(l) = r.light_direction {
        if !l.iter().all(|v| v.is_finite()) || l.iter().all(|v| *v == 0.0) {
            errs.push(fe(
                "render.light_direction",
                format!("must be a finite non-zero vector, got {l:?}"),
            ));
        }
    }
    for (name, v) in [
        ("render.ambient", r.ambient),
        ("render.diffuse", r.diffuse),
        ("render.image_noise_levels", r.image_noise_levels),
        ("render.specular", r.specular),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            errs.push(fe(name, format!("must be a finite number ≥ 0, got {v}")));
        }
    }
    if !(r.shininess.is_finite() && r.shininess >= 1.0) {
        errs.push(fe(
            "render.shininess",
            format!("must be a finite exponent ≥ 1, got {}", r.shininess),
        ));
    }
    if !(r.near_m.is_finite() && r.near_m > 0.0) {
        errs.push(fe(
            "render.near_m",
            format!("must be a positive finite distance, got {}", r.near_m),
        ));
    } else if !(r.far_m.is_finite() && r.far_m > r.near_m) {
        errs.push(fe(
            "render.far_m",
            format!(
                "must be finite and exceed render.near_m = {}, got {}",
                r.near_m, r.far_m
            ),
        ));
    }
}
