//! Scenario regression tests: shipped scenarios run end to end through the library and
//! meet their `[expect]` tolerances; special tasks behave as the thesis describes.

mod common;

use servocell::outcome::Status;
use servocell::servo::{run, RunOptions, RunOutput};

use common::{load, run_checked};

/// Every feature stays within `bound` px of its planned position at every step.
fn assert_tracking(out: &RunOutput, bound: f64) {
    for r in &out.trace {
        for (m, d) in r.measured_px.iter().zip(&r.planned_px) {
            let dist = ((m[0] - d[0]).powi(2) + (m[1] - d[1]).powi(2)).sqrt();
            assert!(
                dist <= bound,
                "t = {:.3} s: feature {dist:.3} px from its plan",
                r.time_s
            );
        }
    }
}

#[test]
fn sim1_converges_on_its_plan() {
    let out = run_checked("sim1_planar.toml");
    let s = &out.summary;
    assert_eq!(s.status, Status::Converged);
    assert!(s.final_error.translation_norm_mm < 0.1, "{}", s.one_line());
    assert!(s.final_error.rotation_angle_deg < 0.01, "{}", s.one_line());
    assert_tracking(&out, 1.0);
    // The reconstruction was exact and the auxiliary view separated the candidates.
    let rec = s.reconstruction.as_ref().unwrap();
    assert!(rec.rotation_error_deg < 1e-8 && rec.normal_error_deg < 1e-8);
    assert!(s.plan.feasible == Some(true) && s.plan.min_margin_px.unwrap() >= 10.0);
}

#[test]
fn sim2_converges_on_its_plan() {
    let out = run_checked("sim2_planar.toml");
    let s = &out.summary;
    assert_eq!(s.status, Status::Converged);
    assert!(s.final_error.translation_norm_mm < 0.1, "{}", s.one_line());
    assert!(s.final_error.rotation_angle_deg < 0.01, "{}", s.one_line());
    assert_tracking(&out, 1.0);
}

#[test]
fn pure_translation_converges_on_a_line() {
    let out = run_checked("pure_translation.toml");
    let rec = out.summary.reconstruction.as_ref().unwrap();
    assert_eq!(rec.motion, "pure_translation");
    assert_eq!(
        out.summary.plan.helix.unwrap().case,
        servocell::planning::HelixCase::PureTranslation
    );
}

#[test]
fn pure_rotation_converges_in_place() {
    let out = run_checked("pure_rotation.toml");
    let rec = out.summary.reconstruction.as_ref().unwrap();
    assert_eq!(rec.motion, "pure_rotation");
    // The camera turned in place: its origin never moved more than 0.1 mm.
    let start = out.trace[0].target_from_camera.translation.vector;
    for r in &out.trace {
        assert!((r.target_from_camera.translation.vector - start).norm() < 1e-4);
    }
}

#[test]
fn rotation_of_180_degrees_about_the_optical_axis() {
    let s = load("rot180_optical_axis.toml");
    let planned = run(&s, &RunOptions::default());
    let expect = s.file.expect.as_ref().unwrap();
    if let Err(f) = expect.check(&planned.summary) {
        panic!("{}", f.join("\n"));
    }
    // Without planning: whatever happens, the summary tells the truth about it.
    let plain = run(
        &s,
        &RunOptions {
            no_plan: true,
            ..Default::default()
        },
    );
    let sum = &plain.summary;
    assert_eq!(sum.plan.variant, "none");
    let last = plain.trace.last().expect("at least one step");
    if sum.status != Status::FeaturesLost {
        // The run stopped where it measured last: the summary's error is that pose's.
        let err = servocell::outcome::final_error(
            &s.target_from_goal,
            &last.target_from_camera,
            s.goal_euler,
        );
        assert!((err.translation_norm_mm - sum.final_error.translation_norm_mm).abs() < 1e-9);
        assert!((err.rotation_angle_deg - sum.final_error.rotation_angle_deg).abs() < 1e-9);
    }
    match sum.status {
        Status::Converged => assert!(sum.final_error.rotation_angle_deg < 0.01),
        other => {
            assert!(!sum.status_detail.is_empty(), "{other:?} must say why");
            // Classic IBVS retreats along the optical axis instead of turning.
            let z0 = plain.trace[0].target_from_camera.translation.vector.z;
            assert!(
                last.target_from_camera.translation.vector.z < z0,
                "camera did not retreat"
            );
        }
    }
}

#[test]
fn same_seed_same_summary_except_wall_time() {
    let s = load("sim1_planar.toml");
    let mut a = serde_json::to_value(&run(&s, &RunOptions::default()).summary).unwrap();
    let mut b = serde_json::to_value(&run(&s, &RunOptions::default()).summary).unwrap();
    a["wall_time_s"] = 0.into();
    b["wall_time_s"] = 0.into();
    assert_eq!(a, b);
}

#[test]
fn a_non_planar_target_converges_from_two_views() {
    let out = run_checked("sim_nonplanar.toml");
    let s = &out.summary;
    assert_eq!(s.status, Status::Converged);
    assert!(s.final_error.translation_norm_mm < 0.1, "{}", s.one_line());
    assert!(s.final_error.rotation_angle_deg < 0.01, "{}", s.one_line());
    assert_tracking(&out, 1.0);
    // Exact views: the virtual-plane reconstruction is exact, every depth too, and the
    // two planes' triples are disjoint.
    let rec = s.reconstruction.as_ref().unwrap();
    assert!(
        rec.rotation_error_deg < 1e-8 && rec.normal_error_deg < 1e-8,
        "{rec:?}"
    );
    let planes = rec.virtual_planes.as_ref().unwrap();
    assert!(planes.scaled_depth_error_max_percent < 1e-8);
    assert!(planes.rotation_disagreement_deg < 1e-8);
    let [a, b] = planes.planes.map(|p| p.triple);
    assert!(a.iter().all(|j| !b.contains(j)), "{a:?} {b:?}");
    // The depth filter ends on the true depths and the true scale of the first plane.
    assert!(s.depth.final_depth_error_max_m < 1e-6, "{:?}", s.depth);
    assert!(s.depth.scale_error_percent.abs() < 1e-3, "{:?}", s.depth);
    assert!(s.plan.feasible == Some(true));
}
