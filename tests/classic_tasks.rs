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
