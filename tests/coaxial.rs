//! Coaxial-circle targets (thesis chapter 5, §6.1.2): the shipped scenarios as
//! regression tests, and a small Monte Carlo sweep whose results do not depend on
//! sharding.

mod common;

use servocell::outcome::Status;
use servocell::sweep::{aggregate, Shard, Sweep, TrialResult};

use common::{root, run_checked};

#[test]
fn noise_free_target_axis_calibrates_and_converges() {
    let out = run_checked("coaxial_axis_target.toml");
    let c = out.summary.coaxial.as_ref().unwrap();
    for e in c.k_relative_error {
        assert!(e.abs() < 1e-8, "K̂ error {:?}", c.k_relative_error);
    }
    assert!(c.rotation_error_deg < 1e-6 && c.normal_error_deg < 1e-6);
    assert!(c.singular_planes.unwrap().clear());
    assert!(out.summary.final_error.translation_norm_mm < 1.0);
    assert!(out.summary.final_error.rotation_angle_deg < 0.05);
}

#[test]
fn noise_free_instantaneous_axis_converges() {
    let t = run_checked("coaxial_axis_target.toml");
    let a = run_checked("coaxial_axis_instantaneous.toml");
    let (ct, ca) = (t.summary.coaxial.unwrap(), a.summary.coaxial.unwrap());
    assert_eq!(ca.helix_axis, "instantaneous");
    // §4.3's screw helix has a constant radius; the target-axis helix follows the object.
    let (ri, rf) = (
        ca.helix_radius_initial.unwrap(),
        ca.helix_radius_final.unwrap(),
    );
    assert!((ri - rf).abs() < 1e-9 * ri);
    assert!(ct.helix_radius_initial.unwrap() > 0.0);
}

#[test]
fn offline_noise_is_corrected_by_the_image_loop() {
    let out = run_checked("coaxial_offline_noise.toml");
    let c = out.summary.coaxial.unwrap();
    // K̂ is off by up to a few percent, yet the final pose matches the goal: the loop is
    // closed in the image (thesis §6.1.2.1).
    assert!(
        c.k_relative_error.iter().any(|e| e.abs() > 1e-4),
        "{:?}",
        c.k_relative_error
    );
    assert_eq!(out.summary.status, Status::Converged);
}

#[test]
fn online_noise_scenario_meets_its_bounds() {
    let out = run_checked("coaxial_online_noise.toml");
    let c = out.summary.coaxial.unwrap();
    assert!(
        c.translation_error_percent < 10.0 && c.rotation_error_percent < 10.0,
        "{c:?}"
    );
}

/// The robot variants (§6.1.2 on the KR 16-2 arm, `scenarios/robot_coaxial_*.toml`):
/// the arm takes the goal and initial views itself, self-calibrates from them and
/// servos; the final end-effector error (6.6)–(6.7) is within the bounds per
/// axis when noise-free, and within the thesis' σ = 0.2 px errors with noise.
fn check_robot_variant(name: &str, noise_free: bool) {
    let out = run_checked(name);
    let sm = &out.summary;
    let c = sm.coaxial.as_ref().unwrap();
    let e = &sm.final_error;
    println!("{}", sm.one_line());
    assert_eq!(sm.platform, "robot");
    assert_eq!(e.euler, "rpy");
    let tracking = sm.robot.as_ref().expect("joint tracking of the arm");
    assert!(tracking.pd_samples > 1000, "{tracking:?}");
    assert!(
        out.trace.iter().skip(1).all(|s| s.joints.is_some()),
        "every step after the first carries its joint sample"
    );
    // The helix was checked in joint space before the arm moved, and passed.
    let checks = &sm.plan.joint_check;
    assert_eq!(checks.len(), 1, "{checks:?}");
    assert!(
        checks[0].feasible && checks[0].violation.is_none(),
        "{checks:?}"
    );
    assert!(checks[0].closest_pair.is_some(), "{checks:?}");
    if noise_free {
        assert_eq!(sm.status, Status::Converged, "{}", sm.status_detail);
        for k in c.k_relative_error {
            assert!(k.abs() < 1e-6, "K̂ error {:?}", c.k_relative_error);
        }
        for k in 0..3 {
            assert!(
                e.translation_mm[k].abs() < 1.0,
                "e_p = {:?}",
                e.translation_mm
            );
            assert!(e.rotation_deg[k].abs() < 0.05, "e_a = {:?}", e.rotation_deg);
        }
    } else {
        assert!(
            c.k_relative_error.iter().any(|k| k.abs() > 1e-4),
            "{:?}",
            c.k_relative_error
        );
        assert!(
            c.translation_error_percent < 3.6 && c.rotation_error_percent < 1.8,
            "{c:?}"
        );
    }
}

#[test]
fn robot_noise_free_target_axis() {
    check_robot_variant("robot_coaxial_axis_target.toml", true);
}

#[test]
fn robot_noise_free_instantaneous_axis() {
    check_robot_variant("robot_coaxial_axis_instantaneous.toml", true);
}

#[test]
fn robot_offline_noise() {
    check_robot_variant("robot_coaxial_offline_noise.toml", false);
}

#[test]
fn robot_online_noise() {
    check_robot_variant("robot_coaxial_online_noise.toml", false);
}

/// A sweep of the noise σ on `coaxial_online_noise.toml` (the Fig. 6.18 study's base)
/// on `paths`, with `extra` lines, as [`Sweep::from_toml`] reads it.
fn noise_sweep(sigmas: &str, trials: usize, seed: u64, paths: &str, extra: &str) -> Sweep {
    let text = format!(
        "scenario = \"../coaxial_online_noise.toml\"\ntrials = {trials}\nseed = {seed}\n{extra}\n[[parameter]]\nname = \"sigma_px\"\nvalues = {sigmas}\npaths = {paths}\n"
    );
    Sweep::from_toml(&text, &root().join("scenarios/sweeps/test.toml")).unwrap()
}

const BOTH: &str = "[\"sensing.pixel_noise_px\", \"sensing.offline_pixel_noise_px\"]";

fn sigma(r: &TrialResult) -> f64 {
    r.bin_number("sigma_px").unwrap()
}

#[test]
fn small_sweep_is_independent_of_sharding() {
    let sw = Sweep::load(&root().join("scenarios/sweeps/coaxial_noise_ci.toml")).unwrap();
    let all = sw.run(None, &|| {});
    assert_eq!(all.len(), 24);
    let mut merged = Vec::new();
    for k in 0..2 {
        merged.extend(sw.run(Some(Shard { index: k, count: 2 }), &|| {}));
    }
    merged.sort_by_key(|r| r.index);
    assert_eq!(all, merged);
    // Up to σ = 0.1 px every trial reaches the goal within a few percent of the camera
    // displacement; at σ = 0.2 px (thesis §6.1.2.2: ≈ 3.6 % / 1.8 %) at most one of the
    // eight may fail (the goal view is 5° above the singular plane π₁, see
    // `offline_noise_monte_carlo_reaches_the_goal`). Before the six-point homography of
    // π_r, several of these trials ended in the mirror pose under the target (≈ 105 %)
    // or lost the reference point.
    let reached = |r: &&TrialResult| {
        r.measure("translation_error_percent") < 5.0 && r.measure("rotation_error_percent") < 5.0
    };
    for r in all.iter().filter(|r| sigma(r) <= 0.1) {
        assert!(reached(&r), "{r:?}");
    }
    let missed: Vec<&TrialResult> = all
        .iter()
        .filter(|r| sigma(r) > 0.1)
        .filter(|r| !reached(r))
        .collect();
    assert!(missed.len() <= 1, "{missed:#?}");
    let agg = aggregate(&all);
    assert_eq!(agg.len(), 3);
    let t = |i: usize| agg[i].error("translation_error_percent").unwrap().mean;
    let r = |i: usize| agg[i].error("rotation_error_percent").unwrap().mean;
    assert!(agg[0].final_pose + agg[1].final_pose == 16, "{agg:?}");
    assert!(t(2).is_finite(), "{agg:?}");
    // Noise-free trials are exact; the error grows with σ.
    assert!(t(0) < 0.1, "{agg:?}");
    assert!(t(1) > t(0));
    assert!(t(2) > t(1));
    assert!(r(2) > r(1));
}

/// σ = 0.2 px on the off-line views only, exact on-line
/// measurements, 40 seeded trials. The goal view is 5° above the plane `π₁` of the top
/// rim (a singular plane of Fig. 5.5); with the four-point homography (5.6) of the thin
/// quadrangle, 11 of these 40 trials put the reconstructed goal below `π₁`, planned a
/// helix through it and failed (reference point hidden, or the mirror local minimum
/// under the target). The six points of `π_r` (with the antipodes `p_v`, `q_v`) leave
/// at most a few.
#[test]
fn offline_noise_monte_carlo_reaches_the_goal() {
    let sw = noise_sweep(
        "[0.2]",
        40,
        2026,
        "[\"sensing.offline_pixel_noise_px\"]",
        "[set]\n\"sensing.pixel_noise_px\" = 0.0",
    );
    let rows = sw.run(None, &|| {});
    let bad: Vec<&TrialResult> = rows
        .iter()
        .filter(|r| !(r.status == "converged" && r.measure("translation_error_percent") < 5.0))
        .collect();
    assert!(
        bad.len() <= 3,
        "{} of 40 trials failed: {bad:#?}",
        bad.len()
    );
    let agg = aggregate(&rows);
    assert!(
        agg[0].error("translation_error_percent").unwrap().mean < 3.0,
        "{agg:?}"
    );
}

/// σ = 0.5 px (off-line and on-line noise), 40 seeded trials. With the
/// linear chain of §5.1.2 alone (pencil `l_∞` in every view, `K̂` from (5.3)–(5.5),
/// quadrangles from (5.1)–(5.2)), 11 of these 40 trials lost the features or diverged
/// and only 14 ended within 10 % of the camera displacement; most others settled in
/// the mirror pose under the target (≈ 100 %). With the maximum-likelihood refinement
/// of `coaxial::refine` and the on-line `l_∞` from the rounder ellipse and `ω̂`, 7 fail
/// and 32 end within 10 %.
#[test]
fn half_pixel_noise_monte_carlo_mostly_reaches_the_goal() {
    let sw = noise_sweep("[0.5]", 40, 99, BOTH, "");
    let rows = sw.run(None, &|| {});
    let failed = rows
        .iter()
        .filter(|r| r.status == "features_lost" || r.status == "diverged")
        .count();
    let near = rows
        .iter()
        .filter(|r| {
            r.measure("translation_error_percent") < 10.0
                && r.measure("rotation_error_percent") < 10.0
        })
        .count();
    assert!(failed <= 10, "{failed} of 40 failed");
    assert!(near >= 24, "only {near} of 40 within 10 %");
}

/// The prior on the principal point (`scenarios/sweeps/coaxial_noise_prior.toml`,
/// σ_pp = 20 px) at σ = 1 px, 60 seeded trials: without it 13 trials lose the features or
/// diverge (the goal view is 5.4° above `π₁`, and two views fix `ĉ_y` poorly: most of
/// those trials had it 50 % off), with it none does, and 59 end within 20 % of the
/// camera displacement (46 without).
#[test]
fn the_principal_point_prior_keeps_one_pixel_trials_on_their_way() {
    let count = |sw: &Sweep| {
        let rows = sw.run(None, &|| {});
        let failed = rows
            .iter()
            .filter(|r| !(r.status == "converged" || r.status == "timeout"))
            .count();
        let near = rows
            .iter()
            .filter(|r| {
                r.measure("translation_error_percent") < 20.0
                    && r.measure("rotation_error_percent") < 20.0
            })
            .count();
        (failed, near)
    };
    // The shipped file sets the prior for every trial.
    let shipped = Sweep::load(&root().join("scenarios/sweeps/coaxial_noise_prior.toml")).unwrap();
    assert_eq!(
        servocell::sweep::dotted_path::number(
            &shipped.base,
            "self_calibration.principal_point_prior_px"
        )
        .unwrap(),
        20.0
    );
    let with = noise_sweep(
        "[1.0]",
        60,
        11,
        BOTH,
        "[set]\n\"self_calibration.principal_point_prior_px\" = 20.0",
    );
    let without = noise_sweep("[1.0]", 60, 11, BOTH, "");
    let (failed, near) = count(&with);
    let (failed_plain, near_plain) = count(&without);
    assert!(
        failed_plain >= 8,
        "without the prior only {failed_plain} of 60 failed"
    );
    assert!(
        failed <= 3,
        "{failed} of 60 failed with the prior ({failed_plain} without)"
    );
    assert!(
        near >= 55,
        "{near} of 60 within 20 % with the prior ({near_plain} without)"
    );
}

/// The coaxial helix on the arm is checked in joint space before the arm moves: asking
/// for 30° of clearance to every joint limit (the target-axis helix keeps about 14°)
/// ends the run `plan_infeasible` at t = 0, naming the joint and the time along the plan.
#[test]
fn a_coaxial_plan_too_close_to_a_joint_limit_is_refused_before_the_arm_moves() {
    let (text, path) = common::scenario_text("robot_coaxial_axis_target.toml");
    let anchor = "camera_link = \"camera_link\"\n";
    assert!(
        text.contains(anchor),
        "robot_coaxial_axis_target layout changed"
    );
    let text = text.replace(
        anchor,
        &format!("{anchor}plan_check = {{ limit_margin_deg = 30 }}\n"),
    );
    let s =
        servocell::scenario::Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"));
    let sm = servocell::servo::run(&s, &servocell::servo::RunOptions::default()).summary;
    assert_eq!(sm.status, Status::PlanInfeasible, "{}", sm.status_detail);
    assert!(
        sm.status_detail
            .contains("coaxial_helix: joint_limit of joint `joint_a")
            && sm.status_detail.contains("along the plan"),
        "{}",
        sm.status_detail
    );
    assert_eq!(sm.steps, 0);
    let c = &sm.plan.joint_check[0];
    assert!(!c.feasible && c.min_limit_distance_deg < 30.5, "{c:?}");
}
