//! The whole chain with `sensing = rendered`: the wgpu camera image →
//! dot detection, colour-marker labelling, tracking → the planner and the IBVS loop.
//! Measured features come from pixels only; ground truth is used for the assertions.

mod common;

use std::path::Path;

use servocell::outcome::Status;
use servocell::scenario::Scenario;
use servocell::sensing::{LossReason, SensingKind};
use servocell::servo::{run, RunOptions, RunOutput};

use common::scenario_text;

/// The software rasterizers (llvmpipe, lavapipe) use every core for each frame: runs
/// rendering at the same time only contend, so these tests take turns.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn turn() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

fn rendered(text: &str, path: &Path) -> Scenario {
    let mut s = Scenario::from_toml(text, path).unwrap_or_else(|e| panic!("{e}"));
    s.file.sensing.kind = SensingKind::Rendered;
    // Re-validate as rendered (marker rule, layout).
    Scenario::from_file(s.file, path).unwrap_or_else(|e| panic!("{e}"))
}

/// The thesis' bounds: |e_p| < 1 mm, rotation < 0.05°, every feature within
/// 2 px of its planned trajectory.
fn assert_converged_on_plan(out: &RunOutput) {
    let s = &out.summary;
    assert_eq!(s.status, Status::Converged, "{}", s.one_line());
    assert_eq!(s.sensing, "rendered");
    let render = s.render.as_ref().expect("the summary names the adapter");
    assert!(!render.adapter.is_empty());
    assert!(s.final_error.translation_norm_mm < 1.0, "{}", s.one_line());
    assert!(s.final_error.rotation_angle_deg < 0.05, "{}", s.one_line());
    for r in &out.trace {
        for (m, d) in r.measured_px.iter().zip(&r.planned_px) {
            let dist = ((m[0] - d[0]).powi(2) + (m[1] - d[1]).powi(2)).sqrt();
            assert!(
                dist <= 2.0,
                "t = {:.3} s: feature {dist:.3} px from its plan",
                r.time_s
            );
        }
    }
}

#[test]
fn sim1_converges_on_rendered_images() {
    let _turn = turn();
    let (text, path) = scenario_text("sim1_planar.toml");
    let out = run(&rendered(&text, &path), &RunOptions::default());
    assert_converged_on_plan(&out);
    // The reconstruction from measured dots is close to the truth.
    let rec = out.summary.reconstruction.as_ref().unwrap();
    assert!(rec.rotation_error_deg < 0.5, "{rec:?}");
}

#[test]
fn sim2_converges_on_rendered_images() {
    let _turn = turn();
    let (text, path) = scenario_text("sim2_planar.toml");
    let out = run(&rendered(&text, &path), &RunOptions::default());
    assert_converged_on_plan(&out);
}

/// The non-planar target on rendered images: the dots on the cube's three faces are
/// detected by tiles, labelled by the known layout, tracked, and the virtual-plane plan
/// is followed to the goal (issue bounds: 1 mm, 0.05°).
#[test]
fn sim_nonplanar_converges_on_rendered_images() {
    let _turn = turn();
    let (text, path) = scenario_text("sim_nonplanar.toml");
    let out = run(&rendered(&text, &path), &RunOptions::default());
    assert_converged_on_plan(&out);
    let rec = out.summary.reconstruction.as_ref().unwrap();
    assert!(rec.rotation_error_deg < 0.5, "{rec:?}");
    assert!(
        rec.virtual_planes.is_some(),
        "the summary reports the virtual planes"
    );
}

/// The `convexity_flip` variant of Simulation I leaves the image (its planned margin is
/// about −208 px): the tracker reports which point left, at which frame, and the run
/// ends `features_lost` with the camera at rest.
#[test]
fn a_point_driven_out_of_view_is_reported_by_name_and_frame() {
    let _turn = turn();
    let (text, path) = scenario_text("sim1_planar.toml");
    let text = text.replace("variant = \"auto\"", "variant = \"convexity_flip\"");
    let out = run(&rendered(&text, &path), &RunOptions::default());
    let s = &out.summary;
    assert_eq!(s.status, Status::FeaturesLost, "{}", s.one_line());
    let lost = s.lost_feature.as_ref().expect("names the lost feature");
    assert_eq!(lost.reason, LossReason::OutOfView, "{lost:?}");
    assert!(
        lost.frame > 0 && lost.frame == s.steps,
        "{lost:?} after {} steps",
        s.steps
    );
    assert!(s.status_detail.contains(&format!("point {}", lost.index)));
    // Where it was last measured, the point was near the border of the image.
    let last = out.trace.last().unwrap();
    let [u, v] = last.measured_px[lost.index];
    let margin = u.min(v).min(639.0 - u).min(479.0 - v);
    assert!(margin < 40.0, "last seen {margin:.1} px from the border");
}

/// Counts the whole camera images the loop hands out.
#[derive(Default)]
struct ImageWatcher {
    images: usize,
    steps: usize,
}

impl servocell::observe::RunObserver for ImageWatcher {
    fn on_step(
        &mut self,
        _step: &servocell::outcome::StepRecord,
        extras: &servocell::observe::StepExtras<'_>,
    ) {
        self.steps += 1;
        self.images += usize::from(extras.image.is_some());
    }
}

/// Without an observer that looks at the images, tracked frames are drawn and read
/// back only in the tracker's regions; with one, whole. The measurements of every step,
/// and so the whole run, are identical.
#[test]
fn region_readout_measures_as_whole_frames() {
    let _turn = turn();
    let (text, path) = scenario_text("sim1_planar.toml");
    let s = rendered(&text, &path);
    let regions = run(&s, &RunOptions::default());
    let mut watcher = ImageWatcher::default();
    let whole = servocell::servo::run_observed(&s, &RunOptions::default(), &mut watcher);
    assert_eq!(
        watcher.images, watcher.steps,
        "every step has its whole image"
    );
    let (r, w) = (&regions.timing.sensing, &whole.timing.sensing);
    assert_eq!(w.region_frames, 0);
    // All tracked frames but the first (a new view) and rare whole-frame fallbacks.
    assert!(
        r.region_frames + 5 > r.frames,
        "{} of {} frames as regions",
        r.region_frames,
        r.frames
    );
    assert_eq!(regions.trace.len(), whole.trace.len());
    for (a, b) in regions.trace.iter().zip(&whole.trace) {
        assert_eq!(a.measured_px, b.measured_px, "t = {:.3} s", a.time_s);
    }
    assert_eq!(regions.summary.status, Status::Converged);
    assert_eq!(
        regions.summary.final_error.translation_norm_mm,
        whole.summary.final_error.translation_norm_mm
    );
}
