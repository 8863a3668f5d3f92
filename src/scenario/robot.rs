//! Validation of robot scenarios (`platform = "robot"`): the URDF chain, the camera
//! mount, the target's pose in W, and the joint configurations (by inverse kinematics)
//! of the end-effector poses `[poses]` gives in W (thesis §6.2, RPY degrees).

use std::path::Path;

use nalgebra::Isometry3;

use super::file::{PoseSpec, ScenarioFile};
use super::{check_frame_pose, fe, pose_of, FieldError};
use crate::coaxial::CoaxialTarget;
use crate::robot::{
    solve_ik, CameraBody, CollisionModel, DlsSettings, JointVector, Kinematics, LoadOptions,
    PackagePaths, PlanCheckSettings, RobotConfig, RobotModel, UrdfError,
};

/// A checked robot setup.
#[derive(Debug, Clone)]
pub struct RobotScenario {
    pub config: RobotConfig,
    pub q_initial: JointVector,
    pub q_goal: JointVector,
    pub q_auxiliary: Option<JointVector>,
    /// Whether the planned path is checked in joint space before the arm moves, and
    /// with which margins.
    pub plan_check: Option<PlanCheckSettings>,
    /// The bodies the check keeps apart (with the plan check).
    pub collision: Option<CollisionModel>,
    /// End-effector poses in W.
    pub world_from_initial_tip: Isometry3<f64>,
    pub world_from_goal_tip: Isometry3<f64>,
}

/// Camera poses w.r.t. the target of the three views, and the robot setup.
pub struct CheckedRobot {
    pub robot: RobotScenario,
    pub target_from_initial: Isometry3<f64>,
    pub target_from_goal: Isometry3<f64>,
    pub target_from_auxiliary: Option<Isometry3<f64>>,
}

/// `points` and `coaxial` are the target's (for its collision body).
pub fn check_robot(
    f: &ScenarioFile,
    path: &Path,
    points: &[nalgebra::Point3<f64>],
    coaxial: Option<&CoaxialTarget>,
    errs: &mut Vec<FieldError>,
) -> Option<CheckedRobot> {
    let errors_before = errs.len();
    let Some(spec) = &f.robot else {
        errs.push(fe(
            "robot",
            "missing: `platform = \"robot\"` needs a [robot] table".into(),
        ));
        return None;
    };
    let Some(target_pose) = &f.target.pose_in_world else {
        errs.push(fe(
            "target.pose_in_world",
            "missing: robot scenarios place the target in W".into(),
        ));
        return None;
    };
    // Frames in W are written by position and Euler angles; a view, as an end-effector
    // pose E in W, or as a look-at of the camera in W.
    let mut frames_ok = check_frame_pose(target_pose, "target.pose_in_world", errs).is_some();
    if let Some(m) = &spec.camera_mount {
        frames_ok &= check_frame_pose(m, "robot.camera_mount", errs).is_some();
    }
    for (field, p) in [
        ("poses.initial", Some(&f.poses.initial)),
        ("poses.goal", Some(&f.poses.goal)),
        ("poses.auxiliary", f.poses.auxiliary.as_ref()),
    ] {
        if let Some(p) = p {
            frames_ok &= super::check_pose(p, field, errs).is_some();
        }
    }
    if !frames_ok {
        return None;
    }
    let positive = |errs: &mut Vec<FieldError>, field: &str, v: f64| {
        let ok = v.is_finite() && v > 0.0;
        if !ok {
            errs.push(fe(
                field,
                format!("must be a positive finite number, got {v}"),
            ));
        }
        ok
    };
    let mut ok = positive(errs, "robot.pd_rate_hz", spec.pd_rate_hz)
        & positive(errs, "robot.physics_rate_hz", spec.physics_rate_hz)
        & positive(errs, "robot.bandwidth_hz", spec.bandwidth_hz)
        & positive(errs, "robot.damping_ratio", spec.damping_ratio)
        & positive(errs, "robot.min_singular_value", spec.min_singular_value)
        & positive(errs, "robot.torque_saturation_s", spec.torque_saturation_s);
    if !(1..=64).contains(&spec.solver_substeps) {
        errs.push(fe(
            "robot.solver_substeps",
            format!("must be between 1 and 64, got {}", spec.solver_substeps),
        ));
        ok = false;
    }
    let pc = &spec.plan_check;
    for (field, v) in [
        ("robot.plan_check.speed_factor", pc.speed_factor),
        ("robot.plan_check.torque_factor", pc.torque_factor),
        (
            "robot.plan_check.max_position_error_mm",
            pc.max_position_error_mm,
        ),
        (
            "robot.plan_check.max_rotation_error_deg",
            pc.max_rotation_error_deg,
        ),
    ] {
        ok &= positive(errs, field, v);
    }
    if let Some(v) = pc.min_singular_value {
        ok &= positive(errs, "robot.plan_check.min_singular_value", v);
    }
    if !spec.camera_body_m.iter().all(|v| v.is_finite() && *v > 0.0) {
        errs.push(fe(
            "robot.camera_body_m",
            format!(
                "sizes must be positive finite lengths (m), got {:?}",
                spec.camera_body_m
            ),
        ));
        ok = false;
    }
    for (field, v) in [
        ("robot.limit_tolerance_deg", spec.limit_tolerance_deg),
        ("robot.limit_tolerance_mm", spec.limit_tolerance_mm),
        ("robot.plan_check.limit_margin_deg", pc.limit_margin_deg),
        ("robot.plan_check.clearance_mm", pc.clearance_mm),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            errs.push(fe(field, "must be ≥ 0".into()));
            ok = false;
        }
    }
    if !(spec.settle_s.is_finite() && spec.settle_s >= 0.0) {
        errs.push(fe("robot.settle_s", "must be ≥ 0".into()));
        ok = false;
    }
    for (i, a) in spec.armature.iter().flatten().enumerate() {
        if !(a.is_finite() && *a > 0.0) {
            errs.push(fe(
                &format!("robot.armature[{i}]"),
                format!("must be a positive inertia (kg m²), got {a}"),
            ));
            ok = false;
        }
    }
    if ok {
        if spec.physics_rate_hz < 1000.0 {
            errs.push(fe(
                "robot.physics_rate_hz",
                format!(
                    "{} Hz: the physics must step at ≥ 1000 Hz",
                    spec.physics_rate_hz
                ),
            ));
            ok = false;
        }
        // The PD samples every n-th physics step; the visual steps are scheduled on the
        // physics clock (a rate that does not divide it takes 17, 17, 16, … steps).
        let ratio = spec.physics_rate_hz / spec.pd_rate_hz;
        if (ratio - ratio.round()).abs() > 1e-9 || ratio < 1.0 {
            errs.push(fe(
                "robot.pd_rate_hz",
                format!(
                    "{} Hz must divide robot.physics_rate_hz = {} Hz",
                    spec.pd_rate_hz, spec.physics_rate_hz
                ),
            ));
            ok = false;
        }
        if f.control.rate_hz > spec.physics_rate_hz {
            errs.push(fe(
                "control.rate_hz",
                format!(
                    "{} Hz is faster than robot.physics_rate_hz = {} Hz",
                    f.control.rate_hz, spec.physics_rate_hz
                ),
            ));
            ok = false;
        }
    }
    for (field, v) in [
        ("robot.link_density_kg_m3", spec.link_density_kg_m3),
        ("robot.default_effort_nm", spec.default_effort_nm),
    ] {
        ok &= positive(errs, field, v);
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut packages = PackagePaths::default();
    for (name, folder) in &spec.package_paths {
        let folder = dir.join(folder);
        if !folder.is_dir() {
            errs.push(fe(
                &format!("robot.package_paths.{name}"),
                format!("{} is not a folder", folder.display()),
            ));
            ok = false;
        }
        packages.packages.insert(name.clone(), folder);
    }
    if let Some(value) = std::env::var_os("ROS_PACKAGE_PATH") {
        packages.search = PackagePaths::split_search_path(&value.to_string_lossy());
    }
    let options = LoadOptions {
        hold_joints: spec.hold_joints.clone(),
        packages,
        link_masses: spec.link_masses.clone(),
        density_kg_m3: spec.link_density_kg_m3,
        default_effort_nm: spec.default_effort_nm,
    };
    let urdf_path = dir.join(&spec.urdf);
    let model = match RobotModel::load_with(&urdf_path, &spec.base_link, &spec.tip_link, &options) {
        Ok(m) => m,
        Err(UrdfError::Setting {
            file,
            setting,
            reason,
        }) => {
            errs.push(fe(
                &format!("robot.{setting}"),
                format!("{}: {reason}", file.display()),
            ));
            return None;
        }
        Err(e) => {
            errs.push(fe("robot.urdf", e.to_string()));
            return None;
        }
    };
    let tip_from_camera = match (&spec.camera_link, &spec.camera_mount) {
        (Some(_), Some(_)) => {
            errs.push(fe(
                "robot",
                "give either `camera_link` or `camera_mount`, not both".into(),
            ));
            return None;
        }
        (None, None) => {
            errs.push(fe(
                "robot",
                "missing `camera_link` (or `camera_mount`)".into(),
            ));
            return None;
        }
        (None, Some(m)) => pose_of(m),
        (Some(link), None) => match model.tip_from_fixed_link(link) {
            Some(t) => t,
            None => {
                errs.push(fe(
                    "robot.camera_link",
                    format!(
                        "{}: <link name=\"{link}\"> is not rigidly attached to the tip link `{}`",
                        urdf_path.display(),
                        spec.tip_link
                    ),
                ));
                return None;
            }
        },
    };
    // Per-joint lists: one value per chain joint.
    let n = model.joints.len();
    let chain = format!(
        "the {n} joints of the chain {} → {} ({})",
        spec.base_link,
        spec.tip_link,
        model
            .joints
            .iter()
            .map(|j| j.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut per_joint = |field: &str, v: Option<&Vec<f64>>| -> Result<Option<JointVector>, ()> {
        let Some(v) = v else { return Ok(None) };
        if v.len() != n {
            errs.push(fe(
                &format!("robot.{field}"),
                format!("{} values for {chain}", v.len()),
            ));
            return Err(());
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            errs.push(fe(
                &format!("robot.{field}[{i}]"),
                format!("must be finite, got {}", v[i]),
            ));
            return Err(());
        }
        Ok(Some(JointVector::from_row_slice(v)))
    };
    let armature = per_joint("armature", spec.armature.as_ref());
    let kp = per_joint("kp", spec.kp.as_ref());
    let kd = per_joint("kd", spec.kd.as_ref());
    let guess = per_joint("joint_guess_deg", spec.joint_guess_deg.as_ref());
    let (Ok(armature), Ok(kp), Ok(kd), Ok(guess)) = (armature, kp, kd, guess) else {
        return None;
    };
    let armature = match armature {
        Some(a) => a,
        None if n == 6 => JointVector::from_row_slice(&super::file::DEFAULT_ARMATURE_6),
        None => {
            errs.push(fe(
                "robot.armature",
                format!(
                    "missing: the default is for six joints; give the reflected motor inertia (kg m², kg for a prismatic joint) of each of {chain}"
                ),
            ));
            return None;
        }
    };
    // The guess in SI: degrees → rad for revolute joints, metres as given.
    let guess = guess.map(|g| {
        JointVector::from_iterator(
            n,
            g.iter()
                .zip(&model.joints)
                .map(|(v, j)| v / j.kind.file_unit().1),
        )
    });
    if !ok {
        return None;
    }
    let kin = Kinematics::new(&model);
    let guess = guess.unwrap_or_else(|| JointVector::zeros(n));
    let world_from_target = pose_of(target_pose);
    let mut solve =
        |field: &str, tip: &Isometry3<f64>, seed: &JointVector| -> Option<JointVector> {
            match solve_ik(&model, &kin, tip, seed) {
                Ok(q) => Some(q),
                Err(e) => {
                    errs.push(fe(field, format!("end-effector pose {e}")));
                    None
                }
            }
        };
    // A look-at places the camera in W; the hand-eye transform gives E.
    let tip_of = |p: &PoseSpec| -> Isometry3<f64> {
        match &p.look_at {
            Some(_) => pose_of(p) * tip_from_camera.inverse(),
            None => pose_of(p),
        }
    };
    let wi = tip_of(&f.poses.initial);
    let wg = tip_of(&f.poses.goal);
    let wa = f.poses.auxiliary.as_ref().map(tip_of);
    let qi = solve("poses.initial", &wi, &guess);
    let seed = qi.clone().unwrap_or(guess);
    let qg = solve("poses.goal", &wg, &seed);
    let qa = wa.map(|w| solve("poses.auxiliary", &w, qg.as_ref().unwrap_or(&seed)));
    let (qi, qg) = (qi?, qg?);
    let qa = match qa {
        Some(None) => return None,
        Some(Some(q)) => Some(q),
        None => None,
    };
    let cam = |w: &Isometry3<f64>| world_from_target.inverse() * w * tip_from_camera;
    let config = RobotConfig {
        tip_from_camera,
        world_from_target,
        armature,
        kp,
        kd,
        bandwidth_hz: spec.bandwidth_hz,
        damping_ratio: spec.damping_ratio,
        pd_rate_hz: spec.pd_rate_hz,
        physics_rate_hz: spec.physics_rate_hz,
        solver_substeps: spec.solver_substeps as usize,
        dls: DlsSettings::default(),
        min_singular_value: spec.min_singular_value,
        limit_tolerance: spec.limit_tolerance_deg.to_radians(),
        limit_tolerance_m: spec.limit_tolerance_mm / 1000.0,
        torque_saturation_s: spec.torque_saturation_s,
        settle_s: spec.settle_s,
        stop_at_speed_limit: f.control.on_limit == crate::control::OnLimit::Stop,
        model,
    };
    let plan_check = pc.enabled.then(|| PlanCheckSettings {
        limit_margin: config.limit_tolerance + pc.limit_margin_deg.to_radians(),
        limit_margin_m: config.limit_tolerance_m + pc.limit_margin_deg / 1000.0,
        min_singular_value: pc.min_singular_value.unwrap_or(config.min_singular_value),
        speed_factor: pc.speed_factor,
        torque_factor: pc.torque_factor,
        max_position_error_m: pc.max_position_error_mm / 1000.0,
        max_rotation_error_rad: pc.max_rotation_error_deg.to_radians(),
        clearance_m: pc.clearance_mm / 1000.0,
    });
    let link_names: Vec<&str> = config
        .model
        .urdf
        .links
        .iter()
        .map(|l| l.name.as_str())
        .collect();
    let mut workcell = super::workcell::obstacles(&spec.obstacles, &link_names, errs);
    if errs.len() > errors_before {
        return None;
    }
    workcell.extend(super::workcell::target_body(
        f,
        points,
        coaxial,
        &world_from_target,
    ));
    let collision = plan_check.as_ref().map(|settings| {
        let camera = match &spec.camera_link {
            Some(link)
                if config
                    .model
                    .urdf
                    .links
                    .iter()
                    .any(|l| &l.name == link && !l.collision.is_empty()) =>
            {
                CameraBody::Link(link.clone())
            }
            _ => CameraBody::Box {
                tip_from_camera,
                size_m: spec.camera_body_m,
            },
        };
        // The configurations the arm rests in before the plan runs (and the model's own
        // rest, q = 0): a pair touching there is the model's, not the plan's.
        let home = JointVector::zeros(n);
        let mut rest = vec![("home (q = 0)", &home), ("goal", &qg), ("initial", &qi)];
        if let Some(qa) = &qa {
            rest.push(("auxiliary", qa));
        }
        CollisionModel::new(
            &config.model,
            &camera,
            workcell,
            &rest,
            settings.clearance_m,
        )
    });
    Some(CheckedRobot {
        target_from_initial: cam(&wi),
        target_from_goal: cam(&wg),
        target_from_auxiliary: wa.map(|w| cam(&w)),
        robot: RobotScenario {
            config,
            q_initial: qi,
            q_goal: qg,
            q_auxiliary: qa,
            plan_check,
            collision,
            world_from_initial_tip: wi,
            world_from_goal_tip: wg,
        },
    })
}
