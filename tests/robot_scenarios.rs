//! The thesis' robot experiments (§6.2) as regression tests on the final end-effector
//! pose error (6.6)–(6.7): |e_p| < 1 mm and |e_a| < 0.1° per axis, projected sensing.

use std::path::{Path, PathBuf};

use servocell::run::{run, RunOptions, Status};
use servocell::scenario::Scenario;

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml"))
}

fn check(name: &str) {
    let s = Scenario::load(&scenario(name)).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&s, &RunOptions::default());
    let sm = &out.summary;
    let e = &sm.final_error;
    println!(
        "{name}: {} ({}) e_p = {:?} mm, e_a = {:?} deg, tracking {:?}",
        sm.status.name(),
        sm.status_detail,
        e.translation_mm,
        e.rotation_deg,
        sm.robot.as_ref().map(|r| r.max_error_deg)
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
#[ignore = "open: ends as joint_limit (joint_a1 passes +185°) on this arm model; see docs/results.md"]
fn exp01() {
    check("robot_exp01");
}
#[test]
fn exp02() {
    check("robot_exp02");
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
#[ignore = "open (scenarios/robot_open/, refused at validation): this arm model cannot reach the thesis' initial pose (or the auxiliary pose) of this experiment; see docs/results.md"]
fn exp05() {
    check("robot_open/robot_exp05");
}
#[test]
#[ignore = "open (scenarios/robot_open/, refused at validation): this arm model cannot reach the thesis' initial pose (or the auxiliary pose) of this experiment; see docs/results.md"]
fn exp06() {
    check("robot_open/robot_exp06");
}
#[test]
#[ignore = "open (scenarios/robot_open/, refused at validation): this arm model cannot reach the thesis' initial pose (or the auxiliary pose) of this experiment; see docs/results.md"]
fn exp07() {
    check("robot_open/robot_exp07");
}
#[test]
#[ignore = "open (scenarios/robot_open/, refused at validation): this arm model cannot reach the thesis' initial pose (or the auxiliary pose) of this experiment; see docs/results.md"]
fn exp08() {
    check("robot_open/robot_exp08");
}
#[test]
#[ignore = "open (scenarios/robot_open/, refused at validation): this arm model cannot reach the thesis' initial pose (or the auxiliary pose) of this experiment; see docs/results.md"]
fn exp09() {
    check("robot_open/robot_exp09");
}
#[test]
#[ignore = "open (scenarios/robot_open/, refused at validation): this arm model cannot reach the thesis' initial pose (or the auxiliary pose) of this experiment; see docs/results.md"]
fn exp10() {
    check("robot_open/robot_exp10");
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
#[ignore = "open: diverges (commanded speed) with this K error; under investigation, see docs/results.md"]
fn calib_20() {
    check("robot_calib_20");
}
#[test]
#[ignore = "open: diverges (commanded speed) with this K error; under investigation, see docs/results.md"]
fn calib_30() {
    check("robot_calib_30");
}
#[test]
#[ignore = "open: diverges (commanded speed) with this K error; under investigation, see docs/results.md"]
fn calib_40() {
    check("robot_calib_40");
}

#[test]
fn unreachable_goal_is_refused_with_the_field_and_the_reason() {
    let path = scenario("robot_exp01");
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
}
