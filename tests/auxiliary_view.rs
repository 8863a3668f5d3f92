//! The auxiliary view of planar targets (thesis §3.3.3; docs/scenarios.md, `[poses]`):
//! chosen automatically when the file gives none, on the free camera and on the arm; a
//! given one that cannot separate the two decompositions is refused with what to change.

mod common;

use servocell::outcome::Status;
use servocell::scenario::Scenario;
use servocell::servo::{run, RunOptions};

/// `text` without its `[poses.auxiliary]` table.
fn without_auxiliary(text: &str) -> String {
    let start = text.find("[poses.auxiliary]").expect("an auxiliary view");
    let end = start + 1 + text[start + 1..].find("\n[").expect("a table after it");
    format!("{}{}", &text[..start], &text[end + 1..])
}

/// The shipped scenario `name` without its auxiliary view.
fn chosen(name: &str) -> Scenario {
    let (text, path) = common::scenario_text(&format!("{name}.toml"));
    let text = without_auxiliary(&text);
    assert!(!text.contains("[poses.auxiliary]"));
    Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"))
}

/// sim1 without its auxiliary view: a turn of the goal view separates the candidates by
/// the stated 5° at least, the reconstruction from it finds the true normal and rotation,
/// the run converges, and the summary reports the view.
#[test]
fn a_planar_free_camera_task_without_an_auxiliary_view_gets_one_and_converges() {
    let s = chosen("sim1_planar");
    let choice = s.auxiliary_choice.clone().expect("a view chosen");
    let margin = choice.margin_deg.expect("two candidates to separate");
    assert!(margin >= 5.0, "{choice:?}");
    assert_eq!(s.target_from_auxiliary, Some(choice.target_from_camera));
    let sm = run(&s, &RunOptions::default()).summary;
    assert_eq!(sm.status, Status::Converged, "{}", sm.status_detail);
    assert!(
        sm.final_error.translation_norm_mm < 0.01,
        "{:?}",
        sm.final_error
    );
    let rec = sm.reconstruction.as_ref().unwrap();
    assert!(
        rec.normal_error_deg < 1e-6 && rec.rotation_error_deg < 1e-6,
        "{rec:?}"
    );
    let view = sm.auxiliary_view.as_ref().expect("reported");
    assert_eq!(view.turn_deg, choice.turn_deg);
    assert_eq!(view.margin_deg, Some(margin));
    // The shipped file's own view is not reported as chosen.
    let sm = run(&common::load("sim1_planar.toml"), &RunOptions::default()).summary;
    assert!(sm.auxiliary_view.is_none());
}

/// Experiment II on the arm without its auxiliary view: the chosen view is reachable
/// (the arm moves there to take it), and the run converges within the thesis' bounds.
#[test]
fn an_arm_task_without_an_auxiliary_view_gets_a_reachable_one_and_converges() {
    let s = chosen("robot_exp02");
    assert!(s.auxiliary_choice.is_some());
    let robot = s.robot.as_ref().unwrap();
    assert!(robot.q_auxiliary.is_some(), "the arm's joints for it");
    let sm = run(&s, &RunOptions::default()).summary;
    assert_eq!(sm.status, Status::Converged, "{}", sm.status_detail);
    assert!(sm.final_error.translation_norm_mm < 1.0);
    for k in 0..3 {
        assert!(sm.final_error.rotation_deg[k].abs() < 0.1);
    }
    let rec = sm.reconstruction.as_ref().unwrap();
    assert!(rec.normal_error_deg < 1e-3, "{rec:?}");
}

/// A pure rotation between the initial and goal views: the chosen view fixes the
/// target's normal, which the shipped file's auxiliary view leaves ambiguous.
#[test]
fn a_pure_rotation_gets_a_view_that_fixes_the_normal() {
    let s = chosen("pure_rotation");
    let choice = s.auxiliary_choice.clone().unwrap();
    assert!(!choice.normal_ambiguous, "{choice:?}");
    let sm = run(&s, &RunOptions::default()).summary;
    assert_eq!(sm.status, Status::Converged, "{}", sm.status_detail);
    let rec = sm.reconstruction.as_ref().unwrap();
    assert!(
        !rec.normal_ambiguous && rec.normal_error_deg < 1e-6,
        "{rec:?}"
    );
}

/// The goal view given as the auxiliary view cannot separate the candidates: refused on
/// `poses.auxiliary`, with the margin and the remedy (a view that does).
#[test]
fn an_auxiliary_view_equal_to_the_goal_is_refused_with_the_margin_and_a_remedy() {
    let (text, path) = common::scenario_text("sim1_planar.toml");
    let start = text.find("[poses.goal]").unwrap();
    let end = start + 1 + text[start + 1..].find("\n[").unwrap();
    let goal = &text[start..end];
    let text = format!(
        "{}\n{}",
        without_auxiliary(&text),
        goal.replace("[poses.goal]", "[poses.auxiliary]")
    );
    let e = Scenario::from_toml(&text, &path).unwrap_err().to_string();
    assert!(
        e.contains("field `poses.auxiliary`")
            && e.contains("cannot choose between the two decompositions")
            && e.contains("best match 0.000e0 rad, runner-up 0.000e0 rad")
            && e.contains("remove `poses.auxiliary` and one is chosen")
            && e.contains("turned 12°"),
        "{e}"
    );
}
