//! Faults during a run: an occluding object crossing the view ends the run
//! `features_lost` with reason `occluded`, naming the point and the frame, with the
//! summary and the MCAP recording finalized — with projected and with rendered sensing.

mod common;

use servocell::outcome::Status;
use servocell::scenario::Scenario;
use servocell::sensing::{LossReason, SensingKind};
use servocell::servo::RunOptions;
use servocell::session::{record_run, OutputOptions};

/// sim1 with a 0.3 m sphere sweeping across the target's front between t = 2 s and 6 s.
fn sim1_with_occluder(sensing: SensingKind) -> Scenario {
    let path = common::root().join("scenarios/sim1_planar.toml");
    let text = std::fs::read_to_string(&path).unwrap()
        + "\n[occluder]\nradius_m = 0.3\nfrom_m = [-3.0, 0.0, -0.5]\nto_m = [3.0, 0.0, -0.5]\nstart_s = 2.0\nend_s = 6.0\n";
    let mut s = Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"));
    s.file.sensing.kind = sensing;
    Scenario::from_file(s.file, &path).unwrap_or_else(|e| panic!("{e}"))
}

fn occluded(sensing: SensingKind, tag: &str) -> f64 {
    let s = sim1_with_occluder(sensing);
    let dir = std::env::temp_dir().join(format!("servocell-fault-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut out = OutputOptions::in_dir(&dir);
    out.quiet = true;
    out.plots = false;
    let (output, files) = record_run(&s, &RunOptions::default(), &out).unwrap();
    let sum = &output.summary;
    assert_eq!(sum.status, Status::FeaturesLost, "{}", sum.one_line());
    let lost = sum
        .lost_feature
        .as_ref()
        .expect("the lost feature is named");
    assert_eq!(lost.reason, LossReason::Occluded, "{lost:?}");
    assert!(
        (2.0..6.0).contains(&lost.time_s),
        "lost at {} s, outside the occluder's crossing",
        lost.time_s
    );
    assert!(sum.status_detail.contains(&format!("point {}", lost.index)));
    assert!(sum.status_detail.contains(&format!("frame {}", lost.frame)));
    // Finalized outputs: the summary on disk and a readable MCAP with its summary.
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(written["status"], "features_lost");
    let (mcap, _) = files.mcap.expect("an MCAP file");
    let bytes = std::fs::read(mcap).unwrap();
    assert!(
        mcap::Summary::read(&bytes).unwrap().is_some(),
        "MCAP finalized"
    );
    let _ = std::fs::remove_dir_all(&dir);
    lost.time_s
}

#[test]
fn an_occluder_ends_a_projected_run_with_the_point_named() {
    occluded(SensingKind::Projected, "projected");
}

#[test]
fn an_occluder_ends_a_rendered_run_with_the_point_named() {
    let t_rendered = occluded(SensingKind::Rendered, "rendered");
    // The vision loses the dot when the sphere covers it, within a few frames of the
    // analytic line-of-sight test.
    let t_projected = occluded(SensingKind::Projected, "projected-ref");
    assert!(
        (t_rendered - t_projected).abs() < 0.25,
        "{t_rendered} vs {t_projected}"
    );
}

#[test]
fn an_occluder_is_validated_by_field() {
    let path = common::root().join("scenarios/sim1_planar.toml");
    let text = std::fs::read_to_string(&path).unwrap()
        + "\n[occluder]\nradius_m = -0.3\nfrom_m = [0.0, 0.0, nan]\nto_m = [3.0, 0.0, -0.5]\nstart_s = 2.0\nend_s = 1.0\n";
    let msg = Scenario::from_toml(&text, &path).unwrap_err().to_string();
    for field in ["occluder.radius_m", "occluder.from_m", "occluder.end_s"] {
        assert!(msg.contains(field), "{field} not named in: {msg}");
    }
}
