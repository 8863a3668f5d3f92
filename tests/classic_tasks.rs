//! The classic tasks of ViSP's and Peter Corke's tutorials as their users run them:
//! rotations about the optical axis, a 4-point square at 0.75 m, speed limits, the
//! adaptive gain, a duration from the limits and the stop rule under noise. Outcomes
//! are checked against ground truth (poses, image errors, executed rotations).

mod common;

use std::path::Path;

use nalgebra::UnitQuaternion;
use servocell::outcome::Status;
use servocell::scenario::Scenario;
use servocell::sensing::SensingKind;
use servocell::servo::{run, RunOptions, RunOutput};

/// The software rasterizers use every core for each frame: rendered runs take turns.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn turn() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

fn scenario(text: &str, sensing: SensingKind) -> Scenario {
    let path = Path::new("classic_task.toml");
    let mut s = Scenario::from_toml(text, path).unwrap_or_else(|e| panic!("{e}"));
    s.file.sensing.kind = sensing;
    Scenario::from_file(s.file, path).unwrap_or_else(|e| panic!("{e}"))
}

/// ViSP's tutorial-ibvs-4pts set-up: a camera of 800 px focal length, 640×480, and
/// the 0.2 m square of its four points; the goal 0.75 m in front of the square.
const VISP_CAMERA_AND_SQUARE: &str = r#"
name = "classic_task"
seed = 1
[camera]
fx = 800.0
fy = 800.0
cx = 320.0
cy = 240.0
width = 640
height = 480
[target]
kind = "planar"
square_side_m = 0.2
[poses.auxiliary]
position_m = [0.3, -0.3, -0.7]
euler = "zyz"
angles_deg = [135.0, 30.0, 0.0]
"#;

/// The camera turns by `deg` about its optical axis, 0.75 m in front of the square.
fn optical_axis_rotation(deg: f64, extra: &str) -> String {
    format!(
        r#"{VISP_CAMERA_AND_SQUARE}
[poses.initial]
position_m = [0.0, 0.0, -0.75]
euler = "zyz"
angles_deg = [0.0, 0.0, 0.0]
[poses.goal]
position_m = [0.0, 0.0, -0.75]
euler = "zyz"
angles_deg = [{deg}, 0.0, 0.0]
{extra}"#
    )
}

/// The largest angle the camera turned away from its initial orientation (deg).
fn largest_turn_deg(out: &RunOutput) -> f64 {
    let start: UnitQuaternion<f64> = out.trace[0].target_from_camera.rotation;
    out.trace
        .iter()
        .map(|r| start.angle_to(&r.target_from_camera.rotation).to_degrees())
        .fold(0.0, f64::max)
}

fn assert_shortest_way(deg: f64, sensing: SensingKind) {
    let s = scenario(&optical_axis_rotation(deg, ""), sensing);
    let out = run(&s, &RunOptions::default());
    let sum = &out.summary;
    assert_eq!(sum.status, Status::Converged, "{deg}°: {}", sum.one_line());
    let sensed = if sensing == SensingKind::Rendered {
        "rendered"
    } else {
        "projected"
    };
    assert_eq!(sum.sensing, sensed);
    assert_eq!(sum.plan.variant, "original", "{deg}°: {}", sum.plan.reason);
    let turned = largest_turn_deg(&out);
    assert!(
        turned < deg + 0.5,
        "{deg}° {sensing:?}: the camera turned up to {turned:.2}°"
    );
    assert!(
        sum.final_error.rotation_angle_deg < 0.05,
        "{}",
        sum.one_line()
    );
}

#[test]
fn rotations_about_the_optical_axis_take_the_shortest_way_projected() {
    for deg in [90.0, 150.0] {
        assert_shortest_way(deg, SensingKind::Projected);
    }
}

#[test]
fn rotations_about_the_optical_axis_take_the_shortest_way_rendered() {
    let _turn = turn();
    for deg in [90.0, 150.0] {
        assert_shortest_way(deg, SensingKind::Rendered);
    }
}

/// ViSP's tutorial-ibvs-4pts task: from `cMo = (0.15, −0.1, 1) m, θu = (10°, −10°, 50°)`
/// to the square 0.75 m in front (`cdMo`), as camera poses in the target frame.
fn visp_4pts(extra: &str) -> String {
    format!(
        r#"{VISP_CAMERA_AND_SQUARE}
[poses.initial]
position_m = [-0.24284, 0.09836, -0.98176]
euler = "zyz"
angles_deg = [19.87713, 13.69503, -70.12287]
[poses.goal]
position_m = [0.0, 0.0, -0.75]
euler = "zyz"
angles_deg = [0.0, 0.0, 0.0]
{extra}"#
    )
}

fn run_projected(text: &str, planning: bool) -> RunOutput {
    let s = scenario(text, SensingKind::Projected);
    run(
        &s,
        &RunOptions {
            no_plan: !planning,
            ..Default::default()
        },
    )
}

fn assert_at_goal(out: &RunOutput, mm: f64) {
    let s = &out.summary;
    assert_eq!(s.status, Status::Converged, "{}", s.one_line());
    assert!(s.final_error.translation_norm_mm < mm, "{}", s.one_line());
}

/// Plain IBVS whose first twists are five times beyond the limits (0.16 m/s and
/// 1.04 rad/s against 0.05 m/s and 0.2 rad/s): saturated, it converges to the goal with
/// every applied twist within the limits; with `on_limit = "stop"` it ends
/// `speed_limit` at once, and the summary withholds the estimates of `d_i`.
#[test]
fn plain_ibvs_beyond_the_limits_converges_saturated_and_stops_when_asked() {
    let limits = "[control]\nmax_linear_speed = 0.05\nmax_angular_speed = 0.2\n";
    let out = run_projected(&visp_4pts(limits), false);
    assert_at_goal(&out, 0.01);
    let c = &out.summary.control;
    assert_eq!(c.on_limit, "saturate");
    assert!(c.saturated_steps > 60, "{c:?}");
    assert!(c.smallest_speed_scale < 0.25, "{c:?}");
    for r in &out.trace {
        let v = r.twist.fixed_rows::<3>(0).norm();
        let w = r.twist.fixed_rows::<3>(3).norm();
        assert!(
            v <= 0.05 + 1e-12 && w <= 0.2 + 1e-12,
            "t = {}: {v}, {w}",
            r.time_s
        );
    }
    // The direction of the law's twist is kept: the camera still reaches the goal the
    // way plain IBVS does (the scale estimate is that of the goal).
    let d = &out.summary.depth;
    assert!(d.scale_error_percent.abs() < 0.1, "{d:?}");

    let out = run_projected(&visp_4pts(&format!("{limits}on_limit = \"stop\"\n")), false);
    let s = &out.summary;
    assert_eq!(s.status, Status::SpeedLimit, "{}", s.one_line());
    assert!(
        s.status_detail.contains("exceeds the limits"),
        "{}",
        s.status_detail
    );
    assert!(s.depth.scale_estimate.is_nan() && s.depth.target_size_estimate_m.is_nan());
    let why = s.depth.estimates_withheld.as_deref().unwrap();
    assert!(why.contains("speed_limit"), "{why}");
    let json = serde_json::to_value(s).unwrap();
    assert_eq!(json["status"], "speed_limit");
    assert!(json["depth"]["scale_estimate"].is_null());
}

/// ViSP's adaptive gain `λ(0) = 4, λ(∞) = 0.4, λ'(0) = 30` against the constant 0.5 of
/// the tutorial, plain IBVS on its task: the same goal in far fewer steps (ViSP: 191
/// iterations against 91 at its own period and stop rule).
#[test]
fn the_adaptive_gain_takes_fewer_steps_than_the_constant_one() {
    let constant = run_projected(&visp_4pts("[control]\ngain = 0.5\n"), false);
    let adaptive = run_projected(
        &visp_4pts(
            "[control]\ngain = { at_zero = 4.0, at_infinity = 0.4, slope_at_zero = 30.0 }\n",
        ),
        false,
    );
    assert_at_goal(&constant, 0.01);
    assert_at_goal(&adaptive, 0.01);
    let (a, c) = (adaptive.summary.steps, constant.summary.steps);
    assert!(2 * a < c, "adaptive {a} steps, constant {c}");
    let g = &adaptive.summary.control;
    assert_eq!(g.gain, "adaptive");
    // Far from the goal the gain is low, near it λ(0).
    assert!(
        g.gain_first < 1.0 && (g.gain_last - 4.0).abs() < 1e-3,
        "{g:?}"
    );
}

/// `duration_s = "auto"` with limits of 0.1 m/s and 0.5 rad/s: a plan shorter than the
/// default 10 s, whose planned twist fits the limits (the loop saturates for a few
/// steps at most, where the feedback adds to it), to the goal; a plan of half that
/// duration is beyond the limits and saturates for much longer.
#[test]
fn an_automatic_duration_is_the_shortest_within_the_limits() {
    let limits = "[control]\nmax_linear_speed = 0.1\nmax_angular_speed = 0.5\n";
    let out = run_projected(
        &visp_4pts(&format!("{limits}[planner]\nduration_s = \"auto\"\n")),
        true,
    );
    assert_at_goal(&out, 0.01);
    let p = &out.summary.plan;
    let tf = p.duration_s.unwrap();
    assert!((1.0..10.0).contains(&tf), "t_f = {tf}");
    assert!(p.reason.contains("Duration: auto"), "{}", p.reason);
    let saturated = out.summary.control.saturated_s;
    assert!(
        saturated < 0.05 * tf,
        "saturated for {saturated} s of {tf} s"
    );
    let half = run_projected(
        &visp_4pts(&format!("{limits}[planner]\nduration_s = {}\n", tf / 2.0)),
        true,
    );
    assert!(
        half.summary.control.saturated_s > 0.2 * tf,
        "{:?}",
        half.summary.control
    );
}

/// The stop rule under noise: with 0.5 px of pixel noise on every view the instantaneous
/// error never stays under the default 1e-4 px, and the run used to end `timeout` at
/// 40 s; the error averaged over the window converges as soon as the loop rests.
#[test]
fn a_noisy_task_converges_with_the_default_stop_rule() {
    let out = run_projected(&visp_4pts("[sensing]\npixel_noise_px = 0.5\n"), true);
    let s = &out.summary;
    assert_eq!(s.status, Status::Converged, "{}", s.one_line());
    assert!(s.sim_time_s < 15.0, "{}", s.one_line());
    assert!(
        s.image_error_px.final_rms > 0.1,
        "the noise is in the image"
    );
    assert!(s.status_detail.contains("averaged"), "{}", s.status_detail);
}

/// Rendered sensing with camera noise (σ = 1 grey level): the measured dots jitter by
/// about 3e-3 px at rest, above the default bound, and the run used to end `timeout`;
/// now it converges, 0.03 mm from the goal.
#[test]
fn a_rendered_task_with_camera_noise_converges_with_the_default_stop_rule() {
    let _turn = turn();
    let s = scenario(
        &visp_4pts("[render]\nimage_noise_levels = 1.0\n"),
        SensingKind::Rendered,
    );
    let out = run(&s, &RunOptions::default());
    let sum = &out.summary;
    assert_eq!(sum.sensing, "rendered");
    assert_eq!(sum.status, Status::Converged, "{}", sum.one_line());
    assert!(sum.sim_time_s < 20.0, "{}", sum.one_line());
    assert!(
        sum.final_error.translation_norm_mm < 0.1,
        "{}",
        sum.one_line()
    );
}
