//! Interrupted and failing runs lose nothing: a signal mid-run (projected, rendered,
//! robot) finalizes every output with status `interrupted`; a second signal ends the
//! process at once; after `kill -9` the recording is read up to its last whole chunk;
//! a full disk leaves no partial summary and exits 3; an interrupted sweep resumed
//! gives the files of an uninterrupted one.
//!
//! Signals are sent with `kill` to a child `servocell` process, once its `trace.csv`
//! (flushed every simulated second) shows that the loop is running.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{scenario_text, tmpdir};
use servocell::interrupt::{Interrupt, Signal};
use servocell::observe::{RunObserver, StepExtras};
use servocell::outcome::{Status, StepRecord};
use servocell::servo::{run_observed, RunOptions};
use servocell::sweep::{Sweep, SweepOptions, SweepWritten};

const DT: f64 = 1.0 / 60.0;

/// A shipped scenario that does not stop by itself: `stop.max_time_s` an hour, the
/// image error bound out of reach and its settle window longer than the run can reach
/// (the scatter of a robot's error would allow any bound), no `[expect]`; relative
/// paths made absolute.
fn endless(name: &str, dir: &Path) -> PathBuf {
    let (text, path) = scenario_text(name);
    let scenarios = path.parent().unwrap();
    let mut out = String::new();
    let mut section = String::new();
    for line in text.lines() {
        let trimmed = line.trim_start();
        if trimmed.starts_with('[') {
            section = trimmed.to_owned();
        }
        if section.starts_with("[expect]") {
            break;
        }
        let key = line.split('=').next().unwrap_or("").trim();
        let in_stop = section.starts_with("[stop]");
        let line = match key {
            "[stop]" => "[stop]\nsettle_s = 3000.0".to_owned(),
            "settle_s" if in_stop => continue,
            "max_time_s" if in_stop => "max_time_s = 3600.0".to_owned(),
            "image_rms_px" if in_stop => "image_rms_px = 1e-300".to_owned(),
            _ => line.replace(
                "\"../",
                &format!("\"{}/", scenarios.parent().unwrap().display()),
            ),
        };
        out += &line;
        out.push('\n');
    }
    assert!(
        out.contains("max_time_s = 3600.0") && out.contains("1e-300"),
        "{name}"
    );
    let p = dir.join(format!("endless_{name}"));
    std::fs::write(&p, out).unwrap();
    p
}

/// A child process, killed when the test ends early.
struct Running(Option<Child>);

impl Running {
    fn start(args: &[&str], env: &[(&str, &str)]) -> Self {
        let mut c = Command::new(env!("CARGO_BIN_EXE_servocell"));
        c.args(args).stdout(Stdio::piped()).stderr(Stdio::piped());
        for (k, v) in env {
            c.env(k, v);
        }
        Self(Some(c.spawn().expect("servocell starts")))
    }

    fn pid(&self) -> String {
        self.0.as_ref().unwrap().id().to_string()
    }

    fn signal(&self, which: &str) {
        let ok = Command::new("kill")
            .args([which, &self.pid()])
            .status()
            .expect("kill runs");
        assert!(ok.success(), "kill {which}");
    }

    fn wait(mut self) -> Output {
        self.0.take().unwrap().wait_with_output().unwrap()
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Whole lines of `path` (a partial last line left out).
fn whole_lines(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let end = text.rfind('\n').map_or(0, |i| i + 1);
    text[..end].lines().map(str::to_owned).collect()
}

/// Wait until `path` holds at least `lines` whole lines (the loop is running); the
/// child's output if it ended first.
fn wait_for_lines(child: &mut Running, path: &Path, lines: usize) {
    let start = Instant::now();
    while whole_lines(path).len() < lines {
        if let Some(status) = child.0.as_mut().unwrap().try_wait().unwrap() {
            panic!(
                "servocell ended ({status}) before {} had {lines} lines",
                path.display()
            );
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "{} never reached {lines} lines",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The log times (s) of `/servo/twist` in a finalized MCAP, every chunk's CRC checked.
fn finalized_twist_times(path: &Path) -> Vec<f64> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .expect("a readable summary section")
        .expect("the file was finalized: summary and footer");
    assert!(!summary.chunk_indexes.is_empty(), "a chunk index");
    let options = mcap::read::Options::ValidateChunkCrcs.into();
    let mut times = Vec::new();
    for m in mcap::MessageStream::new_with_options(&bytes, options).unwrap() {
        let m = m.expect("every message readable, every chunk CRC right");
        if m.channel.topic == "/servo/twist" {
            times.push(m.log_time as f64 * 1e-9);
        }
    }
    times
}

/// Send `signal` once the run is a few simulated seconds in; the outputs must all be
/// there and whole, the status `interrupted` at the time reached.
fn interrupt_mid_run(name: &str, extra: &[&str], signal: &str, code: i32, lines: usize) {
    let dir = tmpdir(&format!("{name}-{signal}"));
    let scenario = endless(name, &dir);
    let out = dir.join("out");
    let mut args = vec![
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let mut child = Running::start(&args, &[]);
    wait_for_lines(&mut child, &out.join("trace.csv"), lines);
    child.signal(signal);
    let o = child.wait();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{name}: {stderr}");
    assert!(stderr.contains("interrupted by SIG"), "{stderr}");
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["status"], "interrupted", "{name}");
    let detail = summary["status_detail"].as_str().unwrap();
    assert!(
        detail.contains(&format!("SIG{} received", &signal[1..])),
        "{detail}"
    );
    let t = summary["sim_time_s"].as_f64().unwrap();
    let steps = summary["steps"].as_u64().unwrap();
    // Stopped after the rows seen, long before the hour.
    assert!(
        t >= (lines - 1) as f64 * DT && t < 3000.0,
        "{name}: t = {t}"
    );
    assert!(
        (t - steps as f64 * DT).abs() < 1e-9,
        "{name}: {t} s, {steps} steps"
    );
    // The trace holds every step, the recording every step, finalized.
    let rows = whole_lines(&out.join("trace.csv"));
    assert_eq!(
        rows.len() as u64,
        steps + 1,
        "{name}: header + one row per step"
    );
    let times = finalized_twist_times(&out.join("run.mcap"));
    assert_eq!(times.len() as u64, steps, "{name}");
    assert!((times.last().unwrap() - (t - DT)).abs() < 1e-6, "{name}");
    // The figures of the run so far.
    assert!(
        out.join("plots").join("image_error.svg").is_file(),
        "{name}"
    );
}

#[test]
fn sigint_mid_run_finalizes_a_projected_run() {
    interrupt_mid_run("sim1_planar.toml", &[], "-INT", 130, 300);
}

#[test]
fn sigterm_mid_run_finalizes_a_robot_run() {
    interrupt_mid_run("robot_exp02.toml", &[], "-TERM", 143, 200);
}

#[test]
fn sigterm_mid_run_finalizes_a_rendered_run() {
    interrupt_mid_run("coaxial_rendered.toml", &["-q"], "-TERM", 143, 40);
}

#[test]
fn a_second_signal_ends_the_process_at_once() {
    let dir = tmpdir("second");
    let scenario = endless("sim1_planar.toml", &dir);
    let out = dir.join("out");
    let mut child = Running::start(
        &[
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    wait_for_lines(&mut child, &out.join("trace.csv"), 300);
    // The second signal 10 ms after the first: after the first one's handler, before
    // its finalization has written the figures.
    let pid = child.pid();
    let ok = Command::new("sh")
        .args([
            "-c",
            &format!("kill -INT {pid}; sleep 0.01; kill -TERM {pid}"),
        ])
        .status()
        .unwrap();
    assert!(ok.success());
    let o = child.wait();
    assert_eq!(o.status.code(), Some(130), "the first signal's code");
    assert!(
        !out.join("plots").join("image_error.svg").exists(),
        "ended before the figures"
    );
}

#[test]
fn after_kill_9_the_recording_is_read_up_to_its_last_whole_chunk() {
    let dir = tmpdir("kill9");
    let scenario = endless("sim1_planar.toml", &dir);
    let out = dir.join("out");
    let mut child = Running::start(
        &[
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    // 6 simulated seconds in the trace; then time for the recording's flush that goes
    // with the trace's (each recorder flushes at least a wall second apart).
    wait_for_lines(&mut child, &out.join("trace.csv"), 361);
    let seen = whole_lines(&out.join("trace.csv")).len();
    std::thread::sleep(Duration::from_millis(2500));
    child.signal("-KILL");
    let o = child.wait();
    assert_eq!(o.status.code(), None, "killed by a signal");
    assert!(!out.join("summary.json").exists());
    let bytes = std::fs::read(out.join("run.mcap")).unwrap();
    // Not finalized: the strict reader finds no summary section.
    assert!(!matches!(mcap::Summary::read(&bytes), Ok(Some(_))));
    // The recovery: read on without the end magic, every chunk's CRC checked, up to
    // the first record that is not whole.
    use mcap::read::Options;
    let options = Options::IgnoreEndMagic | Options::ValidateChunkCrcs;
    let mut twist = Vec::new();
    let mut topics = std::collections::BTreeSet::new();
    for m in mcap::MessageStream::new_with_options(&bytes, options).unwrap() {
        let Ok(m) = m else { break };
        topics.insert(m.channel.topic.clone());
        if m.channel.topic == "/servo/twist" {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            twist.push((m.log_time, v["t_s"].as_f64().unwrap()));
        }
    }
    // Every step from t = 0 on, in order, up to the trace's rows seen before the wait
    // at least.
    let rows = whole_lines(&out.join("trace.csv"));
    let header_columns = rows[0].split(',').count();
    assert!(rows.iter().all(|r| r.split(',').count() == header_columns));
    let seen_t: f64 = rows[seen - 1].split(',').next().unwrap().parse().unwrap();
    assert!(seen_t >= 359.0 * DT - 1e-9, "{seen_t}");
    for (k, (ns, t)) in twist.iter().enumerate() {
        assert!((t - k as f64 * DT).abs() < 1e-9, "step {k}: {t}");
        assert_eq!(*ns, (t * 1e9).round() as u64);
    }
    let recovered = twist.last().map_or(-1.0, |(_, t)| *t);
    assert!(
        recovered >= seen_t - 1e-9,
        "recovered up to t = {recovered} s, the trace was at {seen_t} s ({} rows at the kill)",
        rows.len() - 1
    );
    eprintln!(
        "killed with {} trace rows; recovered {} steps of /servo/twist (to t = {recovered:.3} s) and {} topics",
        rows.len() - 1,
        twist.len(),
        topics.len()
    );
    for topic in ["/servo/image_error", "/tf", "/camera/image", "/scene"] {
        assert!(topics.contains(topic), "{topic}");
    }
}

fn run_cli(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_servocell"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn no_temporary_files(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp-"), "{name} left in {}", dir.display());
    }
}

#[test]
fn a_full_disk_leaves_no_partial_summary_and_exits_3() {
    let dir = tmpdir("full");
    let out = dir.join("out");
    let sim1 = common::scenario_path("sim1_planar.toml");
    // 200 kB: the trace and the recording fill it during the run.
    let o = run_cli(
        &[
            "run",
            sim1.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-plots",
        ],
        &[("SERVOCELL_TEST_DISK_BYTES", "200000")],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(!out.join("summary.json").exists(), "whole or absent");
    no_temporary_files(&out);
    assert!(
        err.contains("summary.json: No space left on device"),
        "names the file and why: {err}"
    );
    assert!(err.contains("written completely:"), "{err}");
    // The run's line is still printed.
    assert!(String::from_utf8_lossy(&o.stdout).contains("converged"));
}

#[test]
fn a_recording_on_a_full_device_is_named_and_the_rest_written_whole() {
    let dir = tmpdir("devfull");
    let out = dir.join("out");
    let sim1 = common::scenario_path("sim1_planar.toml");
    let o = run_cli(
        &[
            "run",
            sim1.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--mcap",
            "/dev/full",
            "--no-plots",
        ],
        &[],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("/dev/full:") && err.contains("No space left on device"),
        "{err}"
    );
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["status"], "converged");
    let complete = err
        .lines()
        .find(|l| l.starts_with("written completely:"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        complete.contains("summary.json") && complete.contains("trace.csv"),
        "{complete}"
    );
    assert!(!complete.contains("/dev/full"), "{complete}");
}

#[test]
fn an_output_folder_under_a_file_is_an_output_failure() {
    let dir = tmpdir("underfile");
    let file = dir.join("a_file");
    std::fs::write(&file, "x").unwrap();
    let out = file.join("out");
    let sim1 = common::scenario_path("sim1_planar.toml");
    let o = run_cli(
        &[
            "run",
            sim1.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains(out.to_str().unwrap()), "names the path: {err}");
    assert!(err.contains("written completely: nothing"), "{err}");
}

/// Asks to stop when the run reaches `at_s`.
struct StopAt {
    interrupt: &'static Interrupt,
    at_s: f64,
}

impl RunObserver for StopAt {
    fn on_step(&mut self, step: &StepRecord, _: &StepExtras<'_>) {
        if step.time_s >= self.at_s {
            self.interrupt.request(Signal::Term);
        }
    }
}

#[test]
fn a_run_stops_at_the_step_after_the_request() {
    let s = common::load("sim1_planar.toml");
    let interrupt: &'static Interrupt = Box::leak(Box::new(Interrupt::new()));
    let options = RunOptions {
        interrupt: Some(interrupt),
        ..RunOptions::default()
    };
    let mut stop = StopAt {
        interrupt,
        at_s: 2.0,
    };
    let out = run_observed(&s, &options, &mut stop);
    assert_eq!(out.summary.status, Status::Interrupted);
    // The request came during the step of t = 2 s: that step was completed, the next
    // one not started.
    let last = out.trace.last().unwrap().time_s;
    assert!((last - 2.0).abs() < 1e-9, "{last}");
    assert!((out.summary.sim_time_s - (2.0 + DT)).abs() < 1e-9);
    assert_eq!(out.summary.steps as usize, out.trace.len());
    assert!(out.summary.status_detail.starts_with("SIGTERM received"));
    // Away from the goal: the scale estimates are withheld, with the reason.
    assert!(out.summary.depth.estimates_withheld.is_some());
}

/// A small sweep file next to the coaxial scenario it sweeps.
fn small_sweep(dir: &Path, trials: usize) -> PathBuf {
    let scenario = common::scenario_path("coaxial_online_noise.toml");
    let p = dir.join("small_sweep.toml");
    std::fs::write(
        &p,
        format!(
            "scenario = \"{}\"\ntrials = {trials}\nseed = 7\n[[parameter]]\nname = \"sigma_px\"\nvalues = [0.0, 0.5]\npaths = [\"sensing.pixel_noise_px\", \"sensing.offline_pixel_noise_px\"]\n",
            scenario.display()
        ),
    )
    .unwrap();
    p
}

const SWEEP_FILES: [&str; 3] = ["trials.csv", "aggregate.csv", "aggregate.json"];

#[test]
fn an_interrupted_sweep_resumed_equals_an_uninterrupted_one() {
    let dir = tmpdir("sweep-resume");
    let sw = Sweep::load(&small_sweep(&dir, 12)).unwrap();
    let whole = dir.join("whole");
    sw.run_into(None, &whole, &|| {}, SweepOptions::default())
        .unwrap();
    // Stopped after 7 trials ended: the trials in flight are abandoned.
    let interrupt: &'static Interrupt = Box::leak(Box::new(Interrupt::new()));
    let count = std::sync::atomic::AtomicUsize::new(0);
    let stop_after_7 = || {
        if count.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1 == 7 {
            interrupt.request(Signal::Int);
        }
    };
    let resumed = dir.join("resumed");
    let options = SweepOptions {
        interrupt: Some(interrupt),
        restart: false,
    };
    match sw.run_into(None, &resumed, &stop_after_7, options).unwrap() {
        SweepWritten::Interrupted {
            written,
            total,
            signal,
            ..
        } => {
            assert!((7..24).contains(&written), "{written}");
            assert_eq!((total, signal), (24, Signal::Int));
        }
        other => panic!("not interrupted: {other:?}"),
    }
    let rows = whole_lines(&resumed.join("trials.csv"));
    assert!(rows.len() > 7 && rows.len() < 25, "{}", rows.len());
    assert!(!resumed.join("aggregate.json").exists());
    // Resumed: the trials written are not run again, the files are the same bytes.
    let ran = std::sync::atomic::AtomicUsize::new(0);
    let before = rows.len() - 1;
    sw.run_into(
        None,
        &resumed,
        &|| {
            ran.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        },
        SweepOptions::default(),
    )
    .unwrap();
    assert_eq!(ran.into_inner(), 24, "{before} kept + the others run");
    for f in SWEEP_FILES {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(resumed.join(f)).unwrap(),
            "{f}"
        );
    }
    no_temporary_files(&resumed);
}

#[test]
fn a_killed_sweeps_partial_last_row_is_dropped_and_another_sweeps_rows_refused() {
    let dir = tmpdir("sweep-partial");
    let sw = Sweep::load(&small_sweep(&dir, 3)).unwrap();
    let whole = dir.join("whole");
    sw.run_into(None, &whole, &|| {}, SweepOptions::default())
        .unwrap();
    // Two whole rows and half of the third, as a kill leaves them.
    let text = std::fs::read_to_string(whole.join("trials.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let killed = dir.join("killed");
    std::fs::create_dir_all(&killed).unwrap();
    let partial = format!(
        "{}\n{}\n{}\n{}",
        lines[0],
        lines[3],
        lines[1],
        &lines[5][..20]
    );
    std::fs::write(killed.join("trials.csv"), &partial).unwrap();
    let kept = sw.trials_done(&killed.join("trials.csv"), None).unwrap();
    assert_eq!(kept.iter().map(|r| r.index).collect::<Vec<_>>(), [2, 0]);
    sw.run_into(None, &killed, &|| {}, SweepOptions::default())
        .unwrap();
    for f in SWEEP_FILES {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(killed.join(f)).unwrap(),
            "{f}"
        );
    }
    // Rows of another sweep (another seed) are refused, by line.
    let other = Sweep::load(&{
        let p = dir.join("other.toml");
        let t = std::fs::read_to_string(small_sweep(&dir, 3)).unwrap();
        std::fs::write(&p, t.replace("seed = 7", "seed = 8")).unwrap();
        p
    })
    .unwrap();
    let e = other
        .run_into(None, &killed, &|| {}, SweepOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("trials.csv: line 2") && e.contains("--restart"),
        "{e}"
    );
    // --restart runs them all again.
    let restarted = other
        .run_into(
            None,
            &killed,
            &|| {},
            SweepOptions {
                restart: true,
                ..SweepOptions::default()
            },
        )
        .unwrap();
    assert!(matches!(restarted, SweepWritten::Whole { .. }));
}

#[test]
fn sigint_mid_sweep_keeps_the_trials_done_and_the_same_command_resumes() {
    let dir = tmpdir("sweep-cli");
    let file = small_sweep(&dir, 150);
    let out = dir.join("out");
    let args = [
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ];
    let mut child = Running::start(&args, &[]);
    wait_for_lines(&mut child, &out.join("trials.csv"), 20);
    child.signal("-INT");
    let o = child.wait();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(130), "{stdout}");
    assert!(
        stdout.contains("interrupted by SIGINT") && stdout.contains("of 300 trials"),
        "{stdout}"
    );
    let rows = whole_lines(&out.join("trials.csv"));
    assert!(rows.len() >= 20 && rows.len() < 301, "{}", rows.len());
    let o = run_cli(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(&format!("resumed: {} trials kept", rows.len() - 1)),
        "{stdout}"
    );
    let whole = dir.join("whole");
    let o = run_cli(
        &[
            "sweep",
            file.to_str().unwrap(),
            "--out",
            whole.to_str().unwrap(),
            "-q",
        ],
        &[],
    );
    assert!(o.status.success());
    for f in SWEEP_FILES {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(out.join(f)).unwrap(),
            "{f}"
        );
    }
}
