//! The thesis' robot experiments (§6.2) as regression tests on the final end-effector
//! pose error (6.6)–(6.7): |e_p| < 1 mm and |e_a| < 0.1° per axis, projected and rendered
//! sensing, and the placement of their targets.

mod common;

use std::path::PathBuf;

use servocell::outcome::Status;
use servocell::scenario::Scenario;
use servocell::servo::{run, RunOptions};

fn scenario(name: &str) -> PathBuf {
    common::scenario_path(&format!("{name}.toml"))
}

fn check(name: &str) {
    let s = Scenario::load(&scenario(name)).unwrap_or_else(|e| panic!("{e}"));
    check_scenario(name, &s);
}

fn check_scenario(name: &str, s: &Scenario) {
    let out = run(s, &RunOptions::default());
    let sm = &out.summary;
    let e = &sm.final_error;
    println!(
        "{name}: {} ({}) e_p = {:?} mm, e_a = {:?} deg, tracking {:?}",
        sm.status.name(),
        sm.status_detail,
        e.translation_mm,
        e.rotation_deg,
        sm.robot.as_ref().map(|r| &r.max_error_deg)
    );
    assert_eq!(sm.status, Status::Converged, "{name}: {}", sm.status_detail);
    assert_eq!(e.euler, "rpy");
    for k in 0..3 {
        assert!(
            e.translation_mm[k].abs() < 1.0,
            "{name}: e_p = {:?} mm",
            e.translation_mm
        );
        assert!(
            e.rotation_deg[k].abs() < 0.1,
            "{name}: e_a = {:?} deg",
            e.rotation_deg
        );
    }
}

#[test]
fn exp00_no_planning() {
    check("robot_exp00_no_planning");
}
#[test]
fn exp01() {
    check("robot_exp01");
}
#[test]
fn exp02() {
    check("robot_exp02");
}
/// exp02 with the physics at 1 kHz, a rate the 60 Hz loop does not divide (each period
/// takes 17, 17, 16, … steps): the same task within the same tolerances.
#[test]
fn exp02_with_the_physics_at_1_khz() {
    let path = scenario("robot_exp02");
    let text = std::fs::read_to_string(&path).unwrap();
    let anchor = "tip_link = \"flange\"\n";
    assert!(text.contains(anchor), "robot_exp02 layout changed");
    let text = text.replace(anchor, &format!("{anchor}physics_rate_hz = 1000\n"));
    let s = Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"));
    check_scenario("exp02 at 1 kHz", &s);
}

#[test]
fn exp03() {
    check("robot_exp03");
}
#[test]
fn exp04() {
    check("robot_exp04");
}
#[test]
fn exp05() {
    check("robot_exp05");
}
#[test]
fn exp06() {
    check("robot_exp06");
}
#[test]
fn exp07() {
    check("robot_exp07");
}
#[test]
fn exp08() {
    check("robot_exp08");
}
#[test]
fn exp09() {
    check("robot_exp09");
}
#[test]
fn exp10() {
    check("robot_exp10");
}
#[test]
fn calib_00() {
    check("robot_calib_00");
}
#[test]
fn calib_10() {
    check("robot_calib_10");
}
#[test]
fn calib_20() {
    check("robot_calib_20");
}
#[test]
fn calib_30() {
    check("robot_calib_30");
}
#[test]
fn calib_40() {
    check("robot_calib_40");
}

/// The shipped published arms (assets/robots/README.md), projected sensing.
#[test]
fn ur5e_projected() {
    check("robot_ur5e_projected");
}
#[test]
fn irb2400_projected() {
    check("robot_irb2400_projected");
}

/// The seven-joint Panda: damped least squares with the null space used for joint-limit
/// avoidance and manipulability; it converges.
#[test]
fn panda_seven_joints_projected() {
    let s = Scenario::load(&scenario("robot_panda_projected")).unwrap_or_else(|e| panic!("{e}"));
    let robot = s.robot.as_ref().expect("a robot scenario");
    assert_eq!(robot.config.model.joints.len(), 7);
    check_scenario("robot_panda_projected", &s);
}

/// A seven-joint chain whose first joint is prismatic (the KR 16 on a linear track): the
/// track moves, and the run converges.
#[test]
fn a_prismatic_joint_on_the_chain_converges() {
    let path = common::root().join("tests/data/kr16_on_track.toml");
    let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&s, &RunOptions::default());
    assert_eq!(
        out.summary.status,
        Status::Converged,
        "{}",
        out.summary.status_detail
    );
    assert!(out.summary.final_error.translation_norm_mm < 1.0);
    let track: Vec<f64> = out
        .trace
        .iter()
        .filter_map(|r| r.joints.as_ref().map(|j| j.q[0]))
        .collect();
    let moved = track
        .iter()
        .fold(0.0f64, |m, q| m.max((q - track[0]).abs()));
    assert!(moved > 0.01, "the track moved {moved} m");
}

/// Experiment I with its goal as printed (t_y = +0.6, `tests/data/`): the goal is reachable
/// only with the elbow below the shoulder–wrist line, the initial pose only above it, so
/// the servo would drive the wrist into A5's limit (docs/results.md, "Target placement and
/// lost numbers"). The plan checked in joint space finds it before the arm moves: as A5
/// nears its limit the flange (`link_6`) folds onto the forearm (`link_4`) and comes
/// within the 10 mm clearance (at 5.15 s, A5 5.2° from its limit; A5's limit margin
/// is reached at 5.3 s). The run ends
/// `plan_infeasible` at t = 0, naming the pair, the time along the plan and the distance,
/// and the summary's `plan.joint_check` reports every variant tried.
#[test]
fn a_plan_into_a_joint_limit_is_rejected_before_the_arm_moves() {
    let path = common::root().join("tests/data/robot_exp01_as_printed.toml");
    let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&s, &RunOptions::default());
    let sm = &out.summary;
    assert_eq!(sm.status, Status::PlanInfeasible, "{}", sm.status_detail);
    assert!(
        sm.status_detail
            .contains("collision of link `link_4` and link `link_6`")
            && sm.status_detail.contains("along the plan")
            && sm.status_detail.contains("mm"),
        "{}",
        sm.status_detail
    );
    assert_eq!(sm.steps, 0, "no control step ran");
    assert!(out.trace.is_empty());
    let checks = &sm.plan.joint_check;
    assert!(!checks.is_empty());
    for c in checks {
        assert!(!c.feasible, "{c:?}");
        let v = c.violation.as_ref().expect("a violation");
        assert!(v.time_s > 0.0 && v.time_s < 10.0, "{v:?}");
    }
    // A5 is within 8° of its limit when the wrist meets the forearm (5.2°).
    assert!(checks[0].min_limit_distance_deg < 8.0, "{:?}", checks[0]);
    let expect = s.file.expect.as_ref().expect("[expect] in the fixture");
    assert_eq!(expect.check(sm), Ok(()));
}

/// Experiment III asking for 18.6° of clearance to every joint limit beyond the run's
/// 0.5° (`[robot] plan_check = { limit_margin_deg = 18.6 }`): the planner's original helix comes to
/// 19.1° of a limit and is rejected before the arm moves; the convexity flip, which the
/// field of view also allows, keeps 19.5° and is taken; the run converges on it.
#[test]
fn an_infeasible_variant_is_rejected_and_the_next_feasible_one_taken() {
    let path = scenario("robot_exp03");
    let text = std::fs::read_to_string(&path).unwrap();
    let anchor = "tip_link = \"flange\"\n";
    assert!(text.contains(anchor), "robot_exp03 layout changed");
    let text = text.replace(
        anchor,
        &format!("{anchor}plan_check = {{ limit_margin_deg = 18.6 }}\n"),
    );
    let s = Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&s, &RunOptions::default());
    let sm = &out.summary;
    assert_eq!(sm.status, Status::Converged, "{}", sm.status_detail);
    assert!(sm.final_error.translation_norm_mm < 1.0);
    let checks = &sm.plan.joint_check;
    assert_eq!(checks.len(), 2, "{checks:?}");
    assert_eq!(checks[0].variant, "original");
    assert!(!checks[0].feasible);
    let v = checks[0].violation.as_ref().expect("a violation");
    assert_eq!(v.kind, "joint_limit");
    assert!(v.joint.is_some(), "{v:?}");
    assert!(checks[1].feasible, "{:?}", checks[1]);
    assert_eq!(sm.plan.variant, checks[1].variant);
    assert!(sm.plan.reason.contains("infeasible"), "{}", sm.plan.reason);
    assert!(checks[1].min_limit_distance_deg > 19.1);
}

/// The same without the check (`[robot] plan_check = false`): the servo drives the wrist
/// into A5's limit; the run ends `joint_limit`, naming the joint, its reference and its
/// range.
#[test]
fn a_run_into_a_joint_limit_ends_joint_limit_naming_the_joint() {
    let path = common::root().join("tests/data/robot_exp01_as_printed.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let anchor = "camera_link = \"camera_link\"\n";
    assert!(text.contains(anchor), "fixture layout changed");
    let text = text.replace(anchor, &format!("{anchor}plan_check = false\n"));
    let s = Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"));
    let sm = run(&s, &RunOptions::default()).summary;
    assert_eq!(sm.status, Status::JointLimit, "{}", sm.status_detail);
    assert!(
        sm.status_detail.contains("`joint_a5`") && sm.status_detail.contains("[-130.0°, 130.0°]"),
        "{}",
        sm.status_detail
    );
    // The fault's time is the loop's, as the summary's: not the arm's own clock, which
    // also counts the moves to the off-line views.
    let t: f64 = sm.status_detail.rsplit("at t = ").next().unwrap()[..5]
        .parse()
        .unwrap_or_else(|e| panic!("{e}: {}", sm.status_detail));
    assert!(
        (t - sm.sim_time_s).abs() < 0.05,
        "fault at {t} s, run ended at {} s",
        sm.sim_time_s
    );
}

/// Experiment V with `[robot] min_singular_value = 0.26`: the arm's smallest singular
/// value along the run is 0.253 (with 0.28 the run ends at its start: 0.278 at the initial
/// view), so it stops 2.1 s in as `kinematic_singularity`, with the value, the bound and
/// the time.
#[test]
fn a_run_below_the_singularity_bound_ends_kinematic_singularity() {
    let path = scenario("robot_exp05");
    let text = std::fs::read_to_string(&path).unwrap();
    let anchor = "tip_link = \"flange\"\n";
    assert!(text.contains(anchor), "robot_exp05 layout changed");
    // The run's fault, not the plan check's.
    let text = text.replace(
        anchor,
        &format!("{anchor}min_singular_value = 0.26\nplan_check = false\n"),
    );
    let s = Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"));
    let sm = run(&s, &RunOptions::default()).summary;
    assert_eq!(
        sm.status,
        Status::KinematicSingularity,
        "{}",
        sm.status_detail
    );
    assert!(
        sm.sim_time_s > 1.0,
        "{}: {} s",
        sm.status_detail,
        sm.sim_time_s
    );
    assert!(
        sm.status_detail.contains("< 2.6e-1"),
        "{}",
        sm.status_detail
    );
}

/// Experiment V on a copy of the arm whose A2 may give 400 N m: holding the goal view
/// against gravity takes 460 N m, so the move to the goal saturates A2 and the run ends
/// `torque_limit`, naming the joint and its effort limit.
#[test]
fn a_run_past_an_effort_limit_ends_torque_limit() {
    let urdf_path = common::root().join("assets/robots/kr16.urdf");
    let urdf = std::fs::read_to_string(&urdf_path).unwrap();
    let a2 = urdf.find("name=\"joint_a2\"").unwrap();
    let effort = a2 + urdf[a2..].find("effort=\"2500\"").unwrap();
    let mut weak = urdf.clone();
    weak.replace_range(effort..effort + "effort=\"2500\"".len(), "effort=\"400\"");
    let weak_path =
        std::env::temp_dir().join(format!("servocell-weak-a2-{}.urdf", std::process::id()));
    std::fs::write(&weak_path, weak).unwrap();
    let path = scenario("robot_exp05");
    let text = std::fs::read_to_string(&path).unwrap().replace(
        "\"../assets/robots/kr16.urdf\"",
        &format!("{:?}", weak_path.to_str().unwrap()),
    );
    let s = Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"));
    let sm = run(&s, &RunOptions::default()).summary;
    std::fs::remove_file(&weak_path).ok();
    assert_eq!(sm.status, Status::TorqueLimit, "{}", sm.status_detail);
    assert!(
        sm.status_detail
            .contains("`joint_a2` held its effort limit 400 N m"),
        "{}",
        sm.status_detail
    );
}

#[test]
fn unreachable_goal_is_refused_with_the_field_and_the_reason() {
    unreachable_goal_is_refused("robot_exp01");
}

/// Also for a coaxial target, with that reason alone (no view is tested from a pose the
/// arm cannot take).
#[test]
fn unreachable_goal_of_a_coaxial_target_is_refused_with_the_field_and_the_reason() {
    let err = unreachable_goal_is_refused("robot_coaxial_axis_target");
    assert!(!err.contains("cannot be measured"), "{err}");
}

fn unreachable_goal_is_refused(name: &str) -> String {
    let path = scenario(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let goal = text.find("[poses.goal]").unwrap();
    let mut bad = text.clone();
    let line_start = goal + text[goal..].find("position_m").unwrap();
    let line_end = line_start + text[line_start..].find('\n').unwrap();
    bad.replace_range(line_start..line_end, "position_m = [-3.0, 0.0, 1.0]");
    let err = Scenario::from_toml(&bad, &path).unwrap_err().to_string();
    assert!(
        err.contains("poses.goal") && err.contains("unreachable"),
        "{err}"
    );
    err
}

/// The root cause of the §6.2.4 divergence at 20–40 % (docs/results.md, "Coarse
/// calibration"): with the table's K the measured normalized points are an affine
/// distortion of the true ones, so they disagree with the motion the encoders predict; a
/// depth filter that trusts its motion model explains the disagreement by the depths and
/// one estimate runs to `depth.max_depth` (1000 m): the translational columns of (4.21)
/// vanish and the commanded speed explodes. `[depth] model_check = false` is that filter.
#[test]
fn calib_40_without_the_model_check_diverges() {
    let path = scenario("robot_calib_40");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(!text.contains("[depth]"), "calib_40 layout changed");
    let unchecked = text.replace("[planner]", "[depth]\nmodel_check = false\n\n[planner]");
    let s = Scenario::from_toml(&unchecked, &path).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&s, &RunOptions::default());
    assert_eq!(
        out.summary.status,
        Status::Diverged,
        "{}",
        out.summary.status_detail
    );
    // The criterion: a depth estimate ran to the filter's bound (depth.max_depth).
    assert!(
        out.summary.status_detail.contains("depth.max_depth"),
        "{}",
        out.summary.status_detail
    );
    // The estimates of d_i and the target's size mean nothing there: null, with why.
    let depth = &out.summary.depth;
    assert!(depth.scale_estimate.is_nan() && depth.target_size_estimate_m.is_nan());
    assert!(depth
        .estimates_withheld
        .as_deref()
        .unwrap()
        .contains("diverged"));
}

/// The shipped calib_40 runs the default adaptive filter: its model check finds the
/// motion model off by tens of percent of the image motion and withholds the depth
/// correction (after the first periods), while with the calibrated K (calib_00) it
/// finds no model error and corrects the depths throughout (the scale of the
/// reconstruction is then recovered).
#[test]
fn the_model_check_sees_the_calibration_error() {
    let summary = |name: &str| {
        let s = Scenario::load(&scenario(name)).unwrap_or_else(|e| panic!("{e}"));
        assert!(s.depth().adaptive && s.depth().model_check, "{name}");
        run(&s, &RunOptions::default()).summary
    };
    let off = summary("robot_calib_40");
    let d = &off.depth;
    assert!(d.model_error > 0.2, "calib_40: ε = {}", d.model_error);
    assert!(
        d.correction_withheld_s > 0.95 * off.sim_time_s,
        "calib_40: withheld {} s of {} s",
        d.correction_withheld_s,
        off.sim_time_s
    );
    let good = summary("robot_calib_00");
    let d = &good.depth;
    assert_eq!(d.model_error, 0.0, "calib_00");
    assert!(
        d.correction_withheld_s < 0.05 * good.sim_time_s,
        "calib_00: withheld {} s of {} s",
        d.correction_withheld_s,
        good.sim_time_s
    );
    assert!(
        d.scale_error_percent.abs() < 1.0,
        "calib_00: scale error {} %",
        d.scale_error_percent
    );
}

/// Frames of §6.2 (docs/results.md): with W = the arm's base turned 180° about z (URDF
/// link `world`) and E = KUKA's flange frame, x out of the flange (link `flange`), every
/// end-effector pose the thesis prints (§6.2.1–§6.2.4, 22 poses, as printed, before any
/// re-aiming) is reachable within the joint limits; with E = the ROS tool0 (z out of the
/// flange) three initial poses are not, and with W = the base frame the A1 range (±185°)
/// is centred behind the poses.
#[test]
fn every_thesis_pose_is_reachable_in_w_and_the_kuka_flange_frame() {
    use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion};
    use servocell::geometry::euler::EulerConvention;
    use servocell::robot::{solve_ik, JointVector, Kinematics, RobotModel};
    #[rustfmt::skip]
    let poses: [[f64; 6]; 22] = [
        [-0.9, -0.4, 0.9, -89.4, 17.8, 34.3], [-0.9, -0.4, 0.8, -95.1, 18.79, 48.58],
        [-0.8, -0.16, 0.62, -112.0, 30.0, 0.0], [-1.2, 0.6, 0.8, -37.0, -31.5, 40.0],
        [-0.8, -0.3, 1.2, -91.7, 23.0, 83.0], [-0.65, -0.55, 0.9, -68.8, 34.4, 51.6],
        [-0.67, -0.5, 0.6, -91.7, 23.0, 83.1], [-0.8, -0.3, 0.9, -68.8, 22.9, 54.4],
        [-0.8, -0.1, 0.4, -137.5, 33.2, -5.7], [-1.2, 0.6, 0.8, -37.0, -31.5, 65.9],
        [-0.8, -0.3, 1.2, -91.7, 22.9, 83.1], [-0.8, 0.3, 1.2, -80.2, 29.9, 68.8],
        [-0.8, -0.16, 0.4, -137.5, 35.5, -17.2], [-0.67, -0.5, 0.6, -68.75, 22.9, 54.4],
        [-0.65, -0.55, 1.15, -68.75, 34.4, 45.8], [-0.65, -0.55, 0.7, -68.7, 28.6, 45.8],
        [-0.8, -0.16, 0.62, -112.97, 28.65, 0.0], [-0.9, -0.4, 0.8, -95.11, 18.79, 48.59],
        [-0.8, -0.16, 0.45, -130.0, 31.5, -5.7], [-0.65, -0.55, 0.7, -68.7, 34.3, 45.8],
        [-0.8, -0.16, 0.62, -112.9, 29.79, 0.0], [-0.67, -0.5, 0.6, -68.7, 22.9, 54.4],
    ];
    let urdf = common::root().join("assets/robots/kr16.urdf");
    let reachable = |tip: &str| -> Vec<bool> {
        let model = RobotModel::load(&urdf, "world", tip).unwrap();
        let kin = Kinematics::new(&model);
        poses
            .iter()
            .map(|p| {
                let r = EulerConvention::Rpy.to_matrix([
                    p[3].to_radians(),
                    p[4].to_radians(),
                    p[5].to_radians(),
                ]);
                let pose = Isometry3::from_parts(
                    Translation3::new(p[0], p[1], p[2]),
                    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
                );
                solve_ik(&model, &kin, &pose, &JointVector::zeros(6)).is_ok()
            })
            .collect()
    };
    let flange = reachable("flange");
    assert!(flange.iter().all(|&ok| ok), "{flange:?}");
    let tool0 = reachable("tool0");
    assert_eq!(tool0.iter().filter(|&&ok| !ok).count(), 3, "{tool0:?}");
}

/// A §6.2 scenario with the loop closed on rendered images (the arm's camera drawn by
/// wgpu, measured by the vision pipeline): the same bounds as projected.
fn check_rendered(name: &str) {
    let path = scenario(name);
    let mut s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    s.file.sensing.kind = servocell::sensing::SensingKind::Rendered;
    let s = Scenario::from_file(s.file, &path).unwrap_or_else(|e| panic!("{e}"));
    check_scenario(&format!("{name} (rendered)"), &s);
}
#[test]
fn exp00_no_planning_on_rendered_images() {
    check_rendered("robot_exp00_no_planning");
}
#[test]
fn exp01_on_rendered_images() {
    check_rendered("robot_exp01");
}
#[test]
fn exp02_on_rendered_images() {
    check_rendered("robot_exp02");
}
#[test]
fn exp03_on_rendered_images() {
    check_rendered("robot_exp03");
}
#[test]
fn exp04_on_rendered_images() {
    check_rendered("robot_exp04");
}
#[test]
fn exp05_on_rendered_images() {
    check_rendered("robot_exp05");
}
#[test]
fn exp06_on_rendered_images() {
    check_rendered("robot_exp06");
}
#[test]
fn exp07_on_rendered_images() {
    check_rendered("robot_exp07");
}
#[test]
fn exp08_on_rendered_images() {
    check_rendered("robot_exp08");
}
#[test]
fn exp09_on_rendered_images() {
    check_rendered("robot_exp09");
}
#[test]
fn exp10_on_rendered_images() {
    check_rendered("robot_exp10");
}
#[test]
fn calib_00_on_rendered_images() {
    check_rendered("robot_calib_00");
}
#[test]
fn calib_10_on_rendered_images() {
    check_rendered("robot_calib_10");
}
#[test]
fn calib_20_on_rendered_images() {
    check_rendered("robot_calib_20");
}
#[test]
fn calib_30_on_rendered_images() {
    check_rendered("robot_calib_30");
}
#[test]
fn calib_40_on_rendered_images() {
    check_rendered("robot_calib_40");
}

/// The test arm written as published URDFs are, with a gripper off the chain held half
/// open (`tests/data/gripper_arm.toml`): it converges, and its warnings are in the summary.
#[test]
fn an_arm_with_a_held_gripper_converges_and_reports_its_warnings() {
    let path = common::root().join("tests/data/gripper_arm.toml");
    let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    check_scenario("gripper_arm", &s);
    let sm = run(&s, &RunOptions::default()).summary;
    let json = serde_json::to_value(&sm).unwrap();
    let warnings: Vec<&str> = json["warnings"]
        .as_array()
        .expect("a warnings list")
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert_eq!(warnings.len(), 4, "{warnings:?}");
    assert!(warnings
        .iter()
        .any(|w| w.contains("finger_left_joint") && w.contains("held rigid at 0.02 m")));
    // The shipped arm has none, and its summary no `warnings` field.
    let kr16 = Scenario::load(&scenario("robot_exp01")).unwrap();
    assert!(kr16.warnings.is_empty(), "{:?}", kr16.warnings);
}

#[test]
fn hold_joints_and_package_paths_are_checked_by_name() {
    let path = common::root().join("tests/data/gripper_arm.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let anchor = "hold_joints = { finger_left_joint = 0.02 }";
    assert!(text.contains(anchor));
    let bad = text.replace(anchor, "hold_joints = { finger_middle = 0.02 }");
    let e = Scenario::from_toml(&bad, &path).unwrap_err().to_string();
    assert!(
        e.contains("field `robot.hold_joints.finger_middle`")
            && e.contains("gripper_arm.urdf: there is no <joint name=\"finger_middle\">"),
        "{e}"
    );
    let bad = text.replace(
        "\"robots/packages/servocell_test_gripper\"",
        "\"robots/packages/missing\"",
    );
    let e = Scenario::from_toml(&bad, &path).unwrap_err().to_string();
    assert!(
        e.contains("field `robot.package_paths.servocell_test_gripper`")
            && e.contains("is not a folder"),
        "{e}"
    );
}

/// A non-planar target on the arm (§3.3.1.1, two views), sensed on the rendered images:
/// a step whose dots lie on two parallel faces 2.5 cm apart, labelled by the known layout.
#[test]
fn nonplanar() {
    let s = Scenario::load(&scenario("robot_nonplanar")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        s.file.sensing.kind,
        servocell::sensing::SensingKind::Rendered
    );
    check_scenario("robot_nonplanar", &s);
}

/// Experiment I with `extra` appended to the scenario file.
fn exp01_with(extra: &str) -> Scenario {
    let path = scenario("robot_exp01");
    let text = std::fs::read_to_string(&path).unwrap() + extra;
    Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"))
}

/// The camera's pose in W at each control step of experiment I as it runs unobstructed.
fn exp01_camera_path() -> Vec<(f64, nalgebra::Isometry3<f64>)> {
    let s = Scenario::load(&scenario("robot_exp01")).unwrap();
    let out = run(&s, &RunOptions::default());
    assert_eq!(out.summary.status, Status::Converged);
    let world_from_target = s.robot.as_ref().unwrap().config.world_from_target;
    out.trace
        .iter()
        .map(|r| (r.time_s, world_from_target * r.target_from_camera))
        .collect()
}

fn obstacle(name: &str, size: f64, at: &nalgebra::Point3<f64>) -> String {
    format!(
        "\n[[robot.obstacles]]\nname = \"{name}\"\nsize_m = [{size}, {size}, {size}]\nposition_m = [{}, {}, {}]\n",
        at.x, at.y, at.z
    )
}

/// A 3 cm block put where experiment I's camera body is half-way along its run: the plan
/// sweeps the camera through it, so the joint-space check rejects it before the arm
/// moves, naming the obstacle and the arm's body that meets it, at or before that time.
#[test]
fn a_plan_through_a_declared_obstacle_is_rejected_before_the_arm_moves() {
    let path = exp01_camera_path();
    let (t_mid, world_from_camera) = path[path.len() / 2];
    // The middle of the camera body (`[robot] camera_body_m`, 7 cm deep behind the
    // optical centre of the `camera_mount`ed camera).
    let centre = world_from_camera * nalgebra::Point3::new(0.0, 0.0, -0.035);
    let s = exp01_with(&obstacle("fixture", 0.03, &centre));
    let out = run(&s, &RunOptions::default());
    let sm = &out.summary;
    assert_eq!(sm.status, Status::PlanInfeasible, "{}", sm.status_detail);
    assert_eq!(sm.steps, 0, "no control step ran");
    assert!(out.trace.is_empty());
    assert!(
        sm.status_detail.contains("collision of")
            && sm.status_detail.contains("obstacle `fixture`")
            && sm.status_detail.contains("along the plan"),
        "{}",
        sm.status_detail
    );
    let checks = &sm.plan.joint_check;
    assert!(!checks.is_empty());
    // The planned path meets the block; another variant may fail first on something else.
    assert_eq!(checks[0].variant, sm.plan.variant);
    let v = checks[0].violation.as_ref().expect("a violation");
    assert_eq!(v.kind, "collision", "{v:?}");
    let [a, b] = v.bodies.as_ref().expect("the pair");
    assert_eq!(b, "obstacle `fixture`", "{v:?}");
    assert!(a.starts_with("link `") || a.starts_with("camera"), "{v:?}");
    assert!(v.time_s <= t_mid + 1e-9, "{v:?} after {t_mid} s");
    let cp = checks[0].closest_pair.as_ref().expect("the closest pair");
    assert!(cp.distance_mm < 10.0, "{cp:?}");
    assert!(checks.iter().all(|c| !c.feasible), "{checks:?}");
}

/// The same block 4 cm in front of the camera's final position: the camera approaches
/// it and stops short, the plan passes (a few cm is more than the 10 mm clearance), the
/// closest pair is the camera and the block, and the run converges as without it.
#[test]
fn a_plan_passing_an_obstacle_at_a_few_cm_is_accepted() {
    let path = exp01_camera_path();
    let (_, world_from_camera) = *path.last().unwrap();
    // The mounted camera's body ends at the optical centre.
    let gap = 0.04;
    let centre = world_from_camera * nalgebra::Point3::new(0.0, 0.0, gap + 0.015);
    let s = exp01_with(&obstacle("fixture", 0.03, &centre));
    let sm = run(&s, &RunOptions::default()).summary;
    assert_eq!(sm.status, Status::Converged, "{}", sm.status_detail);
    assert!(sm.final_error.translation_norm_mm < 1.0);
    let c = &sm.plan.joint_check[0];
    assert!(c.feasible, "{c:?}");
    let cp = c.closest_pair.as_ref().expect("the closest pair");
    // The camera's bodies: the mounted one and the URDF's `camera_link` housing beside
    // it, which reaches 7 mm further along z of E (docs/results.md, "Frames of §6.2").
    assert!(
        ["camera", "link `camera_link`"].contains(&cp.a.as_str()) && cp.b == "obstacle `fixture`",
        "{cp:?}"
    );
    assert!(
        cp.distance_mm > 25.0 && cp.distance_mm < gap * 1000.0 + 0.5,
        "{cp:?}"
    );
}

/// No shipped robot scenario's plan is refused or changed by the check (no false
/// positives of the collision test on the shipped arms and their workcells).
#[test]
fn every_shipped_robot_scenario_passes_the_plan_check() {
    let dir = common::root().join("scenarios");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy().into_owned();
            n.starts_with("robot_") && n.ends_with(".toml")
        })
        .collect();
    names.sort();
    assert!(names.len() >= 20, "{names:?}");
    let out = std::env::temp_dir().join(format!("servocell-plan-check-{}", std::process::id()));
    for path in &names {
        let s = Scenario::load(path).unwrap_or_else(|e| panic!("{e}"));
        if !s.planner().enabled {
            continue;
        }
        let line = servocell::servo::plan(&s, &RunOptions::default(), &out)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!line.contains("on the arm"), "{}: {line}", path.display());
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// `[[robot.obstacles]]` and `[robot.plan_check]` are validated field by field.
#[test]
fn obstacles_and_plan_check_settings_are_validated_by_field() {
    let path = scenario("robot_exp01");
    let base = std::fs::read_to_string(&path).unwrap();
    let anchor = "tip_link = \"flange\"\n";
    for (extra, field) in [
        (
            "\n[[robot.obstacles]]\nname = \"t\"\nsize_m = [0.1, 0, 0.1]\nposition_m = [0, 0, 0]\n",
            "robot.obstacles[0].size_m",
        ),
        (
            "\n[[robot.obstacles]]\nname = \"t\"\nsize_m = [0.1, 0.1, 0.1]\nposition_m = [0, 0, 0]\n[[robot.obstacles]]\nname = \"t\"\nsize_m = [0.1, 0.1, 0.1]\nposition_m = [1, 0, 0]\n",
            "robot.obstacles[1].name",
        ),
        (
            "\n[[robot.obstacles]]\nname = \"link_2\"\nsize_m = [0.1, 0.1, 0.1]\nposition_m = [0, 0, 0]\n",
            "robot.obstacles[0].name",
        ),
        (
            "\n[[robot.obstacles]]\nname = \"camera\"\nsize_m = [0.1, 0.1, 0.1]\nposition_m = [0, 0, 0]\n",
            "robot.obstacles[0].name",
        ),
        (
            "\n[[robot.obstacles]]\nname = \"t\"\nsize_m = [0.1, 0.1, 0.1]\nposition_m = [0, nan, 0]\n",
            "robot.obstacles[0].position_m",
        ),
    ] {
        let text = base.clone() + extra;
        let e = Scenario::from_toml(&text, &path).expect_err(extra).to_string();
        assert!(e.contains(field), "{extra}: {e}");
    }
    for (line, field) in [
        (
            "plan_check = { clearance_mm = -1 }",
            "robot.plan_check.clearance_mm",
        ),
        (
            "plan_check = { speed_factor = 0 }",
            "robot.plan_check.speed_factor",
        ),
        (
            "plan_check = { min_singular_value = -1 }",
            "robot.plan_check.min_singular_value",
        ),
        ("camera_body_m = [0.1, 0.1, 0]", "robot.camera_body_m"),
        ("plan_check = { clearence_mm = 5 }", "clearence_mm"),
        ("plan_check = 3", "plan_check"),
    ] {
        let text = base.replace(anchor, &format!("{anchor}{line}\n"));
        let e = Scenario::from_toml(&text, &path)
            .expect_err(line)
            .to_string();
        assert!(e.contains(field), "{line}: {e}");
    }
}

/// The KR 16 stand-in with every joint's velocity limit scaled by `factor`, in a temporary
/// file named for `tag`, and `scenario`'s text pointing at it.
fn with_slow_joints(scenario_text: &str, factor: f64, tag: &str) -> (String, PathBuf) {
    let urdf = std::fs::read_to_string(common::root().join("assets/robots/kr16.urdf")).unwrap();
    let mut slow = String::new();
    let mut rest = urdf.as_str();
    while let Some(at) = rest.find("velocity=\"") {
        let start = at + "velocity=\"".len();
        let end = start + rest[start..].find('"').unwrap();
        let v: f64 = rest[start..end].parse().unwrap();
        slow.push_str(&rest[..start]);
        slow.push_str(&format!("{}", v * factor));
        rest = &rest[end..];
    }
    slow.push_str(rest);
    assert!(
        slow.matches("velocity=\"").count() >= 6,
        "the stand-in's limits"
    );
    let path =
        std::env::temp_dir().join(format!("servocell-slow-{tag}-{}.urdf", std::process::id()));
    std::fs::write(&path, slow).unwrap();
    let text = scenario_text.replace(
        "\"../assets/robots/kr16.urdf\"",
        &format!("{:?}", path.to_str().unwrap()),
    );
    (text, path)
}

/// `duration_s = "auto"` on the arm: experiment II's path, twist-limited, takes the
/// minimum of 1 s and asks joint A2 for 64 % of its velocity limit. With
/// `plan_check = { speed_factor = 0.1 }` the duration is lengthened until the path asks
/// at most 10 % of any joint's limit (6.4 s), the reason says so, and the run converges;
/// with the full limits the path stays within them at its 1 s.
#[test]
fn an_automatic_duration_on_the_arm_keeps_the_joint_speeds_within_their_limits() {
    let path = scenario("robot_exp02");
    let text = std::fs::read_to_string(&path).unwrap();
    let anchor = "tip_link = \"flange\"\n";
    assert!(text.contains(anchor) && text.contains("duration_s = 10\n"));
    let auto = text.replace("duration_s = 10\n", "duration_s = \"auto\"\n");
    let slow = auto.replace(
        anchor,
        &format!("{anchor}plan_check = {{ speed_factor = 0.1 }}\n"),
    );
    let mut durations = Vec::new();
    for (text, allowed) in [(auto, 1.0), (slow, 0.1)] {
        let s = Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"));
        let sm = run(&s, &RunOptions::default()).summary;
        assert_eq!(sm.status, Status::Converged, "{}", sm.status_detail);
        assert!(sm.final_error.translation_norm_mm < 1.0);
        let check = sm.plan.joint_check.last().expect("a joint check");
        assert!(check.feasible, "{check:?}");
        assert!(
            check.max_speed_ratio <= allowed,
            "{allowed}: {} of the limits",
            check.max_speed_ratio
        );
        durations.push((
            sm.plan.duration_s.unwrap(),
            check.max_speed_ratio,
            sm.plan.reason,
        ));
    }
    let (fast, slow) = (&durations[0], &durations[1]);
    assert!(fast.0 < 10.0, "an easy task takes {} s", fast.0);
    assert!(!fast.2.contains("lengthened"), "{}", fast.2);
    assert!(slow.0 > fast.0 * 2.0, "{} s against {} s", slow.0, fast.0);
    // Shortest: the joint that binds is at the allowed fraction.
    assert!(slow.1 > 0.095, "{} of the limits", slow.1);
    assert!(
        slow.2.contains("lengthened from") && slow.2.contains("velocity limit"),
        "{}",
        slow.2
    );
}

/// Plain IBVS on the stand-in with its joints' velocity limits at 2 %: the damped least
/// squares scale the joint speeds into the limits on 21 steps (`saturate`, the default)
/// and the run converges; with `on_limit = "stop"` the first such step ends it as
/// `speed_limit`, naming the joint and the speed it needed.
#[test]
fn a_joint_speed_beyond_its_limit_is_scaled_or_ends_speed_limit() {
    let path = scenario("robot_exp00_no_planning");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        !text.contains("[control]"),
        "robot_exp00_no_planning layout changed"
    );
    let (saturate, urdf) = with_slow_joints(&text, 0.02, "exp00");
    let stop = format!("{saturate}\n[control]\non_limit = \"stop\"\n");
    let s = Scenario::from_toml(&saturate, &path).unwrap_or_else(|e| panic!("{e}"));
    let sat = run(&s, &RunOptions::default()).summary;
    let s = Scenario::from_toml(&stop, &path).unwrap_or_else(|e| panic!("{e}"));
    let stopped = run(&s, &RunOptions::default()).summary;
    std::fs::remove_file(&urdf).ok();
    assert_eq!(sat.status, Status::Converged, "{}", sat.status_detail);
    assert!(sat.final_error.translation_norm_mm < 1.0);
    let robot = sat.robot.as_ref().unwrap();
    assert!(robot.speed_limited_steps > 0, "{robot:?}");
    assert!(robot.smallest_joint_speed_scale < 1.0, "{robot:?}");
    assert_eq!(
        sat.control.saturated_steps, 0,
        "the twist itself is within its limits"
    );
    assert_eq!(
        stopped.status,
        Status::SpeedLimit,
        "{}",
        stopped.status_detail
    );
    assert!(
        stopped.status_detail.contains("joint `joint_a")
            && stopped.status_detail.contains("of its velocity limit")
            && stopped.status_detail.contains("on_limit = \"stop\""),
        "{}",
        stopped.status_detail
    );
}

/// The §6.2 poses as the scenario files take them from the thesis: (scenario, initial
/// E, goal E), position (m) and RPY (deg). Experiments I and V with the goal's
/// t_y = −0.6, IV with its lost goal t_y = −0.3, t_z = 0.9, §6.2.4 with §6.2.1's goal
/// position (docs/results.md, "Target placement and lost numbers").
#[rustfmt::skip]
const SECTION_6_2: [(&str, [f64; 6], [f64; 6]); 16] = [
    ("robot_exp00_no_planning", [-0.9, -0.4, 0.9, -89.4, 17.8, 34.3], [-0.9, -0.4, 0.8, -95.1, 18.79, 48.58]),
    ("robot_exp01", [-0.8, -0.16, 0.62, -112.0, 30.0, 0.0], [-1.2, -0.6, 0.8, -37.0, -31.5, 40.0]),
    ("robot_exp02", [-0.8, -0.16, 0.62, -112.0, 30.0, 0.0], [-0.8, -0.3, 1.2, -91.7, 23.0, 83.0]),
    ("robot_exp03", [-0.8, -0.16, 0.62, -112.0, 30.0, 0.0], [-0.65, -0.55, 0.9, -68.8, 34.4, 51.6]),
    ("robot_exp04", [-0.67, -0.5, 0.6, -91.7, 23.0, 83.1], [-0.8, -0.3, 0.9, -68.8, 22.9, 54.4]),
    ("robot_exp05", [-0.8, -0.1, 0.4, -137.5, 33.2, -5.7], [-1.2, -0.6, 0.8, -37.0, -31.5, 65.9]),
    ("robot_exp06", [-0.8, -0.1, 0.4, -137.5, 33.2, -5.7], [-0.8, -0.3, 1.2, -91.7, 22.9, 83.1]),
    ("robot_exp07", [-0.8, -0.1, 0.4, -137.5, 33.2, -5.7], [-0.8, 0.3, 1.2, -80.2, 29.9, 68.8]),
    ("robot_exp08", [-0.8, -0.16, 0.4, -137.5, 35.5, -17.2], [-0.67, -0.5, 0.6, -68.75, 22.9, 54.4]),
    ("robot_exp09", [-0.8, -0.16, 0.4, -137.5, 35.5, -17.2], [-0.65, -0.55, 1.15, -68.75, 34.4, 45.8]),
    ("robot_exp10", [-0.8, -0.16, 0.4, -137.5, 35.5, -17.2], [-0.65, -0.55, 0.7, -68.7, 28.6, 45.8]),
    ("robot_calib_00", [-0.8, -0.16, 0.62, -112.97, 28.65, 0.0], [-0.9, -0.4, 0.8, -95.11, 18.79, 48.59]),
    ("robot_calib_10", [-0.8, -0.16, 0.62, -112.97, 28.65, 0.0], [-0.9, -0.4, 0.8, -95.11, 18.79, 48.59]),
    ("robot_calib_20", [-0.8, -0.16, 0.62, -112.97, 28.65, 0.0], [-0.9, -0.4, 0.8, -95.11, 18.79, 48.59]),
    ("robot_calib_30", [-0.8, -0.16, 0.62, -112.97, 28.65, 0.0], [-0.9, -0.4, 0.8, -95.11, 18.79, 48.59]),
    ("robot_calib_40", [-0.8, -0.16, 0.62, -112.97, 28.65, 0.0], [-0.9, -0.4, 0.8, -95.11, 18.79, 48.59]),
];

fn rpy_rotation(a: &[f64]) -> nalgebra::Rotation3<f64> {
    use servocell::geometry::euler::EulerConvention;
    let r =
        EulerConvention::Rpy.to_matrix([a[0].to_radians(), a[1].to_radians(), a[2].to_radians()]);
    nalgebra::Rotation3::from_matrix_unchecked(r)
}

/// Every §6.2 file keeps the thesis' positions and goal attitude, and its initial
/// attitude is the printed one turned by exactly the re-aim its header states; every
/// file has the same camera mount; and in the initial, goal and auxiliary views every
/// dot is wholly inside the image with the placement's 10 px to spare, the target at
/// 0.35–1.2 m and facing the camera within 50° (the generator's constraints, checked
/// here on the views the scenario resolves).
#[test]
fn every_section_6_2_file_keeps_the_printed_poses_but_its_stated_re_aim_and_sees_the_target() {
    use servocell::scenario::pose_of;
    let mut mount = None;
    for (name, init, goal) in SECTION_6_2 {
        let path = scenario(name);
        let text = std::fs::read_to_string(&path).unwrap();
        let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let key = "# Re-aim of the initial attitude: ";
        let at = text
            .find(key)
            .unwrap_or_else(|| panic!("{name}: no re-aim line"))
            + key.len();
        let stated: f64 = text[at..].split('°').next().unwrap().parse().unwrap();
        let file_init = pose_of(&s.file.poses.initial);
        let file_goal = pose_of(&s.file.poses.goal);
        for k in 0..3 {
            assert!(
                (file_init.translation.vector[k] - init[k]).abs() < 1e-6,
                "{name}: initial position"
            );
            assert!(
                (file_goal.translation.vector[k] - goal[k]).abs() < 1e-6,
                "{name}: goal position"
            );
        }
        let angle = |a: nalgebra::UnitQuaternion<f64>, b: nalgebra::Rotation3<f64>| {
            a.angle_to(&nalgebra::UnitQuaternion::from_rotation_matrix(&b))
                .to_degrees()
        };
        let goal_off = angle(file_goal.rotation, rpy_rotation(&goal[3..]));
        assert!(goal_off < 1e-4, "{name}: goal attitude off by {goal_off}°");
        let reaim = angle(file_init.rotation, rpy_rotation(&init[3..]));
        assert!(
            (reaim - stated).abs() < 0.01,
            "{name}: re-aim {reaim}°, stated {stated}°"
        );
        let m = s
            .file
            .robot
            .as_ref()
            .unwrap()
            .camera_mount
            .as_ref()
            .map(pose_of);
        let m = m.unwrap_or_else(|| panic!("{name}: no camera_mount"));
        let first = *mount.get_or_insert(m);
        assert!(
            (first.inverse() * m).translation.vector.norm() < 1e-9,
            "{name}: another mount"
        );
        assert!(
            (first.inverse() * m).rotation.angle() < 1e-9,
            "{name}: another mount"
        );
        let radius_px = |z: f64| s.camera.intrinsics.fx * 0.0075 / z;
        let views = [
            ("initial", s.target_from_initial),
            ("goal", s.target_from_goal),
            ("auxiliary", s.target_from_auxiliary.unwrap()),
        ];
        for (view, target_from_camera) in views {
            let centre = target_from_camera.translation.vector;
            // The target's normal towards the cameras is −z of the target frame.
            let obliquity = centre.angle(&-nalgebra::Vector3::z()).to_degrees();
            assert!(
                obliquity < 50.0 + 1e-3,
                "{name} {view}: obliquity {obliquity}°"
            );
            let depth = (target_from_camera.inverse() * nalgebra::Point3::origin()).z;
            assert!(
                (0.35 - 1e-3..=1.2 + 1e-3).contains(&depth),
                "{name} {view}: depth {depth} m"
            );
            for p in &s.points {
                let q = target_from_camera.inverse() * p;
                let px = s.camera.project(&q).unwrap();
                let spare = (px.x - radius_px(q.z))
                    .min(640.0 - px.x - radius_px(q.z))
                    .min(px.y - radius_px(q.z))
                    .min(480.0 - px.y - radius_px(q.z));
                assert!(
                    spare > 10.0 - 0.05,
                    "{name} {view}: a dot {spare} px from the border"
                );
            }
        }
    }
}
