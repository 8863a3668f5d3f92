//! The command line: exit codes, outputs, and error messages that name the file, the
//! field and the reason.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn servocell(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_servocell"))
        .args(args)
        .output()
        .expect("binary runs")
}

use common::{scenario_path as scenario, tmpdir};

/// A copy of sim1 with `from` replaced by `to`, written to a temp file.
fn variant_of_sim1(tag: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(scenario("sim1_planar.toml")).unwrap();
    assert!(text.contains(from), "sim1 has no `{from}`");
    let path = tmpdir(tag).join("bad.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

/// `sim_nonplanar.toml` with the first `from` replaced by `to`.
fn variant_of_nonplanar(tag: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(scenario("sim_nonplanar.toml")).unwrap();
    assert!(text.contains(from), "sim_nonplanar has no `{from}`");
    let path = tmpdir(tag).join("bad.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn run_writes_summary_and_trace() {
    let dir = tmpdir("run");
    let o = servocell(&[
        "run",
        scenario("sim2_planar.toml").to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("converged") && stdout.contains("expectations of [expect]: met"),
        "{stdout}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for key in ["scenario", "status", "sim_time_s", "wall_time_s"] {
        assert!(summary.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(summary["status"], "converged");
    assert_eq!(
        summary["final_error"]["translation_mm"]
            .as_array()
            .unwrap()
            .len(),
        3
    );
    assert_eq!(
        summary["final_error"]["rotation_deg"]
            .as_array()
            .unwrap()
            .len(),
        3
    );
    assert!(
        summary["final_error"]["translation_norm_mm"]
            .as_f64()
            .unwrap()
            < 0.1
    );
    assert!(summary["image_error_px"]["final_rms"].as_f64().is_some());
    assert!(summary["image_error_px"]["max_tracking"].as_f64().unwrap() < 1.0);
    assert!(summary["plan"]["variant"].is_string() && summary["plan"]["min_margin_px"].is_number());
    assert!(summary["depth"]["scale_estimate"].is_number());
    let trace = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let rows = trace.lines().count() - 1;
    assert_eq!(rows as u64, summary["steps"].as_u64().unwrap() + 1);
}

#[test]
fn plan_writes_trajectories_and_fov_report() {
    let dir = tmpdir("plan");
    let o = servocell(&[
        "plan",
        scenario("sim1_planar.toml").to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fov: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("fov.json")).unwrap()).unwrap();
    assert_eq!(fov["variants"].as_array().unwrap().len(), 4);
    assert_eq!(fov["chosen"], "long_way");
    let traj = std::fs::read_to_string(dir.join("trajectories.csv")).unwrap();
    // Header + 601 samples × 4 points; the first row starts at the initial view.
    assert_eq!(traj.lines().count(), 1 + 601 * 4);
    for v in [
        "original",
        "convexity_flip",
        "long_way",
        "long_way_convexity_flip",
    ] {
        assert!(dir.join("variants").join(format!("{v}.csv")).exists());
    }
    let path = std::fs::read_to_string(dir.join("camera_path.csv")).unwrap();
    let last: Vec<f64> = path
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    assert!((last[1] - 1.0).abs() < 1e-12, "s(t_f) = 1");
}

/// `servocell plan` on a solid of revolution: the quadrangle's planned trajectories start
/// at the initial view's quadrangle and end at the goal's, the helix path ends at the
/// goal pose (scaled), and fov.json reports the margin and the singular planes.
#[test]
fn plan_writes_the_coaxial_helix_and_its_fov_report() {
    let dir = tmpdir("plan-coaxial");
    let o = servocell(&[
        "plan",
        scenario("coaxial_axis_target.toml").to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fov: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("fov.json")).unwrap()).unwrap();
    assert_eq!(fov["chosen"], "coaxial_helix_target");
    assert!(fov["min_margin_px"].as_f64().unwrap() > fov["required_margin_px"].as_f64().unwrap());
    assert_eq!(fov["feasible"], true);
    assert!(fov["singular_planes"].is_object(), "{fov}");
    let traj = std::fs::read_to_string(dir.join("trajectories.csv")).unwrap();
    assert_eq!(traj.lines().count(), 1 + 601 * 4);
    let rows: Vec<Vec<f64>> = traj
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    // x_d(t_f) is the goal quadrangle the loop servos to: s = 1, ẋ_d = 0.
    for r in &rows[rows.len() - 4..] {
        assert!((r[1] - 1.0).abs() < 1e-12);
        assert!(r[7].abs() < 1e-9 && r[8].abs() < 1e-9, "{r:?}");
    }
    let path = std::fs::read_to_string(dir.join("camera_path.csv")).unwrap();
    let first: Vec<f64> = path
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    assert!(
        first[2..5].iter().all(|x| x.abs() < 1e-12),
        "starts at C_i: {first:?}"
    );
}

#[test]
fn validate_accepts_shipped_scenarios() {
    for entry in std::fs::read_dir(common::root().join("scenarios")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let o = servocell(&["validate", p.to_str().unwrap()]);
            assert!(o.status.success(), "{}: {}", p.display(), stderr(&o));
        }
    }
}

/// Each bad input: exit code 2, no panic, and a message with the file, field and reason.
#[test]
fn bad_inputs_name_file_field_and_reason() {
    let cases = [
        (
            "unknown",
            "seed = 1",
            "seed = 1\nspeed = 3",
            &["speed", "unknown field"][..],
        ),
        (
            "nan",
            "fx = 458.0",
            "fx = nan",
            &["camera.fx", "finite"][..],
        ),
        (
            "zero_fx",
            "fx = 458.0",
            "fx = 0.0",
            &["camera.fx", "positive"][..],
        ),
        (
            "zero_width",
            "width = 640",
            "width = 0",
            &["camera.width", "at least 1 pixel"][..],
        ),
        (
            "negative_side",
            "square_side_m = 0.4",
            "square_side_m = -0.4",
            &["target.square_side_m", "positive"][..],
        ),
        (
            "missing_goal",
            "[poses.goal]",
            "[poses.goal_pose]",
            &["goal"][..],
        ),
        (
            "behind",
            "position_m = [-0.6, 0.7, -1.0]",
            "position_m = [-0.6, 0.7, 1.0]",
            &[
                "poses.initial",
                "behind the camera",
                "at depth -",
                "turn the camera",
            ][..],
        ),
        (
            "out_of_view",
            "position_m = [-0.6, 0.7, -1.0]",
            "position_m = [-3.6, 0.7, -1.0]",
            &[
                "poses.initial",
                "outside the image",
                "px past the",
                "edge",
                "move it back",
            ][..],
        ),
        (
            "euler",
            "euler = \"zyz\"",
            "euler = \"xyz\"",
            &["euler", "zyz"][..],
        ),
        (
            "gain",
            "gain = 2.0",
            "gain = 90.0",
            &["control.gain", "below 1"][..],
        ),
        ("malformed", "[camera]", "[camera", &["parse error"][..]),
        (
            "variant",
            "variant = \"auto\"",
            "variant = \"sideways\"",
            &["sideways", "expected auto"][..],
        ),
        (
            "three_points",
            "square_side_m = 0.4",
            "points = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]",
            &["target.points", "at least 4"][..],
        ),
        (
            "collinear",
            "square_side_m = 0.4",
            "points = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, 0.1, 0.0]]",
            &["target.points", "collinear"][..],
        ),
        (
            "duplicate",
            "square_side_m = 0.4",
            "points = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]",
            &["target.points[2]", "duplicates point 1"][..],
        ),
        (
            "not_planar",
            "square_side_m = 0.4",
            "points = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.1, 0.05], [0.0, 0.1, 0.0]]",
            &["target.points[2]", "z = 0"][..],
        ),
        (
            "self_calibration_planar",
            "[camera]",
            "[self_calibration]\nprincipal_point_prior_px = 20.0\n\n[camera]",
            &["self_calibration", "coaxial targets only"][..],
        ),
    ];
    for (tag, from, to, needles) in cases {
        let path = variant_of_sim1(tag, from, to);
        for cmd in ["validate", "run", "plan"] {
            let mut args = vec![cmd, path.to_str().unwrap()];
            let out_dir = path.parent().unwrap().join("out");
            if cmd != "validate" {
                args.extend(["--out", out_dir.to_str().unwrap()]);
            }
            let o = servocell(&args);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{tag} {cmd}: {err}");
            assert!(!err.contains("panicked"), "{tag} {cmd}: {err}");
            assert!(
                err.contains(path.to_str().unwrap()),
                "{tag} {cmd}: message does not name the file: {err}"
            );
            for n in needles {
                assert!(err.contains(n), "{tag} {cmd}: message lacks `{n}`: {err}");
            }
        }
    }
}

/// `sim_nonplanar.toml` sensed `rendered`, with the first `from` replaced by `to`.
fn rendered_nonplanar(tag: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(scenario("sim_nonplanar.toml")).unwrap();
    assert!(text.contains(from), "sim_nonplanar has no `{from}`");
    let text =
        text.replacen(from, to, 1)
            .replacen("kind = \"projected\"", "kind = \"rendered\"", 1);
    let path = tmpdir(tag).join("bad.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn bad_nonplanar_targets_name_file_field_and_reason() {
    let text = std::fs::read_to_string(scenario("sim_nonplanar.toml")).unwrap();
    let start = text.find("points = [").unwrap();
    let end = start + text[start..].find("]\n\n").unwrap() + 2;
    let with_points = |tag: &str, points: &[[f64; 3]]| -> PathBuf {
        let list: Vec<String> = points
            .iter()
            .map(|p| format!("[{}, {}, {}]", p[0], p[1], p[2]))
            .collect();
        let path = tmpdir(tag).join("bad.toml");
        let body = format!(
            "{}points = [{}]\n{}",
            &text[..start],
            list.join(", "),
            &text[end..]
        );
        std::fs::write(&path, body).unwrap();
        path
    };
    // Nine points of one face, not collinear.
    let flat: Vec<[f64; 3]> = (0..9)
        .map(|j| {
            let j = j as f64;
            [0.1, -0.08 + 0.02 * j, 0.01 * ((j * j) % 7.0) - 0.03]
        })
        .collect();
    let cases = [
        (
            with_points("np_few", &[[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1], [0.1, 0.05, 0.02]]),
            &["target.points", "at least 8 points", "§3.3.1.1"][..],
        ),
        (
            with_points("np_coplanar", &flat),
            &["target.points", "one plane", "kind = \"planar\""][..],
        ),
        (
            rendered_nonplanar("np_rendered_no_solid", "[[target.boxes]]\nmin_m = [-0.1, -0.1, -0.1]\nmax_m = [0.1, 0.1, 0.1]\n", ""),
            &["target.boxes", "missing", "faces of its solid"][..],
        ),
        (
            rendered_nonplanar("np_rendered_marker", "[sensing]", "[render]\nmarker_point = 12\n\n[sensing]"),
            &["render.marker_point", "one of the 12 target points"][..],
        ),
        (
            variant_of_nonplanar(
                "np_no_parallax",
                "position_m = [0.6700, 0.4020, 0.4467]\neuler = \"zyz\"\nangles_deg = [-149.0362, 119.7550, 70.0]",
                "position_m = [0.3575, 0.325, 0.39]\neuler = \"zyz\"\nangles_deg = [-137.7263, 128.9107, 30.0]",
            ),
            &["target.points", "parallax"][..],
        ),
        (
            variant_of_nonplanar(
                "np_hidden",
                "position_m = [0.6700, 0.4020, 0.4467]\neuler = \"zyz\"\nangles_deg = [-149.0362, 119.7550, 70.0]",
                "position_m = [0.7, 0.5, 0.06]\neuler = \"zyz\"\nangles_deg = [-144.4623, 93.9898, 70.0]",
            ),
            &["poses.initial", "target points 8, 9, 10, 11", "hidden by the target's own solid", "move the camera"][..],
        ),
        (
            variant_of_nonplanar("np_box_off", "max_m = [0.1, 0.1, 0.1]", "max_m = [0.1, 0.1, 0.12]"),
            &["target.points[8]", "on no face of target.boxes"][..],
        ),
        (
            variant_of_nonplanar("np_box_empty", "max_m = [0.1, 0.1, 0.1]", "max_m = [0.1, -0.1, 0.1]"),
            &["target.boxes[0]", "below max_m"][..],
        ),
        (
            variant_of_nonplanar("np_box_edge", "[0.100, -0.060, -0.050]", "[0.100, -0.060, -0.100]"),
            &["target.points[0]", "on an edge"][..],
        ),
    ];
    for (path, needles) in cases {
        let o = servocell(&["validate", path.to_str().unwrap()]);
        let err = stderr(&o);
        let tag = path.display();
        assert_eq!(o.status.code(), Some(2), "{tag}: {err}");
        assert!(!err.contains("panicked"), "{tag}: {err}");
        assert!(err.contains(path.to_str().unwrap()), "{tag}: {err}");
        for n in needles {
            assert!(err.contains(n), "{tag}: message lacks `{n}`: {err}");
        }
    }
    // An auxiliary view is accepted, said to be unused.
    let path = variant_of_nonplanar(
        "np_auxiliary",
        "[sensing]",
        "[poses.auxiliary]\nposition_m = [0.5, 0.3, 0.4]\neuler = \"zyz\"\nangles_deg = [-150.0, 120.0, 0.0]\n\n[sensing]",
    );
    let out_dir = path.parent().unwrap().join("out");
    let o = servocell(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "auxiliary: {err}");
    assert!(err.contains("poses.auxiliary is not used"), "{err}");
    let summary = std::fs::read_to_string(out_dir.join("summary.json")).unwrap();
    assert!(summary.contains("poses.auxiliary is not used"), "{summary}");
}

#[test]
fn missing_file_is_an_error_not_a_panic() {
    let o = servocell(&["validate", "/nonexistent/scenario.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/scenario.toml"));
}

/// A PNG of binary discs centred on pixel centres (so each centroid is its centre
/// exactly, by symmetry): a ring marker at (100, 100) and plain discs elsewhere.
fn write_dots_png(path: &Path) {
    let discs = [
        (100.0, 100.0, 12.0, 6.0),
        (300.0, 110.0, 10.0, 0.0),
        (290.0, 300.0, 11.0, 0.0),
        (120.0, 280.0, 9.0, 0.0),
    ];
    let img = image::GrayImage::from_fn(400, 400, |x, y| {
        let inside = discs.iter().any(|&(cx, cy, r, h)| {
            let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
            d <= r && d > h
        });
        image::Luma([if inside { 20 } else { 230 }])
    });
    img.save(path).unwrap();
}

#[test]
fn detect_prints_dots_marker_and_order() {
    let dir = tmpdir("detect");
    let png = dir.join("dots.png");
    write_dots_png(&png);
    let o = servocell(&["detect", png.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let dots = v["dots"].as_array().unwrap();
    assert_eq!(dots.len(), 4);
    let marker: Vec<_> = dots.iter().filter(|d| d["marker"] == true).collect();
    assert_eq!(marker.len(), 1);
    let c = marker[0]["centre"].as_array().unwrap();
    assert!((c[0].as_f64().unwrap() - 100.0).abs() < 1e-6);
    assert!((c[1].as_f64().unwrap() - 100.0).abs() < 1e-6);
    // The rim ellipse of the marker: a circle of the radius of equal area, √(442/π) ≈ 11.86
    // for the 442 pixels of a binary disc of radius 12.
    let e = &marker[0]["ellipse"];
    assert!(
        (e["semi_major"].as_f64().unwrap() - 11.86).abs() < 0.2,
        "{e}"
    );
    assert!(
        (e["semi_minor"].as_f64().unwrap() - 11.86).abs() < 0.2,
        "{e}"
    );
    assert!(marker[0]["conic"].as_array().unwrap().len() == 3);
    // Order: marker first, then by positive orientation in (u, v) — clockwise as seen on
    // screen, since v points down.
    let order: Vec<usize> = v["order"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect();
    let at = |i: usize| {
        let c = dots[i]["centre"].as_array().unwrap();
        (c[0].as_f64().unwrap(), c[1].as_f64().unwrap())
    };
    let seq: Vec<_> = order.iter().map(|&i| at(i)).collect();
    let expect = [
        (100.0, 100.0),
        (300.0, 110.0),
        (290.0, 300.0),
        (120.0, 280.0),
    ];
    for (got, want) in seq.iter().zip(expect) {
        assert!(
            (got.0 - want.0).abs() < 1e-6 && (got.1 - want.1).abs() < 1e-6,
            "{seq:?}"
        );
    }
    let table = servocell(&["detect", png.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("4 dots") && text.contains("marker"), "{text}");
    let missing = servocell(&["detect", "no/such.png"]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(stderr(&missing).contains("no/such.png"));
}

/// `servocell detect` over a folder and a list of images in one process: one JSON
/// line per image with its time; an unreadable image is named (stderr and its line),
/// the others are still measured, exit 2; an empty folder is refused.
#[test]
fn detect_runs_over_a_folder_and_a_list_and_names_bad_images() {
    let dir = tmpdir("detect-batch");
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    write_dots_png(&frames.join("000000.png"));
    write_dots_png(&frames.join("000001.png"));
    std::fs::write(frames.join("000002.png"), b"not a png").unwrap();
    std::fs::write(frames.join("notes.txt"), b"ignored").unwrap();
    let o = servocell(&["detect", frames.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3, "one line per PNG, by name");
    for (k, l) in lines.iter().enumerate() {
        assert!(l["image"]
            .as_str()
            .unwrap()
            .ends_with(&format!("00000{k}.png")));
        assert!(l["time_ms"].as_f64().unwrap() > 0.0);
    }
    for l in &lines[..2] {
        assert_eq!(l["detection"]["dots"].as_array().unwrap().len(), 4);
        assert!(l.get("error").is_none());
    }
    assert!(lines[2].get("detection").is_none());
    assert!(lines[2]["error"].as_str().unwrap().contains("000002.png"));
    assert!(stderr(&o).contains("000002.png") && stderr(&o).contains("1 of 3"));
    // A list of files: every one good, exit 0; the table form names each image.
    let a = frames.join("000000.png");
    let b = frames.join("000001.png");
    let o = servocell(&["detect", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(text.matches("== ").count(), 2, "{text}");
    assert!(text.contains("000001.png") && text.contains(" ms)") && text.contains("4 dots"));
    // An empty folder, and a missing path, are refused by name.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = servocell(&["detect", empty.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("empty") && stderr(&o).contains("no PNG"));
    let o = servocell(&["detect", a.to_str().unwrap(), "no/such/folder"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no/such/folder"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `servocell render` of a coaxial scenario, then `servocell detect --target coaxial`:
/// the two circles and `p_r` where the target's projection puts them.
#[test]
fn detect_measures_a_rendered_coaxial_target() {
    let dir = tmpdir("detect-coaxial");
    let png = dir.join("goal.png");
    let path = scenario("coaxial_rendered.toml");
    let r = servocell(&[
        "render",
        path.to_str().unwrap(),
        "--pose",
        "goal",
        "--out",
        png.to_str().unwrap(),
    ]);
    if !r.status.success() && common::may_skip_without_gpu() {
        eprintln!("SKIPPED: {}", stderr(&r));
        return;
    }
    assert!(r.status.success(), "{}", stderr(&r));
    let o = servocell(&[
        "detect",
        png.to_str().unwrap(),
        "--target",
        "coaxial",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let c = &v["coaxial"];
    assert!(c.is_object(), "{v}");
    // The truth from the scenario's camera and goal pose.
    let s = servocell::scenario::Scenario::load(&path).unwrap();
    let t = s.coaxial.unwrap();
    let cft = s.target_from_goal.inverse();
    let pr = s.camera.project(&(cft * t.reference_point())).unwrap();
    let got = c["reference"].as_array().unwrap();
    let d = ((got[0].as_f64().unwrap() - pr.x).powi(2) + (got[1].as_f64().unwrap() - pr.y).powi(2))
        .sqrt();
    assert!(d < 0.5, "p_r {d} px from its projection");
    for (name, circle) in [("upper", t.circles[0]), ("lower", t.circles[1])] {
        assert!(
            c[name]["edge_points"].as_u64().unwrap() > 100,
            "{name}: {}",
            c[name]
        );
        // The ellipse's centre against the projected circle's (centre of the conic).
        let truth = circle
            .image(&s.camera.intrinsics.matrix(), &s.target_from_goal)
            .unwrap();
        let inv = truth.try_inverse().unwrap();
        let centre = (inv[(0, 2)] / inv[(2, 2)], inv[(1, 2)] / inv[(2, 2)]);
        let e = &c[name]["ellipse"]["centre"];
        let (u, w) = (e[0].as_f64().unwrap(), e[1].as_f64().unwrap());
        assert!(
            (u - centre.0).abs() < 0.3 && (w - centre.1).abs() < 0.3,
            "{name}: centre ({u}, {w}) against {centre:?}"
        );
    }
    let table = servocell(&["detect", png.to_str().unwrap(), "--target", "coaxial"]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(
        text.contains("upper circle") && text.contains("reference point p_r"),
        "{text}"
    );
}

/// `servocell sweep` on two shards, then `sweep merge`, gives the files of one unsharded
/// sweep byte for byte; every row names its status and, for a failure, why.
#[test]
fn sweep_shards_merge_into_the_unsharded_files() {
    let sweep = common::root().join("scenarios/sweeps/coaxial_noise_ci.toml");
    let sweep = sweep.to_str().unwrap();
    let (whole, shards) = (tmpdir("sweep-whole"), tmpdir("sweep-shards"));
    let unsharded = servocell(&[
        "sweep",
        sweep,
        "--trials",
        "2",
        "--out",
        whole.to_str().unwrap(),
    ]);
    assert!(unsharded.status.success(), "{}", stderr(&unsharded));
    for k in ["0/2", "1/2"] {
        let o = servocell(&[
            "sweep",
            sweep,
            "--trials",
            "2",
            "--shard",
            k,
            "--out",
            shards.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(shards.join("trials-0-of-2.csv").exists() && shards.join("trials-1-of-2.csv").exists());
    // One shard alone is incomplete: merge names what is missing.
    let lone = tmpdir("sweep-lone");
    std::fs::copy(
        shards.join("trials-1-of-2.csv"),
        lone.join("trials-1-of-2.csv"),
    )
    .unwrap();
    let o = servocell(&["sweep", "merge", lone.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("incomplete"), "{}", stderr(&o));
    let merged = servocell(&["sweep", "merge", shards.to_str().unwrap()]);
    assert!(merged.status.success(), "{}", stderr(&merged));
    // Both print the same line per noise level.
    let levels = |o: &Output| -> Vec<String> {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| l.starts_with("sigma_px = "))
            .map(str::to_owned)
            .collect()
    };
    assert_eq!(levels(&merged).len(), 3);
    assert_eq!(levels(&merged), levels(&unsharded));
    for f in ["trials.csv", "aggregate.csv", "aggregate.json"] {
        let (a, b) = (
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(shards.join(f)).unwrap(),
        );
        assert!(
            a == b,
            "{f} differs between the unsharded and the merged sweep"
        );
    }
    for f in ["monte_carlo.svg", "monte_carlo.png"] {
        assert!(shards.join(f).exists(), "merge wrote no {f}");
    }
    let trials = std::fs::read_to_string(whole.join("trials.csv")).unwrap();
    let mut lines = trials.lines();
    assert_eq!(lines.next().unwrap(), "index,task,arm,seed,sigma_px,status,translation_error_mm,rotation_error_deg,final_image_rms_px,sim_time_s,retreat_m,translation_error_percent,rotation_error_percent,fx_rel_error,fy_rel_error,skew_rel_error,cx_rel_error,cy_rel_error,detail");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 6, "3 noise levels × 2 trials");
    for r in rows {
        let c: Vec<&str> = r.splitn(19, ',').collect();
        assert!(["converged", "timeout"].contains(&c[5]), "{r}");
        // The run's own account of how it ended, in CSV quotes.
        assert!(
            c[18].len() > 2 && c[18].starts_with('"') && c[18].ends_with('"'),
            "{r}"
        );
    }
    for d in [whole, shards, lone] {
        std::fs::remove_dir_all(d).ok();
    }
}

/// `self_calibration.principal_point_prior_px` and a sweep file's override of it are
/// standard deviations: anything else is refused by field, not run.
#[test]
fn the_principal_point_prior_must_be_a_standard_deviation() {
    let dir = tmpdir("pp-prior");
    let text = std::fs::read_to_string(scenario("coaxial_online_noise.toml")).unwrap();
    let with_prior = |name: &str, sigma: &str| {
        let path = dir.join(name);
        std::fs::write(
            &path,
            format!("{text}\n[self_calibration]\nprincipal_point_prior_px = {sigma}\n"),
        )
        .unwrap();
        path
    };
    let bad = with_prior("bad_prior.toml", "-3.0");
    let o = servocell(&["validate", bad.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("self_calibration.principal_point_prior_px") && err.contains("-3"),
        "{err}"
    );
    let good = with_prior("good_prior.toml", "20.0");
    let o = servocell(&["validate", good.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The summary says which prior the run used.
    let run_dir = dir.join("run");
    let o = servocell(&[
        "run",
        good.to_str().unwrap(),
        "--out",
        run_dir.to_str().unwrap(),
        "--no-mcap",
        "--no-plots",
    ]);
    assert!(o.status.code().is_some_and(|c| c != 2), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["coaxial"]["principal_point_prior_px"], 20.0);
    let sweep = dir.join("sweep.toml");
    let base = scenario("coaxial_online_noise.toml");
    std::fs::write(
        &sweep,
        format!(
            "scenario = {:?}\ntrials = 1\n[set]\n\"self_calibration.principal_point_prior_px\" = 0.0\n",
            base.to_str().unwrap()
        ),
    )
    .unwrap();
    let o = servocell(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("principal_point_prior_px") && err.contains(sweep.to_str().unwrap()),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `run --frames` renders the camera at every step after the run and names the adapter
/// in the summary (skipped without any graphics adapter when SERVOCELL_ALLOW_NO_GPU=1).
#[test]
fn run_frames_writes_one_png_per_step_and_names_the_adapter() {
    let dir = tmpdir("frames");
    let path = variant_of_sim1("frames", "max_time_s = 30.0", "max_time_s = 0.1");
    let o = servocell(&[
        "-q",
        "run",
        path.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--frames",
        "--no-mcap",
        "--no-plots",
    ]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    if !o.status.success() && stderr(&o).contains("adapter") {
        assert!(common::may_skip_without_gpu(), "{}", stderr(&o));
        eprintln!("SKIPPED: no graphics adapter");
        return;
    }
    assert_eq!(
        o.status.code(),
        Some(1),
        "a 0.1 s run ends as timeout: {}",
        stderr(&o)
    );
    assert_eq!(summary["status"], "timeout");
    let steps = summary["steps"].as_u64().unwrap() as usize + 1;
    let frames = std::fs::read_dir(dir.join("frames")).unwrap().count();
    assert_eq!(frames, steps);
    assert!(summary["render"]["adapter"].is_string(), "{summary}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(&format!("wrote {frames} frames")),
        "{stdout}"
    );
}

/// `package://` meshes found through `ROS_PACKAGE_PATH`; the warnings are printed on
/// stderr at load and listed in summary.json.
#[test]
fn ros_package_path_resolves_package_meshes_and_warnings_are_shown() {
    let root = common::root().join("tests/data");
    let text = std::fs::read_to_string(root.join("gripper_arm.toml")).unwrap();
    let urdf = root.join("robots/gripper_arm.urdf");
    let text = text
        .replace(
            "\"robots/gripper_arm.urdf\"",
            &format!("{:?}", urdf.to_str().unwrap()),
        )
        .lines()
        .filter(|l| !l.starts_with("package_paths"))
        .collect::<Vec<_>>()
        .join("\n");
    let dir = tmpdir("ros-package-path");
    let scenario = dir.join("gripper.toml");
    std::fs::write(&scenario, text).unwrap();
    let run = |env: Option<&Path>, out: &str| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_servocell"));
        c.args([
            "run",
            scenario.to_str().unwrap(),
            "--no-mcap",
            "--no-plots",
            "--out",
        ])
        .arg(dir.join(out))
        .env_remove("ROS_PACKAGE_PATH")
        .env_remove("RUST_LOG");
        if let Some(p) = env {
            c.env("ROS_PACKAGE_PATH", format!("/nonexistent:{}", p.display()));
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(out).join("summary.json")).unwrap(),
        )
        .unwrap();
        (stderr(&o), summary)
    };
    let (err, summary) = run(Some(&root.join("robots/packages")), "found");
    assert!(!err.contains("palm.stl"), "{err}");
    assert!(err.contains("held rigid at 0.02 m"), "{err}");
    let warnings = summary["warnings"].as_array().unwrap();
    assert_eq!(warnings.len(), 4, "{warnings:?}");
    let (err, summary) = run(None, "missing");
    assert!(
        err.contains("package `servocell_test_gripper` not found"),
        "{err}"
    );
    let warnings = summary["warnings"].as_array().unwrap();
    assert!(
        warnings.iter().any(|w| {
            let w = w.as_str().unwrap();
            w.contains("package `servocell_test_gripper` not found")
                && (w.contains("replaced by a 5 cm box")
                    || w.contains("replaced by the link's collision geometry"))
        }),
        "{warnings:?}"
    );
}

/// `validate --explain` writes every camera pose both ways; the look-at it prints, put
/// back into the scenario, is the same camera.
#[test]
fn validate_explain_prints_each_pose_both_ways() {
    let path = scenario("sim_nonplanar.toml");
    let o = servocell(&["validate", "--explain", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).into_owned() + &stderr(&o);
    let line = out
        .lines()
        .find(|l| l.starts_with("poses.initial:"))
        .unwrap_or_else(|| panic!("no initial pose in {out}"));
    assert!(
        line.contains("zyz angles_deg = [-149.036200, 119.755000, 70.000000]"),
        "{line}"
    );
    assert!(line.contains("rpy angles_deg"), "{line}");
    let look_at = &line[line.find("look_at = ").unwrap()..];
    let text = std::fs::read_to_string(&path).unwrap();
    let initial = "[poses.initial]\nposition_m = [0.6700, 0.4020, 0.4467]\neuler = \"zyz\"\nangles_deg = [-149.0362, 119.7550, 70.0]";
    assert!(text.contains(initial));
    let dir = tmpdir("explain");
    let looked = dir.join("looked.toml");
    std::fs::write(
        &looked,
        text.replace(initial, &format!("[poses.initial]\n{look_at}")),
    )
    .unwrap();
    let a = servocell::scenario::Scenario::load(&path).unwrap();
    let b = servocell::scenario::Scenario::load(&looked).unwrap_or_else(|e| panic!("{e}"));
    let d = (a.target_from_initial.inverse() * b.target_from_initial).to_homogeneous()
        - nalgebra::Matrix4::identity();
    assert!(d.norm() < 1e-5, "{d}");
}

/// A run's folder never mixes two runs: a rerun without plots or MCAP removes the
/// earlier run's, leaves files of one's own alone, and the default folder is named after
/// the file, not its `name` field.
#[test]
fn a_rerun_leaves_no_outputs_of_the_earlier_run() {
    let dir = tmpdir("rerun");
    let scenario_copy = dir.join("my_copy.toml");
    std::fs::copy(scenario("pure_translation.toml"), &scenario_copy).unwrap();
    let out = dir.join("out");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            scenario_copy.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ];
        args.extend_from_slice(extra);
        let o = servocell(&args);
        assert!(o.status.code().is_some(), "{}", stderr(&o));
    };
    run(&[]);
    assert!(out.join("run.mcap").exists() && out.join("plots").is_dir());
    std::fs::write(out.join("my_notes.txt"), "mine").unwrap();
    run(&["--no-plots", "--no-mcap"]);
    assert!(out.join("summary.json").exists() && out.join("trace.csv").exists());
    assert!(
        !out.join("run.mcap").exists(),
        "the earlier run's MCAP was left"
    );
    assert!(
        !out.join("plots").exists(),
        "the earlier run's plots were left"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("my_notes.txt")).unwrap(),
        "mine"
    );
    // The default folder is out/<file stem> (under the working directory).
    let o = Command::new(env!("CARGO_BIN_EXE_servocell"))
        .current_dir(&dir)
        .args(["run", "my_copy.toml", "-q", "--no-mcap", "--no-plots"])
        .output()
        .unwrap();
    assert!(o.status.code().is_some());
    assert!(
        dir.join("out/my_copy/summary.json").exists(),
        "{}",
        stderr(&o)
    );
}

/// `[record] image_rate_hz` sets the MCAP's camera images per simulated second, and
/// `--image-rate` overrides it; a rate that is not positive is refused by field.
#[test]
fn the_image_rate_is_a_scenario_field_the_command_line_overrides() {
    let dir = tmpdir("image_rate");
    let text = std::fs::read_to_string(scenario("pure_translation.toml")).unwrap();
    let file = dir.join("rate.toml");
    std::fs::write(&file, format!("{text}\n[record]\nimage_rate_hz = 2.0\n")).unwrap();
    let images = |extra: &[&str]| -> (f64, f64) {
        let out = dir.join("out");
        let mut args = vec![
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
            "--no-plots",
        ];
        args.extend_from_slice(extra);
        let o = servocell(&args);
        assert!(o.status.code().is_some(), "{}", stderr(&o));
        let bytes = std::fs::read(out.join("run.mcap")).unwrap();
        let n = mcap::MessageStream::new(&bytes)
            .unwrap()
            .filter(|m| m.as_ref().is_ok_and(|m| m.channel.topic == "/camera/image"))
            .count() as f64;
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        (n, summary["sim_time_s"].as_f64().unwrap())
    };
    let (n, t) = images(&[]);
    assert!((n - 2.0 * t).abs() <= 2.0, "{n} images in {t} s at 2 Hz");
    let (n, t) = images(&["--image-rate", "5"]);
    assert!((n - 5.0 * t).abs() <= 2.0, "{n} images in {t} s at 5 Hz");
    std::fs::write(&file, format!("{text}\n[record]\nimage_rate_hz = 0.0\n")).unwrap();
    let o = servocell(&["validate", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("record.image_rate_hz"),
        "{}",
        stderr(&o)
    );
}

/// `servocell render` of a scenario whose goal view loses a point past the top edge:
/// the view is rendered all the same, framed in red with the validation's message over
/// it; the command names the field on stderr and exits 2. A file whose target cannot be
/// built is refused without an image.
#[test]
fn render_of_an_invalid_scenario_draws_the_view_marked_with_what_is_wrong() {
    let path = variant_of_sim1(
        "render-invalid",
        "position_m = [1.5, 2.8, -3.0]",
        "position_m = [1.9, 2.8, -3.0]",
    );
    let png = path.with_file_name("goal.png");
    let r = servocell(&[
        "render",
        path.to_str().unwrap(),
        "--pose",
        "goal",
        "--out",
        png.to_str().unwrap(),
    ]);
    if !png.exists() && common::may_skip_without_gpu() {
        eprintln!("SKIPPED: {}", stderr(&r));
        return;
    }
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    let err = stderr(&r);
    assert!(
        err.contains("field `poses.goal`") && err.contains("past the top edge"),
        "{err}"
    );
    assert!(err.contains("rendered all the same"), "{err}");
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.get_pixel(1, 240).0, [230, 30, 30], "the red frame");
    assert_eq!(img.get_pixel(320, 478).0, [230, 30, 30]);
    let text = (4..40)
        .flat_map(|y| (4..636).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let p = img.get_pixel(x, y).0;
            p[0] > 150 && p[1] < 140
        })
        .count();
    assert!(text > 100, "{text} pixels of the message");
    // Nothing to draw: refused, no image.
    let bad = variant_of_sim1(
        "render-unbuildable",
        "square_side_m",
        "square_side_m = -1.0\n#",
    );
    let png = bad.with_file_name("goal.png");
    let r = servocell(&[
        "render",
        bad.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(
        stderr(&r).contains("target.square_side_m"),
        "{}",
        stderr(&r)
    );
    assert!(!png.exists());
}

/// A GIF named by `--gif` is the run's own: a run that ends before its first frame (a
/// plan refused before the arm moves) leaves no GIF there, not an empty file nor the
/// earlier run's.
#[test]
fn a_run_without_frames_leaves_no_gif() {
    let dir = tmpdir("gif-none");
    let gif = dir.join("run.gif");
    let o = servocell(&[
        "run",
        scenario("sim1_planar.toml").to_str().unwrap(),
        "--out",
        dir.join("a").to_str().unwrap(),
        "--no-plots",
        "--no-mcap",
        "--gif",
        gif.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::metadata(&gif).unwrap().len() > 1000);
    let refused = common::root().join("tests/data/robot_exp01_as_printed.toml");
    let o = servocell(&[
        "run",
        refused.to_str().unwrap(),
        "--out",
        dir.join("b").to_str().unwrap(),
        "--no-plots",
        "--no-mcap",
        "--gif",
        gif.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "its [expect] is plan_infeasible: {}",
        stderr(&o)
    );
    assert!(!gif.exists(), "a GIF of no frames was left");
    assert!(!String::from_utf8_lossy(&o.stdout).contains("run.gif"));
}

/// `--out` means one thing for every command: `run` and `plan` write into the folder
/// (default `out/<scenario file stem>` under the working directory), `render` writes its
/// PNG into a folder given as one, or to the file named.
#[test]
fn out_names_a_folder_for_every_command_and_defaults_alike() {
    let dir = tmpdir("out-alike");
    let sim1 = scenario("sim1_planar.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_servocell"))
        .current_dir(&dir)
        .args(["plan", sim1.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("out/sim1_planar/fov.json").is_file());
    assert!(dir.join("out/sim1_planar/trajectories.csv").is_file());
    let folder = dir.join("renders");
    std::fs::create_dir_all(&folder).unwrap();
    for (out, expect) in [
        (
            folder.to_str().unwrap().to_owned(),
            folder.join("render_goal_camera.png"),
        ),
        (
            format!("{}/new/", dir.display()),
            dir.join("new/render_goal_camera.png"),
        ),
        (
            dir.join("g.png").to_str().unwrap().to_owned(),
            dir.join("g.png"),
        ),
    ] {
        let o = servocell(&[
            "render",
            sim1.to_str().unwrap(),
            "--pose",
            "goal",
            "--out",
            &out,
        ]);
        if !o.status.success() && common::may_skip_without_gpu() {
            eprintln!("SKIPPED: {}", stderr(&o));
            return;
        }
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(expect.is_file(), "{out}: no {}", expect.display());
    }
}
