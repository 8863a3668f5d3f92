//! Sweeps of any scenario (`servocell::sweep`, docs/sweeps.md): a task sweep (initial
//! poses drawn about the goal) comparing planned and plain IBVS on the same tasks, a
//! parameter sweep by relative error of another field, shards merged byte for byte
//! into the unsharded files, a killed shard resumed, and bad sweep files refused by
//! field. The coaxial noise sweep (Fig. 6.18) is tested in tests/coaxial.rs and
//! tests/cli.rs.

mod common;

use std::path::{Path, PathBuf};

use common::{root, tmpdir};
use servocell::interrupt::{Interrupt, Signal};
use servocell::sweep::{merge, Shard, Sweep, SweepOptions, SweepWritten};

/// A sweep file in `dir` with `body` after the base scenario line.
fn sweep_file(dir: &Path, name: &str, base: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    let base = root().join("scenarios").join(base);
    std::fs::write(
        &p,
        format!("scenario = {:?}\n{body}", base.to_str().unwrap()),
    )
    .unwrap();
    p
}

/// Small rotations and rotations near 180° about the optical axis, planned and not.
const BASIN: &str = r#"trials = 3
seed = 5
[set]
"stop.max_time_s" = 15.0
[task]
axes = ["optical"]
rotation_deg = [0, 10, 170, 180]
translation_m = [0.0, 0.02]
[[arm]]
name = "planned"
[[arm]]
name = "no_plan"
no_plan = true
"#;

#[test]
fn planned_ibvs_turns_where_plain_ibvs_fails_on_the_same_drawn_tasks() {
    let dir = tmpdir("sweep-basin");
    let sw = Sweep::load(&sweep_file(
        &dir,
        "basin.toml",
        "rot180_optical_axis.toml",
        BASIN,
    ))
    .unwrap();
    // 3 rotation bins × 1 translation bin × 3 trials × 2 arms.
    assert_eq!(sw.len(), 18);
    let rows = sw.run(None, &|| {});
    assert_eq!(rows.len(), 18);
    for pair in rows.chunks(2) {
        // Both arms run the same drawn task.
        assert_eq!(
            (pair[0].arm.as_str(), pair[1].arm.as_str()),
            ("planned", "no_plan")
        );
        assert_eq!(pair[0].seed, pair[1].seed);
        assert_eq!(
            pair[0].measure("rotation_deg"),
            pair[1].measure("rotation_deg")
        );
        let rot = pair[0].measure("rotation_deg");
        let bin = pair[0].bin("rotation_bin_deg").unwrap();
        let (lo, hi) = bin.split_once("..").unwrap();
        assert!(
            rot >= lo.parse().unwrap() && rot < hi.parse().unwrap(),
            "{bin} {rot}"
        );
        assert!(pair[0].measure("translation_m") < 0.02);
    }
    // Planned: every task reaches the goal, to the rounding of the exact features.
    for r in rows.iter().filter(|r| r.arm == "planned") {
        assert_eq!(r.status, "converged", "{r:?}");
        assert!(r.measure("translation_error_mm") < 1.0, "{r:?}");
        assert!(r.measure("rotation_error_deg") < 0.1, "{r:?}");
        // It turns in place: no retreat beyond the initial and goal distances.
        assert!(r.measure("retreat_m") < 1e-3, "{r:?}");
    }
    // Plain IBVS converges for small rotations; near 180° the camera retreats along the
    // optical axis (Chaumette 1998).
    for r in rows.iter().filter(|r| r.arm == "no_plan") {
        match r.bin("rotation_bin_deg") {
            Some("0..10") => assert_eq!(r.status, "converged", "{r:?}"),
            // At 173–178° it reached the goal twice in these draws, but only after
            // 18–59 m back along the optical axis.
            Some("170..180") => assert!(r.measure("retreat_m") > 5.0, "{r:?}"),
            _ => {}
        }
    }
    let agg = servocell::sweep::aggregate(&rows);
    assert_eq!(agg.len(), 6);
    let near_180 = agg
        .iter()
        .find(|g| g.arm == "no_plan" && g.bin("rotation_bin_deg") == Some("170..180"))
        .unwrap();
    assert_eq!(near_180.trials, 3);
    assert!(near_180.converged < 3, "{near_180:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A parameter given as a relative error of other fields: the controller's K off by
/// −e % (thesis §6.2.4), the true camera untouched.
#[test]
fn a_percent_of_parameter_sets_the_fields_it_names() {
    let dir = tmpdir("sweep-percent");
    let body = r#"trials = 1
[[parameter]]
name = "k_error_percent"
range = { from = 0, to = 40, step = 20 }
percent_of = [
  { path = "camera.controller_intrinsics.fx", of = "camera.fx", sign = -1.0 },
  { path = "camera.controller_intrinsics.fy", of = "camera.fy", sign = -1.0 },
  { path = "camera.controller_intrinsics.cx", of = "camera.cx", sign = -1.0 },
  { path = "camera.controller_intrinsics.cy", of = "camera.cy", sign = -1.0 },
]
[[parameter]]
name = "gain"
values = [1.0, 2.0]
paths = ["control.gain"]
"#;
    let sw = Sweep::load(&sweep_file(&dir, "k.toml", "sim1_planar.toml", body)).unwrap();
    assert_eq!(sw.len(), 6);
    // The first parameter varies slowest.
    let s = sw.trial_setup(5);
    assert_eq!(s.bins, ["40", "2"]);
    let sc = s.scenario.unwrap();
    assert!((sc.controller_camera.intrinsics.fx - 458.0 * 0.6).abs() < 1e-9);
    assert!((sc.controller_camera.intrinsics.cy - 237.0 * 0.6).abs() < 1e-9);
    assert_eq!(sc.camera.intrinsics.fx, 458.0);
    let s = sw.trial_setup(2);
    assert_eq!(s.bins, ["20", "1"]);
    assert!((s.scenario.unwrap().controller_camera.intrinsics.fx - 458.0 * 0.8).abs() < 1e-9);
    std::fs::remove_dir_all(&dir).ok();
}

/// Any number of shards merge into the unsharded files, byte for byte; a shard killed
/// midway (an interrupt, then a partial last line) resumes without running its
/// finished trials again.
#[test]
fn shards_merge_into_the_unsharded_files_and_a_killed_shard_resumes() {
    let dir = tmpdir("sweep-shards");
    let sw = Sweep::load(&sweep_file(
        &dir,
        "basin.toml",
        "rot180_optical_axis.toml",
        BASIN,
    ))
    .unwrap();
    let whole = dir.join("whole");
    let w = sw
        .run_into(None, &whole, &|| {}, SweepOptions::default())
        .unwrap();
    assert!(matches!(w, SweepWritten::Whole { .. }));
    let files = [
        "trials.csv",
        "aggregate.csv",
        "aggregate.json",
        "success_vs_rotation_bin_deg.svg",
        "error_vs_rotation_bin_deg.svg",
    ];
    for n in [1, 3] {
        let out = dir.join(format!("shards-{n}"));
        for k in 0..n {
            let s = Some(Shard { index: k, count: n });
            sw.run_into(s, &out, &|| {}, SweepOptions::default())
                .unwrap();
        }
        merge(&out).unwrap();
        for f in files {
            assert_eq!(
                std::fs::read(whole.join(f)).unwrap(),
                std::fs::read(out.join(f)).unwrap(),
                "{f} of {n} shards"
            );
        }
    }
    // Shard 1/2 stopped after 3 trials, then its last row cut as a kill leaves it.
    let out = dir.join("killed");
    let shard = Some(Shard { index: 1, count: 2 });
    let interrupt: &'static Interrupt = Box::leak(Box::new(Interrupt::new()));
    let count = std::sync::atomic::AtomicUsize::new(0);
    let stop_after_3 = || {
        if count.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1 == 3 {
            interrupt.request(Signal::Term);
        }
    };
    let options = SweepOptions {
        interrupt: Some(interrupt),
        restart: false,
    };
    match sw.run_into(shard, &out, &stop_after_3, options).unwrap() {
        SweepWritten::Interrupted { written, total, .. } => {
            assert!((3..9).contains(&written), "{written}");
            assert_eq!(total, 9);
        }
        other => panic!("not interrupted: {other:?}"),
    }
    let path = out.join("trials-1-of-2.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let cut = &text[..text.len() - 10];
    std::fs::write(&path, cut).unwrap();
    let whole_rows = cut.lines().count() - 2;
    let ran = std::sync::atomic::AtomicUsize::new(0);
    sw.run_into(
        shard,
        &out,
        &|| {
            ran.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        },
        SweepOptions::default(),
    )
    .unwrap();
    assert_eq!(ran.into_inner(), 9, "{whole_rows} kept + the others run");
    assert_eq!(sw.trials_done(&path, shard).unwrap().len(), 9);
    sw.run_into(
        Some(Shard { index: 0, count: 2 }),
        &out,
        &|| {},
        SweepOptions::default(),
    )
    .unwrap();
    merge(&out).unwrap();
    for f in files {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(out.join(f)).unwrap(),
            "{f} after the resumed shard"
        );
    }
    // Shards of another sweep do not merge with these.
    let other = Sweep::load(&sweep_file(
        &dir,
        "other.toml",
        "rot180_optical_axis.toml",
        &BASIN
            .replace(
                "axes = [\"optical\"]",
                "axes = [\"random\"]\ntranslation_m = [0.0, 0.01]",
            )
            .replace("translation_m = [0.0, 0.02]\n", ""),
    ))
    .unwrap();
    let e = other
        .run_into(shard, &out, &|| {}, SweepOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("trials-1-of-2.csv") && e.contains("--restart"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Bad sweep files are refused by field, naming the file.
#[test]
fn bad_sweep_files_are_refused_by_field() {
    let dir = tmpdir("sweep-bad");
    let cases: [(&str, &str); 14] = [
        ("trials = 0\n", "field `trials`"),
        ("trials = 1\nsigmas_px = [0.1]\n", "sigmas_px"),
        (
            "trials = 1\n[[parameter]]\nname = \"g\"\nvalues = [1.0]\n",
            "field `parameter[0]`: give the scenario fields",
        ),
        (
            "trials = 1\n[[parameter]]\nname = \"g\"\npaths = [\"control.gain\"]\n",
            "field `parameter[0]`: give either `values` or `range`",
        ),
        (
            "trials = 1\n[[parameter]]\nname = \"g\"\nrange = { from = 1, to = 0, step = 1 }\npaths = [\"control.gain\"]\n",
            "field `parameter[0].range`",
        ),
        (
            "trials = 1\n[[parameter]]\nname = \"status\"\nvalues = [1.0]\npaths = [\"control.gain\"]\n",
            "field `parameter[0].name`",
        ),
        (
            "trials = 1\n[[parameter]]\nname = \"g\"\nvalues = [1.0]\npaths = [\"control.gian\"]\n",
            "gian",
        ),
        (
            "trials = 1\n[[parameter]]\nname = \"g\"\nvalues = [-1.0]\npaths = [\"control.rate_hz\"]\n",
            "control.rate_hz",
        ),
        (
            "trials = 1\n[[parameter]]\nname = \"e\"\nvalues = [1.0]\npercent_of = [{ path = \"camera.controller_intrinsics.fx\", of = \"camera.focal\" }]\n",
            "field `parameter[0].percent_of[0].of`",
        ),
        (
            "trials = 1\n[task]\naxes = []\nrotation_deg = [0, 10]\n",
            "field `task.axes`",
        ),
        (
            "trials = 1\n[task]\naxes = [\"optical\"]\nrotation_deg = [0, 190]\n",
            "field `task.rotation_deg`",
        ),
        (
            "trials = 1\n[task]\naxes = [\"sideways\"]\nrotation_deg = [0, 10]\n",
            "sideways",
        ),
        (
            "trials = 1\n[[arm]]\nname = \"a\"\n[[arm]]\nname = \"a\"\n",
            "field `arm[1].name`",
        ),
        (
            "trials = 1\n[[arm]]\nname = \"a\"\nset = { \"planner.enabeld\" = false }\n",
            "enabeld",
        ),
    ];
    for (k, (body, want)) in cases.iter().enumerate() {
        let p = sweep_file(&dir, &format!("bad{k}.toml"), "sim1_planar.toml", body);
        let e = match Sweep::load(&p) {
            Ok(_) => panic!("case {k} accepted:\n{body}"),
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains(&format!("bad{k}.toml")) && e.contains(want),
            "case {k}: `{e}` does not name `{want}`"
        );
    }
    // A task generator on the arm is refused by field (this build draws free-camera
    // poses only).
    let p = sweep_file(
        &dir,
        "robot.toml",
        "robot_calib_00.toml",
        "trials = 1\n[task]\naxes = [\"optical\"]\nrotation_deg = [0, 10]\n",
    );
    let e = Sweep::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("field `task`") && e.contains("free_camera"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
