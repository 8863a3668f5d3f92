//! Rendered sensing of a coaxial target: the rims and `p_r`
//! the vision measures in the renderer's images against the analytic projections of
//! the target, hidden rim points never measured, and the camera self-calibrated from
//! two rendered views (thesis §5.1.2.2) closing the loop on rendered frames.
//!
//! These run on whichever backend exists (GL through EGL on a fresh machine) and fail
//! when there is none, unless `SERVOCELL_ALLOW_NO_GPU=1`.

mod common;

use nalgebra::{Isometry3, Point3, Vector3};
use servocell::outcome::Status;
use servocell::render::Renderer;
use servocell::scenario::scenario_scene;
use servocell::scenario::Scenario;
use servocell::servo::{run, RunOptions};
use servocell::vision::coaxial_rims::CoaxialRimDetector;
use servocell::vision::Conic;

use common::{load as scenario, scenario_renderer as renderer};

#[test]
fn rims_and_reference_lie_on_their_projections_and_hidden_points_are_not_measured() {
    let Some((s, mut r, scene)) = shipped_scene() else {
        return;
    };
    let target = s.coaxial.unwrap();
    let k = s.camera.intrinsics.matrix();
    let mut det = CoaxialRimDetector::default();
    for (view, pose) in [
        ("initial", s.target_from_initial),
        ("goal", s.target_from_goal),
    ] {
        let rims = det.detect(r.render(&scene, &pose).unwrap()).unwrap();
        let cft: Isometry3<f64> = pose.inverse();
        let eye = Point3::from(pose.translation.vector);
        for (name, arc, c, rim, min_points) in [
            ("upper", &rims.upper, target.circles[0], 0, 400),
            ("lower", &rims.lower, target.circles[1], 1, 150),
        ] {
            let truth = c.image(&k, &pose).unwrap();
            let d: Vec<f64> = arc
                .points
                .iter()
                .map(|p| Conic(truth).signed_distance(*p))
                .collect();
            let n = d.len() as f64;
            let mean = d.iter().map(|x| x.abs()).sum::<f64>() / n;
            let bias = d.iter().sum::<f64>() / n;
            let max = d.iter().map(|x| x.abs()).fold(0.0, f64::max);
            eprintln!(
                "{view} {name}: {} points, mean distance {mean:.4} px, bias {bias:+.4} px, max {max:.4} px",
                d.len()
            );
            assert!(
                arc.points.len() >= min_points,
                "{view} {name}: {} points",
                d.len()
            );
            assert!(mean < 0.01, "{view} {name}: mean distance {mean} px");
            assert!(max < 0.05, "{view} {name}: max distance {max} px");
            // Every point is the image of a rim point the object does not hide: the
            // nearest of 3600 projected rim points is a visible one.
            let mut hidden = 0;
            for p in &arc.points {
                let (phi, _) = (0..3600)
                    .map(|j| j as f64 * std::f64::consts::TAU / 3600.0)
                    .map(|phi| {
                        let q = s.camera.project(&(cft * c.point(phi))).unwrap();
                        (phi, (q - p).norm())
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                if !target.rim_point_visible(rim, phi, &eye) {
                    hidden += 1;
                }
            }
            assert_eq!(
                hidden, 0,
                "{view} {name}: {hidden} points of the hidden arc"
            );
        }
        let pr = s.camera.project(&(cft * target.reference_point())).unwrap();
        let e = (rims.reference - pr).norm();
        eprintln!("{view} p_r: {e:.4} px from its projection");
        assert!(e < 0.5, "{view}: p_r {e} px from its projection");
    }
}

/// `coaxial_rendered.toml`, a renderer and its scene uploaded (`None` without a
/// graphics adapter, when allowed).
fn shipped_scene() -> Option<(Scenario, Renderer, servocell::render::GpuScene)> {
    let s = scenario("coaxial_rendered.toml");
    let r = renderer(&s)?;
    let scene = r.upload(&scenario_scene(&s)).unwrap();
    Some((s, r, scene))
}

/// Run a rendered coaxial scenario (`None` without a graphics adapter, when allowed),
/// `K̂` within `k_bound` (relative) in every parameter:
/// it converges, names its adapter, and `K̂` is within 2 % in every parameter.
fn run_rendered(name: &str, k_bound: f64) -> Option<servocell::servo::RunOutput> {
    let s = scenario(name);
    renderer(&s)?;
    let out = run(&s, &RunOptions::default());
    let sm = &out.summary;
    let c = sm.coaxial.as_ref().expect("the coaxial summary");
    eprintln!(
        "{}; K̂ relative errors {:?}",
        sm.one_line(),
        c.k_relative_error
    );
    assert_eq!(sm.status, Status::Converged, "{}", sm.status_detail);
    assert_eq!(sm.sensing, "rendered");
    assert!(sm.render.is_some(), "the summary names the adapter");
    for (i, e) in c.k_relative_error.iter().enumerate() {
        assert!(e.abs() < k_bound, "K̂ parameter {i}: relative error {e}");
    }
    Some(out)
}

/// The whole task on rendered frames: K̂ from the two rendered views, the plan, and the
/// loop closed on the rims measured in every frame.
#[test]
fn rendered_views_self_calibrate_the_camera_and_the_loop_reaches_the_goal() {
    // K̂ within 0.10 % (c_y; the others 0.033 %): docs/vision.md, "What limits the
    // rendered self-calibration".
    let Some(out) = run_rendered("coaxial_rendered.toml", 0.003) else {
        return;
    };
    let sm = &out.summary;
    // The bounds: the loop stops 0.20 mm / 0.019° from the goal, in an
    // equilibrium a few thousandths of a pixel RMS off the goal quadrangle
    // (docs/results.md).
    assert!(sm.final_error.translation_norm_mm < 1.0);
    assert!(sm.final_error.rotation_angle_deg < 0.05);
    assert!(sm.image_error_px.max_tracking < 2.0);
}

/// Camera noise (σ = 1 grey level on every pixel): `K̂` within 0.47 %, and the loop,
/// whose instantaneous image error stays at the noise's level, is seen to converge by
/// the error averaged over the settling time (`control::convergence`).
#[test]
fn rendered_views_with_camera_noise_calibrate_and_converge_by_the_mean_error() {
    let Some(out) = run_rendered("coaxial_rendered_noise.toml", 0.01) else {
        return;
    };
    let sm = &out.summary;
    assert!(
        sm.status_detail.contains("averaged"),
        "{}",
        sm.status_detail
    );
    assert!(
        sm.image_error_px.final_rms > 0.05,
        "the noise is in the image"
    );
    assert!(sm.final_error.translation_norm_mm < 1.0);
    assert!(sm.final_error.rotation_angle_deg < 0.05);
}

/// The same on the KR 16-2 (`scenarios/robot_coaxial_rendered.toml`, written by
/// `scenarios/robot_open/generate_coaxial_robot.py`): the arm takes the two rendered
/// views, then servos on rendered frames through the 100 Hz joint loop.
#[test]
fn on_the_arm_rendered_views_self_calibrate_and_the_end_effector_reaches_the_goal() {
    // K̂ within 0.43 % (c_x; the others 0.17 %): the same views rolled by 114°, another
    // draw of the edge points' pixel-grid errors.
    let Some(out) = run_rendered("robot_coaxial_rendered.toml", 0.006) else {
        return;
    };
    let sm = &out.summary;
    assert_eq!(sm.platform, "robot");
    assert!(out.trace.iter().skip(1).all(|s| s.joints.is_some()));
    // End-effector error in W, per axis (mm, degrees RPY), as the robot runs of §6.2.
    let e = &sm.final_error;
    for k in 0..3 {
        assert!(
            e.translation_mm[k].abs() < 1.0,
            "e_p = {:?}",
            e.translation_mm
        );
        assert!(e.rotation_deg[k].abs() < 0.05, "e_a = {:?}", e.rotation_deg);
    }
}

/// 30 seeded pairs of views of the target of `coaxial_rendered.toml` (`target_from_camera`):
/// 0.5–0.8 m from the object's middle, 17–49° above it for the first view and 9–23°
/// higher or lower for the second (17–57°), 57–149° apart in azimuth, rolled by up to
/// ±29°.
fn random_view_pairs() -> Vec<[Isometry3<f64>; 2]> {
    use nalgebra::UnitQuaternion;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use servocell::render::world::look_at;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let view = |rng: &mut ChaCha8Rng, az: f64, el: f64| {
        let d: f64 = rng.random_range(0.5..0.8);
        let at = Point3::new(0.0, 0.0, 0.11);
        let eye = at + Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()) * d;
        let roll: f64 = rng.random_range(-0.5..0.5);
        look_at(&eye, &at, &Vector3::z()).unwrap()
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll)
    };
    (0..30)
        .map(|_| {
            let az0: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let daz: f64 = rng.random_range(1.0..2.6);
            let el0: f64 = rng.random_range(0.3..0.85);
            let del: f64 =
                rng.random_range(0.15..0.4) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let a = view(&mut rng, az0, el0);
            [a, view(&mut rng, az0 + daz, (el0 + del).clamp(0.3, 1.0))]
        })
        .collect()
}

/// `p_r` in the 60 views of [`random_view_pairs`], stripes that meet a thin ellipse's
/// rim almost along its tangent included (two were 5.8 and 6.8 px off before their
/// cross-sections were allowed a spread of 0.1 px², `vision::coaxial_rims`).
#[test]
fn the_reference_point_is_found_in_random_views() {
    let Some((s, mut r, scene)) = shipped_scene() else {
        return;
    };
    let target = s.coaxial.unwrap();
    let mut det = CoaxialRimDetector::default();
    let mut errors = Vec::new();
    for pose in random_view_pairs().into_iter().flatten() {
        let rims = det.detect(r.render(&scene, &pose).unwrap()).unwrap();
        let pr = s
            .camera
            .project(&(pose.inverse() * target.reference_point()))
            .unwrap();
        errors.push((rims.reference - pr).norm());
    }
    errors.sort_by(f64::total_cmp);
    let (median, max) = (errors[errors.len() / 2], errors[errors.len() - 1]);
    eprintln!("p_r in 60 random views: median {median:.3} px, max {max:.3} px");
    assert!(median < 0.05, "median {median} px");
    assert!(max < 1.0, "max {max} px");
}

/// Self-calibration from 30 random pairs of rendered views: 0.5–0.8 m from the
/// object's middle, 17–57° above the horizontal, 57–150° apart in azimuth, their
/// elevations 9–23° apart (equal ones are the rank-4 orbit of §5.1.2.2), rolled ±29°.
/// With the same views the projected sensor recovers `K` (errors below 0.05 %); from pixels
/// (edges placed on their ramps, `vision::edges::EdgeRamp`) 23 of the 30 come within 1 %
/// in every parameter and all within 3.6 %, the focal lengths within 1.4 %. With the
/// bilinear profile's edges it was 28 within 5 %, focal lengths within 3.9 %, `c_y` up
/// to 10 % off from 17° (the lid's disc 8 px tall). Before the focal-length restarts of
/// `coaxial::refine::focal_restarts`, three pairs from 40–57° converged 83–90 % short
/// in focal length; before `coaxial::refine::reconstruction_from_views`, one pair
/// ended in `reconstruction_failed`.
#[test]
fn random_pairs_of_rendered_views_self_calibrate_the_camera() {
    let s = scenario("coaxial_rendered.toml");
    if renderer(&s).is_none() {
        return;
    }
    let options = RunOptions {
        no_plan: true,
        keep_trace: false,
        ..RunOptions::default()
    };
    let (mut within_1, mut within_5, mut calibrated, mut worst_focal) = (0, 0, 0, 0.0f64);
    for (trial, [initial, goal]) in random_view_pairs().into_iter().enumerate() {
        let mut t = s.clone();
        t.target_from_initial = initial;
        t.target_from_goal = goal;
        // The off-line stage only: one control step.
        t.file.stop.max_time_s = 0.02;
        let r = run(&t, &options).summary;
        match &r.coaxial {
            Some(c) => {
                let e = c.k_relative_error;
                eprintln!("pair {trial:2}: K̂ relative errors {e:.4?}");
                calibrated += 1;
                worst_focal = worst_focal.max(e[0].abs()).max(e[1].abs());
                if e.iter().all(|x| x.abs() < 0.05) {
                    within_5 += 1;
                }
                if e.iter().all(|x| x.abs() < 0.01) {
                    within_1 += 1;
                }
            }
            None => eprintln!("pair {trial:2}: {:?} {}", r.status, r.status_detail),
        }
    }
    eprintln!(
        "{calibrated} of 30 calibrated, {within_1} within 1 %, {within_5} within 5 %, worst focal error {worst_focal:.4}"
    );
    assert_eq!(calibrated, 30, "{calibrated} of 30 pairs calibrated");
    assert_eq!(within_5, 30, "{within_5} of 30 pairs within 5 %");
    assert!(within_1 >= 20, "{within_1} of 30 pairs within 1 %");
    assert!(worst_focal < 0.02, "worst focal length error {worst_focal}");
}

/// A rendered view from below the lid is refused at validation, by field and reason.
#[test]
fn a_rendered_view_from_below_the_lid_is_refused() {
    let path = common::root()
        .join("scenarios")
        .join("coaxial_rendered.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let bad = text.replace(
        "position_m = [-0.25, 0.45, 0.55]",
        "position_m = [-0.25, 0.45, 0.2]",
    );
    assert_ne!(bad, text);
    let err = Scenario::from_toml(&bad, &path).unwrap_err().to_string();
    assert!(
        err.contains("poses.goal") && err.contains("below the lid's plane"),
        "{err}"
    );
    // Projected, the same view is accepted as far as the lid goes.
    let projected = bad.replace("kind = \"rendered\"", "kind = \"projected\"");
    if let Err(e) = Scenario::from_toml(&projected, &path) {
        assert!(!e.to_string().contains("below the lid"), "{e}");
    }
}
