//! Coaxial-circle targets (thesis chapter 5, §6.1.2): the shipped scenarios as
//! regression tests, and a small Monte Carlo sweep whose results do not depend on
//! sharding.

use std::path::Path;

use servocell::run::{run, RunOptions, RunOutput, Status};
use servocell::scenario::Scenario;
use servocell::sweep::{aggregate, Shard, Sweep};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn run_checked(name: &str) -> RunOutput {
    let s = Scenario::load(&root().join("scenarios").join(name)).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&s, &RunOptions::default());
    let expect = s
        .file
        .expect
        .as_ref()
        .expect("shipped scenarios state their expectations");
    if let Err(f) = expect.check(&out.summary) {
        panic!("{name}: {}\n{}", f.join("\n"), out.summary.one_line());
    }
    out
}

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

#[test]
fn small_sweep_is_independent_of_sharding() {
    let sw = Sweep::load(&root().join("scenarios/sweeps/coaxial_noise_ci.toml")).unwrap();
    let all = sw.run(None, &|| {});
    assert_eq!(all.len(), 6);
    let mut merged = Vec::new();
    for k in 0..2 {
        merged.extend(sw.run(Some(Shard { index: k, count: 2 }), &|| {}));
    }
    merged.sort_by_key(|r| r.index);
    assert_eq!(all, merged);
    let agg = aggregate(&all);
    assert_eq!(agg.len(), 2);
    // Noise-free trials are exact; noisy ones are not, and err more.
    assert!(agg[0].translation_percent_mean < 0.1, "{agg:?}");
    assert!(agg[1].translation_percent_mean > agg[0].translation_percent_mean);
}
