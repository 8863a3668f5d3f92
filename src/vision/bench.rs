//! Benchmark of the vision pipeline per 640×480 frame (an ignored test that prints its
//! timings; timings are never asserted):
//!
//! ```sh
//! cargo test --release --lib vision::bench -- --ignored --nocapture
//! ```
//!
//! Frames are pre-rendered by the test fixture along the sim1 screw path initial → auxiliary (4 dots, one a
//! ring marker); timed are: the full-frame detection (acquisition), tracking the 4 dots
//! (windowed detection, labelled, perspective-corrected), and fitting 2 ellipses (rim
//! points along 64 normals + the direct fit; + RANSAC for the robust variant).

use std::time::Instant;

use super::fixture::Scene;
use super::perspective::vanishing_line;
use super::tracking::Prior;
use super::*;
use crate::scenario::Scenario;

#[test]
#[ignore = "benchmark: run with --ignored --nocapture"]
fn bench_vision_per_frame() {
    let s = Scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/sim1_planar.toml"),
    )
    .unwrap();
    let scene = Scene::dots(s.camera.clone(), &s.points, 0.03, true);
    let rel = s.target_from_initial.inverse() * s.target_from_auxiliary.unwrap();
    let tw = crate::geometry::twist_log(&rel);
    let n = 200;
    let poses: Vec<_> = (0..=n)
        .map(|k| s.target_from_initial * crate::geometry::twist_exp(&tw, k as f64 / n as f64))
        .collect();
    let frames: Vec<_> = poses.iter().map(|p| scene.render(p)).collect();
    let lines: Vec<_> = poses
        .iter()
        .map(|p| vanishing_line(&s.camera.intrinsics, &Scene::normal_in_camera(p)))
        .collect();
    let layout = PlanarLayout::new(&s.points, 0).unwrap();

    let mut det = DotDetector::new(DotSettings::default());
    let mut dots = Vec::new();
    let t0 = Instant::now();
    for f in &frames {
        dots.clear();
        det.detect(f, &Window::full(f), &mut dots);
        layout.order(&dots).unwrap();
    }
    let full = t0.elapsed().as_secs_f64() / frames.len() as f64;

    dots.clear();
    det.detect(&frames[0], &Window::full(&frames[0]), &mut dots);
    let order = layout.order(&dots).unwrap();
    let first: Vec<_> = order.iter().map(|&i| dots[i]).collect();
    let mut tracker = Tracker::new(TrackerSettings::default(), &first);
    let t0 = Instant::now();
    for (f, l) in frames.iter().zip(&lines).skip(1) {
        tracker
            .track(
                f,
                &Prior {
                    planned_motion: None,
                    vanishing_line: Some(*l),
                },
            )
            .unwrap();
    }
    let track = t0.elapsed().as_secs_f64() / (frames.len() - 1) as f64;

    let mut pts = Vec::with_capacity(64);
    let (mut direct, mut robust) = (0.0, 0.0);
    for f in &frames {
        dots.clear();
        det.detect(f, &Window::full(f), &mut dots);
        let t0 = Instant::now();
        for d in dots.iter().take(2) {
            pts.clear();
            rim_points(f, &d.moment_ellipse(), &RimSearch::default(), &mut pts);
            fit_ellipse(&pts).unwrap();
        }
        direct += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        for d in dots.iter().take(2) {
            pts.clear();
            rim_points(f, &d.moment_ellipse(), &RimSearch::default(), &mut pts);
            fit_ellipse_robust(
                &pts,
                &RobustFit {
                    iterations: 50,
                    ..Default::default()
                },
            )
            .unwrap();
        }
        robust += t0.elapsed().as_secs_f64();
    }
    let nf = frames.len() as f64;
    println!(
        "vision benchmark, 640×480 frames, {} frames, one thread",
        frames.len()
    );
    println!(
        "  full-frame detection + labelling : {:8.3} ms/frame",
        full * 1e3
    );
    println!(
        "  tracking 4 dots (windows)        : {:8.3} ms/frame",
        track * 1e3
    );
    println!(
        "  2 ellipses, rim + direct fit     : {:8.3} ms/frame",
        direct / nf * 1e3
    );
    println!(
        "  2 ellipses, rim + RANSAC(50)     : {:8.3} ms/frame",
        robust / nf * 1e3
    );
}
