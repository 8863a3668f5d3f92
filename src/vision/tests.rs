//! Tests of the vision pipeline against the exact synthetic images of [`super::fixture`].

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::fixture::{Disc, Scene};
use super::perspective::{
    centroid_bias, centroid_bias_bound, imaged_circle_centre, vanishing_line,
};
use super::tracking::Prior;
use super::*;
use crate::geometry::{Camera, Intrinsics, PlumbBob};
use crate::scenario::{square_corners, Scenario};
use crate::sensing::LossReason;

fn scenario(name: &str) -> Scenario {
    Scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(name),
    )
    .unwrap()
}

/// K of (6.5), the real camera of thesis §6.2.
fn camera65() -> Camera {
    Camera::vga(Intrinsics::THESIS_6_5)
}

/// A camera at `position` (in T) looking at `look_at`, image x roughly along `right`.
fn looking_at(
    position: Vector3<f64>,
    look_at: Vector3<f64>,
    up_hint: Vector3<f64>,
) -> Isometry3<f64> {
    let z = (look_at - position).normalize();
    let x = up_hint.cross(&z).normalize();
    let y = z.cross(&x);
    let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(
        Translation3::from(position),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// The shipped planar targets with the views a run sees: §6.1.1 (sim1 all views, sim2
/// initial and auxiliary) and the 0.09 m square of §6.2 with K of (6.5).
fn shipped_views() -> Vec<(String, Scene, Isometry3<f64>)> {
    let mut out = Vec::new();
    for (file, views) in [("sim1_planar.toml", 3), ("sim2_planar.toml", 2)] {
        let s = scenario(file);
        let scene = Scene::dots(s.camera.clone(), &s.points, 0.03, true);
        let poses = [
            ("initial", s.target_from_initial),
            ("auxiliary", s.target_from_auxiliary.unwrap()),
            ("goal", s.target_from_goal),
        ];
        for (name, pose) in poses.into_iter().take(views) {
            out.push((format!("{file} {name}"), scene.clone(), pose));
        }
    }
    let scene = Scene::dots(camera65(), &square_corners(0.09), 0.008, true);
    for (k, pos) in [
        Vector3::new(0.0, 0.0, -0.45),
        Vector3::new(0.15, -0.1, -0.35),
        Vector3::new(-0.25, 0.2, -0.4),
        Vector3::new(0.3, 0.25, -0.3),
    ]
    .into_iter()
    .enumerate()
    {
        out.push((
            format!("square 0.09 m, view {k}"),
            scene.clone(),
            looking_at(
                pos,
                Vector3::new(0.01, -0.005, 0.0),
                Vector3::new(0.1 * k as f64, 1.0, 0.0),
            ),
        ));
    }
    out
}

/// Detect, label and correct the dots of one view; the errors to the truth (pixels).
fn view_errors(scene: &Scene, pose: &Isometry3<f64>, correct: bool) -> Vec<f64> {
    let img = scene.render(pose);
    let dots = DotDetector::new(DotSettings::default()).detect_all(&img);
    let points: Vec<_> = scene
        .discs
        .iter()
        .map(|d| Point3::new(d.centre.x, d.centre.y, 0.0))
        .collect();
    let order = PlanarLayout::new(&points, 0).unwrap().order(&dots).unwrap();
    let l = vanishing_line(&scene.camera.intrinsics, &Scene::normal_in_camera(pose));
    scene
        .true_centres(pose)
        .iter()
        .zip(&order)
        .map(|(t, &i)| {
            let d = &dots[i];
            let c = if correct {
                imaged_circle_centre(&d.moment_ellipse().conic(), &l).unwrap()
            } else {
                d.centre
            };
            (c - t).norm()
        })
        .collect()
}

#[test]
fn centroids_match_the_analytic_projection_on_the_shipped_targets() {
    let mut all = Vec::new();
    let mut worst_raw = 0.0f64;
    for (name, scene, pose) in shipped_views() {
        let e = view_errors(&scene, &pose, true);
        let raw = view_errors(&scene, &pose, false);
        worst_raw = raw.iter().fold(worst_raw, |a, &b| a.max(b));
        eprintln!("{name}: corrected {e:.3?}, uncorrected {raw:.3?}");
        all.extend(e);
    }
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    let max = all.iter().fold(0.0f64, |a, &b| a.max(b));
    eprintln!(
        "{} dots: mean {mean:.4} px, max {max:.4} px (uncorrected max {worst_raw:.3})",
        all.len()
    );
    assert!(mean < 0.05, "mean {mean}");
    assert!(max < 0.15, "max {max}");
}

#[test]
fn labelling_is_the_same_in_every_view() {
    for (name, scene, pose) in shipped_views() {
        let img = scene.render(&pose);
        let dots = DotDetector::new(DotSettings::default()).detect_all(&img);
        let pts: Vec<_> = scene
            .discs
            .iter()
            .map(|d| Point3::new(d.centre.x, d.centre.y, 0.0))
            .collect();
        let order = PlanarLayout::new(&pts, 0).unwrap().order(&dots).unwrap();
        for (t, &i) in scene.true_centres(&pose).iter().zip(&order) {
            assert!((dots[i].centre - t).norm() < 1.0, "{name}: mislabelled");
        }
    }
}

#[test]
fn non_convex_quadrangle_is_labelled() {
    // §6.2.3.2: one point inside the triangle of the others (marker on the hull).
    let pts = vec![
        Point3::new(-0.05, -0.04, 0.0),
        Point3::new(0.05, -0.03, 0.0),
        Point3::new(0.0, 0.05, 0.0),
        Point3::new(0.005, -0.005, 0.0),
    ];
    let layout = PlanarLayout::new(&pts, 0).unwrap();
    let scene = Scene::dots(camera65(), &pts, 0.006, true);
    for pos in [
        Vector3::new(0.0, 0.0, -0.4),
        Vector3::new(0.2, -0.15, -0.35),
        Vector3::new(-0.3, 0.1, -0.3),
    ] {
        let pose = looking_at(pos, Vector3::zeros(), Vector3::y());
        let img = scene.render(&pose);
        let dots = DotDetector::new(DotSettings::default()).detect_all(&img);
        let order = layout.order(&dots).unwrap();
        for (t, &i) in scene.true_centres(&pose).iter().zip(&order) {
            assert!((dots[i].centre - t).norm() < 1.0);
        }
    }
    // The marker inside the hull cannot start the cyclic order.
    assert!(matches!(
        PlanarLayout::new(&pts, 3),
        Err(CorrespondenceError::Layout(_))
    ));
}

#[test]
fn correspondence_refuses_what_it_cannot_decide() {
    let s = scenario("sim1_planar.toml");
    let plain = Scene::dots(s.camera.clone(), &s.points, 0.03, false);
    let img = plain.render(&s.target_from_initial);
    let dots = DotDetector::new(DotSettings::default()).detect_all(&img);
    assert_eq!(dots.len(), 4);
    let layout = PlanarLayout::new(&s.points, 0).unwrap();
    assert_eq!(layout.order(&dots), Err(CorrespondenceError::Markers(0)));
    assert_eq!(
        layout.order(&dots[..3]),
        Err(CorrespondenceError::Count {
            expected: 4,
            found: 3
        })
    );
    let mut line = s.points.clone();
    line[1] = Point3::new(0.0, -0.2, 0.0);
    line[0] = Point3::new(-0.2, -0.2, 0.0);
    line[2] = Point3::new(0.2, -0.2, 0.0);
    assert!(PlanarLayout::new(&line, 0).is_err());
}

#[test]
fn perspective_bias_follows_the_formula_and_is_corrected() {
    // A 5 cm circle on the optical axis at 0.5 m, tilted by 45° about the image x axis.
    let cam = Camera {
        intrinsics: Intrinsics {
            fx: 460.0,
            fy: 460.0,
            skew: 0.0,
            cx: 320.0,
            cy: 240.0,
        },
        width: 640,
        height: 480,
        distortion: None,
    };
    let (r, z, tilt) = (0.05, 0.5, 45f64.to_radians());
    let scene = Scene {
        discs: vec![Disc {
            centre: Vector2::zeros(),
            radius: r,
            hole_radius: 0.0,
        }],
        ..Scene::dots(cam.clone(), &[], r, false)
    };
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), tilt);
    // Camera at distance z from the centre, looking at it.
    let pose = Isometry3::from_parts(Translation3::from(rot * Vector3::new(0.0, 0.0, -z)), rot);
    let img = scene.render(&pose);
    let dots = DotDetector::new(DotSettings::default()).detect_all(&img);
    let truth = scene.true_centres(&pose)[0];
    let raw = (dots[0].centre - truth).norm();
    let predicted = centroid_bias(460.0, r, z, tilt);
    eprintln!("bias: measured {raw:.4} px, predicted {predicted:.4} px");
    assert!((raw - predicted).abs() < 0.02, "{raw} vs {predicted}");
    assert!(raw <= centroid_bias_bound(460.0, r, z));
    // The analytic ellipse centre is where the centroid is.
    let ec = scene.true_conic(&pose, 0).ellipse().unwrap().centre;
    assert!((dots[0].centre - ec).norm() < 0.02);
    // Corrected with the true normal, and with one 5° off.
    let n = Scene::normal_in_camera(&pose);
    // Residual with a normal off by ε: below 2.5 ε |δ| (+ 0.02 px).
    for deg in [0.0, 1.0, 5.0] {
        let tol = 2.5 * f64::to_radians(deg) * raw + 0.02;
        let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), f64::to_radians(deg));
        let rot2 = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), f64::to_radians(deg));
        for nn in [rot * n, rot2 * n] {
            let c = imaged_circle_centre(
                &dots[0].moment_ellipse().conic(),
                &vanishing_line(&cam.intrinsics, &nn),
            )
            .unwrap();
            eprintln!(
                "normal off by {deg}°: residual {:.4} px",
                (c - truth).norm()
            );
            assert!((c - truth).norm() < tol, "{}", (c - truth).norm());
        }
    }
}

fn analytic() -> Ellipse {
    Ellipse {
        centre: Vector2::new(321.3, 244.8),
        semi_major: 40.0,
        semi_minor: 22.0,
        angle: 0.4,
    }
}

/// Centre and axis errors of the direct fit over seeded trials of 100 rim points with
/// Gaussian noise σ along the normal: (mean, max) centre error, (mean, max) axis error.
fn noisy_fit_stats(sigma: f64, trials: usize) -> (f64, f64, f64, f64) {
    let e = analytic();
    let noise = Normal::new(0.0, sigma).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut cs, mut cm, mut als, mut am) = (0.0, 0.0f64, 0.0, 0.0f64);
    for _ in 0..trials {
        let pts: Vec<_> = (0..100)
            .map(|k| {
                let t = k as f64 * std::f64::consts::TAU / 100.0;
                e.point(t) + e.normal(t) * noise.sample(&mut rng)
            })
            .collect();
        let f = Conic::fit(&pts, None).unwrap().ellipse().unwrap();
        let ce = (f.centre - e.centre).norm();
        let ae = (f.semi_major - e.semi_major)
            .abs()
            .max((f.semi_minor - e.semi_minor).abs());
        cs += ce;
        cm = cm.max(ce);
        als += ae;
        am = am.max(ae);
    }
    (cs / trials as f64, cm, als / trials as f64, am)
}

#[test]
fn ellipse_fit_error_bounds_under_noise() {
    // Bounds documented in docs/vision.md (40 × 22 px ellipse, 100 points, 500 trials).
    for (sigma, bounds) in [
        (0.2, (0.05, 0.16, 0.055, 0.16)),
        (1.0, (0.25, 0.8, 0.3, 0.85)),
    ] {
        let (cmean, cmax, amean, amax) = noisy_fit_stats(sigma, 500);
        eprintln!(
            "σ = {sigma}: centre mean {cmean:.4} max {cmax:.4}; axes mean {amean:.4} max {amax:.4}"
        );
        assert!(
            cmean < bounds.0 && cmax < bounds.1,
            "σ {sigma}: centre {cmean} {cmax}"
        );
        assert!(
            amean < bounds.2 && amax < bounds.3,
            "σ {sigma}: axes {amean} {amax}"
        );
    }
    let (c0, _, a0, _) = noisy_fit_stats(1e-12, 3);
    assert!(c0 < 1e-6 && a0 < 1e-6);
}

#[test]
fn rim_points_and_fit_recover_the_imaged_circle() {
    let s = scenario("sim1_planar.toml");
    // One large disc (20 cm) seen from the initial view: a strongly perspective ellipse.
    let scene = Scene {
        discs: vec![Disc {
            centre: Vector2::new(0.05, -0.03),
            radius: 0.2,
            hole_radius: 0.0,
        }],
        ..Scene::dots(s.camera.clone(), &[], 0.0, false)
    };
    let pose = s.target_from_initial;
    let img = scene.render(&pose);
    let dots = DotDetector::new(DotSettings::default()).detect_all(&img);
    assert_eq!(dots.len(), 1);
    let mut pts = Vec::new();
    rim_points(
        &img,
        &dots[0].moment_ellipse(),
        &RimSearch {
            rays: 128,
            ..Default::default()
        },
        &mut pts,
    );
    assert!(pts.len() > 120);
    let truth = scene.true_conic(&pose, 0);
    let mean_dist = pts.iter().map(|p| truth.sampson_distance(*p)).sum::<f64>() / pts.len() as f64;
    let fit = fit_ellipse_robust(&pts, &RobustFit::default())
        .unwrap()
        .conic;
    let (f, t) = (fit.ellipse().unwrap(), truth.ellipse().unwrap());
    eprintln!(
        "rim: {} points, mean distance {mean_dist:.4} px; centre error {:.4} px, axes {:.4} {:.4} px",
        pts.len(),
        (f.centre - t.centre).norm(),
        f.semi_major - t.semi_major,
        f.semi_minor - t.semi_minor
    );
    assert!(mean_dist < 0.05);
    assert!((f.centre - t.centre).norm() < 0.03);
    assert!(
        (f.semi_major - t.semi_major).abs() < 0.05 && (f.semi_minor - t.semi_minor).abs() < 0.05
    );
    // The pole of the vanishing line w.r.t. the fitted conic: the circle's centre.
    let l = vanishing_line(&s.camera.intrinsics, &Scene::normal_in_camera(&pose));
    let c = imaged_circle_centre(&fit, &l).unwrap();
    let tc = scene.true_centres(&pose)[0];
    assert!((c - tc).norm() < 0.05, "{}", (c - tc).norm());
    assert!(
        (f.centre - tc).norm() > 0.5,
        "the bias is real at this size"
    );
}

#[test]
fn undistorted_points_match_the_pinhole_truth() {
    let s = scenario("sim1_planar.toml");
    let mut cam = s.camera.clone();
    cam.distortion = Some(PlumbBob {
        c1: -0.25,
        c2: 0.08,
        c3: 0.0,
        p1: 0.001,
        p2: -0.0008,
    });
    let scene = Scene::dots(cam.clone(), &s.points, 0.02, true);
    let pose = s.target_from_initial;
    let img = scene.render(&pose);
    let dots = DotDetector::new(DotSettings::default()).detect_all(&img);
    let order = PlanarLayout::new(&s.points, 0)
        .unwrap()
        .order(&dots)
        .unwrap();
    let mut px: Vec<_> = order.iter().map(|&i| dots[i].centre).collect();
    undistort::undistort_pixels(&cam, &mut px).unwrap();
    let ct = pose.inverse();
    let mut largest_shift = 0.0f64;
    for (p, q) in px.iter().zip(&s.points) {
        let pc = ct * q;
        let ideal = cam
            .intrinsics
            .normalized_to_pixel(Vector2::new(pc.x / pc.z, pc.y / pc.z));
        let raw = cam.project(&pc).unwrap();
        largest_shift = largest_shift.max((raw - ideal).norm());
        eprintln!(
            "undistorted error {:.4} px (distortion shift {:.2} px)",
            (p - ideal).norm(),
            (raw - ideal).norm()
        );
        assert!((p - ideal).norm() < 0.15, "{}", (p - ideal).norm());
    }
    assert!(
        largest_shift > 5.0,
        "the distortion is significant: {largest_shift}"
    );
}

/// Poses along the screw motion from `a` to `b`, `n + 1` of them.
fn screw_path(a: &Isometry3<f64>, b: &Isometry3<f64>, n: usize) -> Vec<Isometry3<f64>> {
    let rel = a.inverse() * b;
    let tw = crate::geometry::twist_log(&rel);
    (0..=n)
        .map(|k| a * crate::geometry::twist_exp(&tw, k as f64 / n as f64))
        .collect()
}

fn first_dots(scene: &Scene, pose: &Isometry3<f64>, points: &[Point3<f64>]) -> Vec<Dot> {
    let img = scene.render(pose);
    let dots = DotDetector::new(DotSettings::default()).detect_all(&img);
    let order = PlanarLayout::new(points, 0).unwrap().order(&dots).unwrap();
    order.iter().map(|&i| dots[i]).collect()
}

/// A scene of the scenario's target (3 cm dots, ring marker), the screw path from its
/// initial to its auxiliary view, and a tracker started on the first frame.
fn tracked_path(file: &str, frames: usize) -> (Scenario, Scene, Vec<Isometry3<f64>>, Tracker) {
    let s = scenario(file);
    let scene = Scene::dots(s.camera.clone(), &s.points, 0.03, true);
    let path = screw_path(
        &s.target_from_initial,
        &s.target_from_auxiliary.unwrap(),
        frames,
    );
    let tracker = Tracker::new(
        TrackerSettings::default(),
        &first_dots(&scene, &path[0], &s.points),
    );
    (s, scene, path, tracker)
}

#[test]
fn tracking_through_a_run_keeps_identities_and_accuracy() {
    // Initial → auxiliary view along the screw motion: every point stays in the image.
    let (s, scene, path, mut tracker) = tracked_path("sim1_planar.toml", 40);
    let mut planned_prev = scene.true_centres(&path[0]);
    let mut worst = 0.0f64;
    for (k, pose) in path.iter().enumerate().skip(1) {
        let truth = scene.true_centres(pose);
        // The planned motion: here the true one, as a perfect plan would give.
        let motion: Vec<_> = truth
            .iter()
            .zip(&planned_prev)
            .map(|(a, b)| a - b)
            .collect();
        let l = vanishing_line(&s.camera.intrinsics, &Scene::normal_in_camera(pose));
        let prior = Prior {
            planned_motion: Some(&motion),
            vanishing_line: Some(l),
        };
        let m = tracker.track(&scene.render(pose), &prior).unwrap();
        for (p, t) in m.iter().zip(&truth) {
            worst = worst.max((p - t).norm());
        }
        assert_eq!(tracker.frame(), k as u64);
        planned_prev = truth;
    }
    eprintln!(
        "tracking: worst error {worst:.4} px over {} frames",
        path.len() - 1
    );
    assert!(worst < 0.15);
}

#[test]
fn tracking_without_a_plan_uses_the_last_motion() {
    let (_, scene, path, mut tracker) = tracked_path("sim2_planar.toml", 30);
    for pose in &path[1..] {
        let m = tracker
            .track(&scene.render(pose), &Prior::default())
            .unwrap()
            .to_vec();
        for (p, t) in m.iter().zip(scene.true_centres(pose)) {
            assert!((p - t).norm() < 0.5, "identity kept");
        }
    }
}

#[test]
fn a_point_leaving_the_image_is_reported_by_index_and_frame() {
    let s = scenario("sim1_planar.toml");
    let scene = Scene::dots(s.camera.clone(), &s.points, 0.03, true);
    let start = s.target_from_initial;
    // Slide the camera along its own +x: the image moves left until a point leaves it.
    let path: Vec<_> = (0..80)
        .map(|k| start * Isometry3::translation(0.02 * k as f64, 0.0, 0.0))
        .collect();
    let dots0 = first_dots(&scene, &path[0], &s.points);
    let r_px = dots0.iter().map(|d| d.radius_px()).fold(0.0, f64::max);
    let mut tracker = Tracker::new(TrackerSettings::default(), &dots0);
    let mut lost = None;
    for pose in &path[1..] {
        match tracker.track(&scene.render(pose), &Prior::default()) {
            Ok(_) => {}
            Err(e) => {
                lost = Some((e, *pose));
                break;
            }
        }
    }
    let (e, pose) = lost.expect("a point must be lost");
    assert_eq!(e.lost.reason, LossReason::OutOfView);
    let truth = scene.true_centres(&pose);
    let leftmost = (0..4)
        .min_by(|&a, &b| truth[a].x.total_cmp(&truth[b].x))
        .unwrap();
    assert_eq!(e.lost.feature, leftmost);
    // Lost as soon as its dot reaches the border: its centre is within a radius of it.
    assert!(
        truth[leftmost].x < r_px + 1.0,
        "lost near the border, at u = {}",
        truth[leftmost].x
    );
    eprintln!("{e}");
}

#[test]
fn occlusion_and_merging_are_reported() {
    let s = scenario("sim1_planar.toml");
    let pose = s.target_from_initial;
    let scene = Scene::dots(s.camera.clone(), &s.points, 0.03, true);
    let dots = first_dots(&scene, &pose, &s.points);
    // Point 2 disappears.
    let mut hidden = scene.clone();
    hidden.discs.remove(2);
    let mut t = Tracker::new(TrackerSettings::default(), &dots);
    let e = t
        .track(&hidden.render(&pose), &Prior::default())
        .unwrap_err();
    assert_eq!(
        (e.frame, e.lost.feature, e.lost.reason),
        (1, 2, LossReason::Occluded)
    );
    // Points 1 and 2 slide into each other.
    let mut t = Tracker::new(TrackerSettings::default(), &dots);
    let mut moving = scene.clone();
    let mut reason = None;
    for k in 1..=30 {
        let a = s.points[1].xy().coords;
        let b = s.points[2].xy().coords;
        let f = k as f64 / 30.0 * 0.5;
        moving.discs[1].centre = a + (b - a) * f;
        moving.discs[2].centre = b + (a - b) * f;
        if let Err(e) = t.track(&moving.render(&pose), &Prior::default()) {
            reason = Some(e.lost);
            break;
        }
    }
    let lost = reason.expect("the merge must be detected");
    assert_eq!(lost.reason, LossReason::Merged);
    assert!(lost.feature == 1 || lost.feature == 2);
}
