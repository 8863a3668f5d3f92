//! Recording and inspection: every MCAP is read back with the mcap crate's
//! reader; plots, the GIF and the Monte Carlo figure are checked on disk.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;
use servocell::foxglove::{base64_decode, nanos};
use servocell::observe::{RunContext, RunObserver, StepExtras};
use servocell::outcome::Status;
use servocell::record::mcap_recorder::topics;
use servocell::record::{write_monte_carlo_plot, McapOptions, McapRecorder, MonteCarloPoint};
use servocell::scenario::Scenario;
use servocell::servo::{run, RunOptions, RunOutput};
use servocell::session::{record_run, OutputOptions, RunFiles};

use common::json_schema::{published, validate};
use common::protobuf::message_json;
use common::{scenario_path, tmpdir};

/// sim1 with `from` replaced by `to`.
fn sim1_with(from: &str, to: &str) -> Scenario {
    let path = scenario_path("sim1_planar.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains(from), "sim1 has no `{from}`");
    Scenario::from_toml(&text.replacen(from, to, 1), &path).unwrap()
}

/// What a file holds, per topic.
#[derive(Debug, Default)]
struct TopicLog {
    schema: String,
    schema_encoding: String,
    message_encoding: String,
    log_times: Vec<u64>,
    messages: Vec<Value>,
}

/// Read every message, validate each against its schema, and group by topic.
fn read_mcap(path: &Path) -> BTreeMap<String, TopicLog> {
    let bytes = std::fs::read(path).unwrap();
    // Finalized: the summary section is there and counts every message.
    let summary = mcap::Summary::read(&bytes)
        .expect("a readable summary")
        .expect("the file has a summary section (it was finalized)");
    let stats = summary.stats.expect("statistics");
    let mut topics: BTreeMap<String, TopicLog> = BTreeMap::new();
    let mut count = 0u64;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.expect("a valid message");
        count += 1;
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        // A JSON channel's own schema; a protobuf one's, decoded by its descriptor,
        // against the published JSON schema of the same name.
        let schema_json: Value = match schema.encoding.as_str() {
            "protobuf" => published(&schema.name),
            _ => serde_json::from_slice(&schema.data).expect("schema is JSON"),
        };
        let value = message_json(schema, &m.channel.message_encoding, &m.data);
        if let Err(e) = validate(&schema_json, &value, &m.channel.topic) {
            panic!("{} ({}): {e}", m.channel.topic, schema.name);
        }
        let log = topics.entry(m.channel.topic.clone()).or_default();
        log.schema = schema.name.clone();
        log.schema_encoding = schema.encoding.clone();
        log.message_encoding = m.channel.message_encoding.clone();
        assert_eq!(m.log_time, m.publish_time);
        log.log_times.push(m.log_time);
        log.messages.push(value);
    }
    assert_eq!(count, stats.message_count);
    topics
}

/// A message without its timestamps.
fn unstamped(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| k.as_str() != "timestamp")
                .map(|(k, x)| (k.clone(), unstamped(x)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(unstamped).collect()),
        _ => v.clone(),
    }
}

fn record(scenario: &Scenario, tag: &str, gif: bool) -> (RunOutput, RunFiles, PathBuf) {
    record_with(scenario, tag, gif, McapOptions::default())
}

fn record_with(
    scenario: &Scenario,
    tag: &str,
    gif: bool,
    mcap: McapOptions,
) -> (RunOutput, RunFiles, PathBuf) {
    let dir = tmpdir(tag);
    let mut out = OutputOptions::in_dir(&dir);
    out.mcap_options = mcap;
    out.quiet = true;
    if gif {
        out.gif = Some(dir.join("camera.gif"));
    }
    let (output, files) = record_run(scenario, &RunOptions::default(), &out).unwrap();
    (output, files, dir)
}

#[test]
fn sim1_mcap_has_foxglove_channels_one_message_per_step_and_valid_json() {
    let s = Scenario::load(&scenario_path("sim1_planar.toml")).unwrap();
    let (output, files, dir) = record(&s, "sim1", true);
    assert_eq!(output.summary.status, Status::Converged);
    let steps = output.trace.len();
    assert!(steps > 600, "{steps} steps");
    let (path, stats) = files.mcap.clone().unwrap();
    assert_eq!(path, dir.join("run.mcap"));
    let log = read_mcap(&path);
    assert_eq!(
        stats.messages,
        log.values().map(|l| l.messages.len() as u64).sum::<u64>()
    );

    let expect = [
        (topics::IMAGE, "foxglove.CompressedImage"),
        (topics::CALIBRATION, "foxglove.CameraCalibration"),
        (topics::ANNOTATIONS, "foxglove.ImageAnnotations"),
        (topics::TF, "foxglove.FrameTransform"),
        (topics::PLANNED_PATH, "foxglove.PosesInFrame"),
        (topics::ACTUAL_PATH, "foxglove.PosesInFrame"),
        (topics::SCENE, "foxglove.SceneUpdate"),
        (topics::IMAGE_ERROR, "servocell.ImageError"),
        (topics::TWIST, "servocell.CameraTwist"),
        (topics::DEPTH, "servocell.Depths"),
        (topics::PLANNER, "servocell.PlannerProgress"),
    ];
    for (topic, schema) in expect {
        let l = log
            .get(topic)
            .unwrap_or_else(|| panic!("no channel {topic}"));
        assert_eq!(l.schema, schema, "{topic}");
        // Foxglove's well-known schemas in the SDK's protobuf (the default),
        // servocell's own in JSON.
        let (schema_encoding, message_encoding) = match schema.starts_with("foxglove.") {
            true => ("protobuf", "protobuf"),
            false => ("jsonschema", "json"),
        };
        assert_eq!(l.schema_encoding, schema_encoding, "{topic}");
        assert_eq!(l.message_encoding, message_encoding, "{topic}");
    }
    assert!(
        !log.contains_key(topics::JOINTS),
        "a free camera has no joints"
    );

    // The time series: one message per control step, at the step's simulation time.
    let want: Vec<u64> = output.trace.iter().map(|r| nanos(r.time_s)).collect();
    for topic in [
        topics::IMAGE_ERROR,
        topics::TWIST,
        topics::DEPTH,
        topics::PLANNER,
    ] {
        let l = &log[topic];
        assert_eq!(l.messages.len(), steps, "{topic}");
        assert_eq!(l.log_times, want, "{topic}");
    }
    // The image, its calibration and annotations at 10 Hz by default: the first step,
    // then the first step 0.1 s or more after the last image.
    let mut image_times = Vec::new();
    for r in &output.trace {
        if image_times
            .last()
            .is_none_or(|&last: &f64| r.time_s - last >= 0.1 - 1e-9)
        {
            image_times.push(r.time_s);
        }
    }
    let image_ns: Vec<u64> = image_times.iter().map(|&t| nanos(t)).collect();
    assert!(
        (image_ns.len() as f64 - 10.0 * output.summary.sim_time_s).abs() <= 2.0,
        "{} images in {} s",
        image_ns.len(),
        output.summary.sim_time_s
    );
    for topic in [topics::IMAGE, topics::CALIBRATION, topics::ANNOTATIONS] {
        assert_eq!(log[topic].log_times, image_ns, "{topic}");
    }
    // What does not change (the plan's annotations, the scene, the planned path,
    // world → target) at t = 0 and about every second.
    let sim = output.summary.sim_time_s;
    for topic in [
        topics::PLAN_ANNOTATIONS,
        topics::SCENE,
        topics::PLANNED_PATH,
    ] {
        let n = log[topic].messages.len() as f64;
        assert!((n - (sim + 1.0)).abs() <= 2.0, "{topic}: {n} in {sim} s");
        assert_eq!(log[topic].log_times[0], 0, "{topic}");
        assert!(
            unstamped(&log[topic].messages[0]) == unstamped(&log[topic].messages[1]),
            "{topic}: the same message resent"
        );
    }
    // /tf: world → camera per step, world → target with the statics.
    let tf = &log[topics::TF];
    let cam_tf: Vec<&Value> = tf
        .messages
        .iter()
        .filter(|m| m["child_frame_id"] == "camera_optical")
        .collect();
    assert_eq!(cam_tf.len(), steps);
    assert_eq!(tf.messages.len() - steps, log[topics::SCENE].messages.len());
    assert!(tf.log_times.windows(2).all(|w| w[0] <= w[1]));
    // The last camera transform is the reached pose (world = target frame here).
    let last = output
        .trace
        .last()
        .unwrap()
        .target_from_camera
        .translation
        .vector;
    let t = &cam_tf[steps - 1]["translation"];
    for (i, k) in ["x", "y", "z"].iter().enumerate() {
        assert!((t[k].as_f64().unwrap() - last[i]).abs() < 1e-12);
    }
    // The actual path is republished every 0.5 s and at the end, growing.
    let actual = &log[topics::ACTUAL_PATH];
    let n = actual.messages.len();
    assert!(
        n as f64 >= sim / 0.5 && n as f64 <= sim / 0.5 + 3.0,
        "{n} messages for {sim} s"
    );
    assert_eq!(
        actual.messages[n - 1]["poses"].as_array().unwrap().len(),
        steps
    );
    assert_eq!(*actual.log_times.last().unwrap(), nanos(sim));

    // The scene: the board as rendered (its size from the render settings, the dots
    // with the dot radius, the marker in its colour).
    let scene = &log[topics::SCENE].messages[0];
    let board = servocell::scenario::scenario_scene(&s).boards.remove(0);
    let cube = &scene["entities"][0]["cubes"][0];
    assert!((cube["size"]["x"].as_f64().unwrap() - (board.max.x - board.min.x)).abs() < 1e-12);
    assert!((cube["size"]["y"].as_f64().unwrap() - (board.max.y - board.min.y)).abs() < 1e-12);
    let dots = scene["entities"][0]["cylinders"].as_array().unwrap();
    assert_eq!(dots.len(), s.points.len());
    assert!((dots[0]["size"]["x"].as_f64().unwrap() - 2.0 * board.dots[0].radius).abs() < 1e-12);
    if let Some(m) = board.marker {
        assert_eq!(
            dots[m]["color"]["r"].as_f64().unwrap(),
            board.marker_colour[0]
        );
    }

    // The plan's annotations: one numbered polyline per planned image path.
    let plan = &log[topics::PLAN_ANNOTATIONS].messages[0];
    assert_eq!(plan["points"].as_array().unwrap().len(), s.points.len());
    assert_eq!(plan["texts"].as_array().unwrap().len(), s.points.len());
    assert_eq!(plan["texts"][2]["text"], "2");

    // The planned path ends at the goal: d_i · ts_d(1) = t_f^i (Fig. 6.2).
    let planned = log[topics::PLANNED_PATH].messages[0]["poses"]
        .as_array()
        .unwrap()
        .clone();
    let end = &planned.last().unwrap()["position"];
    let goal = s.target_from_goal.translation.vector;
    for (i, k) in ["x", "y", "z"].iter().enumerate() {
        assert!(
            (end[k].as_f64().unwrap() - goal[i]).abs() < 1e-3,
            "planned end {end} vs goal {goal}"
        );
    }

    // Content equals the trace.
    let first = &output.trace[0];
    let tw = &log[topics::TWIST].messages[0];
    for i in 0..3 {
        assert_eq!(tw["v"][i].as_f64().unwrap(), first.twist[i]);
        assert_eq!(tw["w"][i].as_f64().unwrap(), first.twist[3 + i]);
    }
    let ann = &log[topics::ANNOTATIONS].messages[0];
    let circles = ann["circles"].as_array().unwrap();
    assert_eq!(circles.len(), 2 * s.points.len());
    let feature = circles
        .iter()
        .find(|c| c["metadata"][0]["key"] == "feature" && c["metadata"][0]["value"] == "0")
        .unwrap();
    assert!(
        (feature["position"]["x"].as_f64().unwrap() - (first.measured_px[0][0] + 0.5)).abs()
            < 1e-12
    );
    assert!(
        ann["points"].as_array().unwrap().is_empty(),
        "no ellipse with projected points; the paths are on /camera/plan"
    );
    let depth = &log[topics::DEPTH].messages[steps - 1];
    let last_step = output.trace.last().unwrap();
    assert_eq!(
        depth["true_m"][0].as_f64().unwrap(),
        last_step.depth_true[0]
    );
    assert_eq!(log[topics::PLANNER].messages[0]["s"].as_f64().unwrap(), 0.0);

    // Calibration: K of (6.1) with its skew.
    let k: Vec<f64> = log[topics::CALIBRATION].messages[0]["K"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(
        k,
        vec![458.0, 0.01, 323.0, 0.0, 462.0, 237.0, 0.0, 0.0, 1.0]
    );

    // The image decodes to the scenario's size, with a white dot at each feature.
    let images = &log[topics::IMAGE];
    for k in [0, images.messages.len() - 1] {
        let img = &images.messages[k];
        let idx = output
            .trace
            .iter()
            .position(|r| nanos(r.time_s) == images.log_times[k])
            .unwrap();
        assert_eq!(img["format"], "png");
        assert_eq!(img["frame_id"], "camera_optical");
        let png = base64_decode(img["data"].as_str().unwrap()).unwrap();
        let decoded = image::load_from_memory(&png).unwrap().to_luma8();
        assert_eq!(decoded.dimensions(), (640, 480));
        for p in &output.trace[idx].measured_px {
            assert_eq!(
                decoded
                    .get_pixel(p[0].round() as u32, p[1].round() as u32)
                    .0[0],
                255
            );
        }
    }

    // Plots: the figure set, SVG and PNG, non-empty.
    for name in [
        "image_trajectories",
        "twist",
        "image_error",
        "error_norm",
        "pose_error",
        "depth_error",
        "camera_path",
    ] {
        let svg = dir.join("plots").join(format!("{name}.svg"));
        let png = dir.join("plots").join(format!("{name}.png"));
        assert!(
            files.plots.contains(&svg) && files.plots.contains(&png),
            "{name}"
        );
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(
            text.contains("<svg") && text.len() > 5000,
            "{name}.svg: {} bytes",
            text.len()
        );
        let img = image::open(&png).unwrap().to_rgb8();
        let non_white = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        assert!(
            non_white > 5000,
            "{name}.png has {non_white} non-white pixels"
        );
    }
    assert!(!dir.join("plots/joints.svg").exists());

    // GIF: frames at 10 per simulated second, each of the camera's size.
    let (gif, frames) = files.gif.clone().unwrap();
    assert_eq!(frames, (sim * 10.0).floor() as u64 + 1);
    use image::AnimationDecoder;
    let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    let decoded: Vec<image::Frame> = dec.into_frames().collect::<Result<_, _>>().unwrap();
    assert_eq!(decoded.len() as u64, frames);
    assert_eq!(decoded[0].buffer().dimensions(), (640, 480));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--compare-no-plan`: the plain-IBVS run of the same task is overlaid on the
/// figures, and the summary stays the planned run's.
#[test]
fn the_plain_ibvs_comparison_is_overlaid_and_leaves_the_summary_alone() {
    let s = Scenario::load(&scenario_path("robot_exp02.toml")).unwrap();
    let dir = tmpdir("compare");
    let mut out = OutputOptions::in_dir(&dir);
    out.quiet = true;
    out.mcap = None;
    out.reproducible = true;
    out.compare_no_plan = true;
    let (compared, files) = record_run(&s, &RunOptions::default(), &out).unwrap();
    let plain = run(&s, &RunOptions::default());
    assert_eq!(compared.summary.status, plain.summary.status);
    assert_eq!(compared.trace, plain.trace);
    for name in [
        "error_norm",
        "pose_error",
        "camera_path",
        "image_trajectories",
    ] {
        let svg = std::fs::read_to_string(dir.join(format!("plots/{name}.svg"))).unwrap();
        assert!(svg.contains("plain IBVS"), "{name} has no comparison");
    }
    let norm = std::fs::read_to_string(dir.join("plots/error_norm.svg")).unwrap();
    assert!(norm.contains("stop threshold 0.05 px") && norm.contains("1e-2"));
    // The robot's joints figure: limits and tracking error.
    let joints = std::fs::read_to_string(dir.join("plots/joints.svg")).unwrap();
    assert!(joints.contains("within their limits") && joints.contains("tracking error"));
    assert!(files.plots.len() >= 16);
    // Without the option, no comparison.
    let dir2 = tmpdir("no-compare");
    let mut out2 = OutputOptions::in_dir(&dir2);
    out2.quiet = true;
    out2.mcap = None;
    record_run(&s, &RunOptions::default(), &out2).unwrap();
    let svg = std::fs::read_to_string(dir2.join("plots/error_norm.svg")).unwrap();
    assert!(!svg.contains("plain IBVS"));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&dir2);
}

#[test]
fn a_run_that_ends_early_leaves_a_finalized_mcap() {
    // The commanded twist exceeds the speed limit within the first steps (at t = 0 the
    // planned error and velocity are zero), and the limit stops the run: `speed_limit`.
    let s = sim1_with(
        "rate_hz = 60.0",
        "rate_hz = 60.0\nmax_linear_speed = 1e-6\non_limit = \"stop\"",
    );
    let (output, files, dir) = record(&s, "early", false);
    assert_eq!(output.summary.status, Status::SpeedLimit);
    let steps = output.trace.len();
    assert!((1..=3).contains(&steps), "{steps} steps");
    let log = read_mcap(&files.mcap.unwrap().0);
    assert_eq!(log[topics::TWIST].messages.len(), steps);
    assert_eq!(
        log[topics::IMAGE].messages.len(),
        1,
        "the first step's image"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_failed_offline_stage_still_gives_a_readable_mcap_and_plots() {
    // Auxiliary view equal to the initial one: the decomposition stays ambiguous.
    // Validation refuses such a file, so the view is put in after it.
    let mut s = Scenario::load(&scenario_path("sim1_planar.toml")).unwrap();
    s.target_from_auxiliary = Some(s.target_from_initial);
    let (output, files, dir) = record(&s, "offline", false);
    assert_ne!(output.summary.status, Status::Converged);
    assert!(output.reference.is_none(), "{:?}", output.summary.status);
    {
        let log = read_mcap(&files.mcap.unwrap().0);
        assert_eq!(log[topics::SCENE].messages.len(), 1);
        assert!(!log.contains_key(topics::TWIST) || log[topics::TWIST].messages.is_empty());
    }
    assert!(dir.join("plots/image_trajectories.svg").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A coaxial run gives the recorders its plan: the MCAP has the planned camera path,
/// ending at the goal pose, and the planned quadrangle paths among the annotations.
#[test]
fn a_coaxial_run_records_its_planned_paths() {
    use servocell::record::mcap_recorder::ANNOTATION_PATH_SAMPLES;
    let s = Scenario::load(&scenario_path("coaxial_axis_target.toml")).unwrap();
    let (output, files, dir) = record(&s, "coaxial-plan", false);
    assert_eq!(output.summary.status, Status::Converged);
    assert!(output.reference.as_ref().is_some_and(|r| r.is_planned()));
    let log = read_mcap(&files.mcap.unwrap().0);
    let planned = log[topics::PLANNED_PATH].messages[0]["poses"]
        .as_array()
        .unwrap()
        .clone();
    let start = &planned[0]["position"];
    let end = &planned.last().unwrap()["position"];
    let initial = s.target_from_initial.translation.vector;
    let goal = s.target_from_goal.translation.vector;
    for (i, k) in ["x", "y", "z"].iter().enumerate() {
        assert!((start[k].as_f64().unwrap() - initial[i]).abs() < 1e-9);
        // The plan is built with the self-calibrated K̂ and the reference plane's true
        // distance: it ends at the goal within the calibration's error.
        assert!(
            (end[k].as_f64().unwrap() - goal[i]).abs() < 5e-3,
            "planned end {end} vs goal {goal}"
        );
    }
    // One polyline of the planned image path per quadrangle vertex.
    let annotations = &log[topics::PLAN_ANNOTATIONS].messages[0];
    let paths = annotations["points"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["points"].as_array().unwrap().len() == ANNOTATION_PATH_SAMPLES)
        .count();
    assert_eq!(paths, 4, "{annotations}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dropping_the_recorder_mid_run_finalizes_the_file() {
    let s = Scenario::load(&scenario_path("sim1_planar.toml")).unwrap();
    let output = run(&s, &RunOptions::default());
    let dir = tmpdir("drop");
    let path = dir.join("partial.mcap");
    {
        let mut rec = McapRecorder::create(&path).unwrap();
        rec.on_start(&RunContext {
            scenario: &s,
            plan: output.reference.as_ref().and_then(|r| r.planned_paths()),
            views: None,
            dt: 1.0 / 60.0,
            world_from_target: nalgebra::Isometry3::identity(),
            scene: Vec::new(),
        });
        for step in &output.trace[..25] {
            rec.on_step(step, &StepExtras::default());
        }
        // Dropped here without finish(), as when a run unwinds.
    }
    let log = read_mcap(&path);
    assert_eq!(log[topics::TWIST].messages.len(), 25);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn recording_does_not_change_the_run() {
    let s = Scenario::load(&scenario_path("sim2_planar.toml")).unwrap();
    let plain = run(&s, &RunOptions::default());
    let (recorded, _, dir) = record(&s, "same", false);
    assert_eq!(plain.trace, recorded.trace);
    assert_eq!(
        plain.summary.final_error.translation_norm_mm,
        recorded.summary.final_error.translation_norm_mm
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn monte_carlo_plot_is_written() {
    let dir = tmpdir("mc");
    let points: Vec<MonteCarloPoint> = (0..6)
        .map(|i| {
            let sigma = 0.2 * i as f64;
            MonteCarloPoint {
                sigma_px: sigma,
                translation_mean: 2.0 * sigma,
                translation_std: 0.5 * sigma,
                rotation_mean: sigma,
                rotation_std: 0.2 * sigma,
            }
        })
        .collect();
    let [svg, png] = write_monte_carlo_plot(&dir, &points, "%", "%").unwrap();
    assert!(std::fs::read_to_string(svg)
        .unwrap()
        .contains("rotational error"));
    let img = image::open(png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1120, 460));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A robot run's recording carries the arm: joint states every step, the frame chain
/// world → links → flange → camera every step, and the links' geometry in the scene.
#[test]
fn robot_mcap_has_joints_the_link_frames_and_the_arm_in_the_scene() {
    check_robot_mcap("robot_exp02.toml", "robot");
}

/// The coaxial loop on the arm records the same (its steps reach the observers live).
#[test]
fn robot_coaxial_mcap_has_joints_the_link_frames_and_the_arm_in_the_scene() {
    check_robot_mcap("robot_coaxial_axis_target.toml", "robot-coaxial");
}

fn check_robot_mcap(name: &str, tag: &str) {
    let s = Scenario::load(&scenario_path(name)).unwrap();
    let (output, files, _dir) = record(&s, tag, false);
    assert_eq!(output.summary.status, Status::Converged);
    let steps = output.trace.len();
    let (path, _) = files.mcap.clone().unwrap();
    let log = read_mcap(&path);
    let joints = log.get(topics::JOINTS).expect("a /robot/joints channel");
    assert_eq!(joints.messages.len(), steps);
    let first = &joints.messages[0];
    assert_eq!(first["position"].as_array().unwrap().len(), 6);
    assert_eq!(first["names"].as_array().unwrap().len(), 6);
    assert_eq!(first["names"][0], "joint_a1");
    // Frames: every link and the camera, parented so that the chain reaches the camera.
    let tf = &log[topics::TF];
    let children: std::collections::BTreeSet<&str> = tf
        .messages
        .iter()
        .filter_map(|m| m["child_frame_id"].as_str())
        .collect();
    for frame in ["link_1", "link_6", "flange", "camera_optical", "target"] {
        assert!(
            children.contains(frame),
            "no transform to {frame}: {children:?}"
        );
    }
    let parent_of = |child: &str| {
        tf.messages
            .iter()
            .find(|m| m["child_frame_id"] == child)
            .unwrap()["parent_frame_id"]
            .clone()
    };
    assert_eq!(parent_of("camera_optical"), "flange");
    assert_eq!(parent_of("link_2"), "link_1");
    assert_eq!(parent_of("base_link"), "world");
    // The scene: the target and one entity per link with visuals, locked to the link.
    let scene = &log[topics::SCENE].messages[0];
    let entities = scene["entities"].as_array().unwrap();
    let robot: Vec<&Value> = entities
        .iter()
        .filter(|e| e["id"].as_str().unwrap_or("").starts_with("robot/"))
        .collect();
    assert!(robot.len() >= 7, "{} robot entities", robot.len());
    assert!(robot.iter().any(|e| e["frame_id"] == "link_2"));
    // trace.csv: the joint columns, empty in the first row (before the arm's first
    // control step), numbers in the others.
    let trace = std::fs::read_to_string(&files.trace).unwrap();
    let mut lines = trace.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for column in ["q1", "qref6", "qd3", "qdref2", "tau4", "qerr5", "sigma_min"] {
        assert!(header.contains(&column), "no column {column}: {header:?}");
    }
    let q1 = header.iter().position(|c| *c == "q1").unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), steps);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    assert!(rows[0][q1..].iter().all(|c| c.is_empty()), "{:?}", rows[0]);
    assert!(
        rows[1][q1..].iter().all(|c| c.parse::<f64>().is_ok()),
        "{:?}",
        rows[1]
    );
}

/// A coaxial-target run (thesis chapter 5) is recorded like the others: one
/// image-error message per step, camera images at 10 Hz, at increasing simulation
/// times.
#[test]
fn coaxial_runs_are_recorded() {
    let s = Scenario::load(&scenario_path("coaxial_axis_target.toml")).unwrap();
    let (output, files, _dir) = record(&s, "coaxial", false);
    assert_eq!(output.summary.status, Status::Converged);
    let steps = output.trace.len();
    assert!(steps > 100);
    let log = read_mcap(&files.mcap.unwrap().0);
    for topic in [topics::IMAGE, topics::IMAGE_ERROR, topics::TWIST] {
        let l = log.get(topic).unwrap_or_else(|| panic!("no {topic}"));
        assert!(l.log_times.windows(2).all(|w| w[0] < w[1]), "{topic}");
    }
    assert_eq!(log[topics::IMAGE_ERROR].messages.len(), steps);
    let images = log[topics::IMAGE].messages.len() as f64;
    assert!(
        (images - 10.0 * output.summary.sim_time_s).abs() <= 2.0,
        "{images}"
    );
}

/// With rendered sensing the recording carries the rendered camera image, in colour on
/// every frame, and the dots' fitted ellipses (36-point loops) in the annotations.
#[test]
fn rendered_runs_record_the_image_and_the_dots_ellipses() {
    let mut s = Scenario::load(&scenario_path("sim1_planar.toml")).unwrap();
    s.file.sensing.kind = servocell::sensing::SensingKind::Rendered;
    let s = Scenario::from_file(s.file, &scenario_path("sim1_planar.toml")).unwrap();
    // A camera image (and its annotations) at every control step, on request.
    let every_step = McapOptions::at_image_rate(0.0);
    let (output, files, _dir) = record_with(&s, "rendered", false, every_step);
    assert_eq!(output.summary.status, Status::Converged);
    let log = read_mcap(&files.mcap.unwrap().0);
    let ann = &log[topics::ANNOTATIONS].messages;
    assert_eq!(ann.len(), output.trace.len());
    for a in ann.iter().step_by(100) {
        let loops = a["points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["points"].as_array().is_some_and(|v| v.len() == 36))
            .count();
        assert_eq!(loops, 4, "one ellipse per dot");
    }
    // Every frame, the tracked ones too, is the colour render: the marker dot is red.
    let images = &log[topics::IMAGE].messages;
    assert_eq!(images.len(), output.trace.len());
    for m in images.iter().step_by(97) {
        let png = base64_decode(m["data"].as_str().unwrap()).unwrap();
        let img = image::load_from_memory(&png).unwrap();
        assert!(
            matches!(img, image::DynamicImage::ImageRgb8(_)),
            "a colour PNG"
        );
        let reddish = img
            .to_rgb8()
            .pixels()
            .filter(|p| p.0[0] as i32 - p.0[1] as i32 > 20)
            .count();
        assert!(
            reddish > 3,
            "the marker in colour: {reddish} reddish pixels"
        );
    }
}

/// Rendered sensing of a coaxial target: `/camera/image` carries the rendered frames
/// (not the synthetic view of the measured points) and `/camera/annotations` the two
/// fitted ellipses of every step.
#[test]
fn coaxial_rendered_mcap_has_the_rendered_frames_and_both_ellipses() {
    let s = Scenario::load(&scenario_path("coaxial_rendered.toml")).unwrap();
    let every_step = McapOptions::at_image_rate(0.0);
    let (output, files, _dir) = record_with(&s, "coaxial-rendered", false, every_step);
    assert_eq!(output.summary.status, Status::Converged);
    let steps = output.trace.len();
    let log = read_mcap(&files.mcap.clone().unwrap().0);
    let images = &log[topics::IMAGE];
    assert_eq!(images.messages.len(), steps);
    let last = images.messages.last().unwrap();
    let png = base64_decode(last["data"].as_str().unwrap()).unwrap();
    let img = image::load_from_memory(&png).unwrap().to_luma8();
    assert_eq!((img.width(), img.height()), (640, 480));
    // The rendered solid: its dark paint, its light lid and the background.
    let dark = img.pixels().filter(|p| p.0[0] < 30).count();
    let light = img.pixels().filter(|p| p.0[0] > 200).count();
    assert!(
        dark > 500 && light > 200,
        "{dark} dark and {light} light pixels"
    );
    let ann = &log[topics::ANNOTATIONS];
    assert_eq!(ann.messages.len(), steps);
    for m in &ann.messages {
        let loops = m["points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["type"] == 2)
            .count();
        assert_eq!(loops, 2, "two ellipse outlines per step: {m}");
    }
}
