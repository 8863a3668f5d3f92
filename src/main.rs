//! `servocell`: the command line. Parsing, calling the library, printing errors.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};

use servocell::interrupt::{Interrupt, Signal};
use servocell::outcome::Status;
use servocell::record::McapOptions;
use servocell::record::{LiveServer, Pacing};
use servocell::render::{bench::bench_render, BackendChoice};
use servocell::scenario::{render_view, Scenario, ViewKind};
use servocell::sensing::SensingKind;
use servocell::servo::RunOptions;
use servocell::session::{record_run_live, OutputOptions, SessionError};
use servocell::vision::detection::{detect_files, image_list, TargetKind};

#[derive(Parser)]
#[command(
    name = "servocell",
    version,
    about = "IBVS along image paths planned off-line, in a simulated workcell"
)]
struct Cli {
    /// More log output on stderr (-v info, -vv debug, -vvv trace; RUST_LOG overrides).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// No progress bar.
    #[arg(short, long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum SensingArg {
    Projected,
    Rendered,
}

#[derive(Clone, Copy, ValueEnum)]
enum BackendArg {
    Auto,
    Vulkan,
    Gl,
}

impl From<BackendArg> for BackendChoice {
    fn from(b: BackendArg) -> Self {
        match b {
            BackendArg::Auto => BackendChoice::Auto,
            BackendArg::Vulkan => BackendChoice::Vulkan,
            BackendArg::Gl => BackendChoice::Gl,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum PoseArg {
    Initial,
    Goal,
    #[value(alias = "auxiliary")]
    Aux,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ViewArg {
    /// The eye-in-hand camera's image.
    Camera,
    /// A third-person view of the target and the camera(s).
    World,
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Milliseconds per 640×480 frame including readback (planar and lathe scenes).
    Render {
        #[arg(long, value_enum)]
        backend: Option<BackendArg>,
        /// Frames per scene.
        #[arg(long, default_value_t = 200)]
        frames: u32,
    },
    /// Milliseconds per frame of each vision stage, on frames rendered from a planar
    /// scenario (along the screw motion from its initial to its auxiliary view).
    Vision {
        scenario: PathBuf,
        #[arg(long, value_enum)]
        backend: Option<BackendArg>,
        #[arg(long, default_value_t = 200)]
        frames: usize,
    },
    /// Real-time factor of a whole run (no recorders) and where the time goes.
    Run {
        scenario: PathBuf,
        #[arg(long, value_enum)]
        sensing: Option<SensingArg>,
        #[arg(long, value_enum)]
        backend: Option<BackendArg>,
        /// Repetitions (the fastest is reported).
        #[arg(long, default_value_t = 3)]
        repeat: u32,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Milliseconds per control step of a robot scenario's physics alone (rapier, PD,
    /// torques), on a joint-space move from its initial to its goal view: the workload
    /// bench/physics_vs_mujoco.py times in MuJoCo.
    Physics {
        scenario: PathBuf,
        /// Control steps per repetition.
        #[arg(long, default_value_t = 651)]
        steps: usize,
        /// Repetitions (the times of all are pooled).
        #[arg(long, default_value_t = 3)]
        repeat: u32,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario end to end; writes DIR/summary.json, DIR/trace.csv, DIR/run.mcap
    /// and DIR/plots/.
    Run {
        scenario: PathBuf,
        /// Output folder (default: out/<scenario file stem>). The outputs of an earlier run
        /// there (summary, trace, MCAP, plots, frames) are removed first.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write the MCAP recording here instead of DIR/run.mcap.
        #[arg(long, conflicts_with = "no_mcap")]
        mcap: Option<PathBuf>,
        /// Write no MCAP recording.
        #[arg(long)]
        no_mcap: bool,
        /// Camera images (with their annotations) in the MCAP per simulated second
        /// (default: the scenario's `[record] image_rate_hz`, else 10).
        #[arg(long, conflicts_with = "image_every_step")]
        image_rate: Option<f64>,
        /// A camera image in the MCAP at every control step.
        #[arg(long)]
        image_every_step: bool,
        /// How the MCAP encodes Foxglove's well-known messages: protobuf or json
        /// (default: the scenario's `[record] mcap_encoding`, else protobuf).
        #[arg(long, value_name = "ENCODING")]
        mcap_encoding: Option<servocell::foxglove::Encoding>,
        /// Write an animated GIF of the camera view with the features and planned paths.
        #[arg(long)]
        gif: Option<PathBuf>,
        /// GIF frames per simulated second.
        #[arg(long, default_value_t = servocell::record::gif::GIF_FPS)]
        gif_fps: f64,
        /// Write no plots.
        #[arg(long)]
        no_plots: bool,
        /// Write summary.json without the wall time, so that the same scenario and seed
        /// give a byte-identical file (regression tests).
        #[arg(long)]
        reproducible: bool,
        /// Servo without planning (x_d = x_f, ẋ_d = 0).
        #[arg(long)]
        no_plan: bool,
        /// Also run the task by plain IBVS and overlay it on the figures.
        #[arg(long, conflicts_with_all = ["no_plan", "no_plots"])]
        compare_no_plan: bool,
        /// Override the scenario's sensing.
        #[arg(long, value_enum)]
        sensing: Option<SensingArg>,
        /// Also render the camera at every control step into DIR/frames/000000.png …
        #[arg(long)]
        frames: bool,
        /// Graphics backend for --frames (default: [render] backend, else SERVOCELL_BACKEND, else auto).
        #[arg(long, value_enum)]
        backend: Option<BackendArg>,
        /// Stream the run live to the Foxglove app (the MCAP's channels) through a
        /// WebSocket server at ADDR (IP:port, default 127.0.0.1:8765); the run waits
        /// for the first client to subscribe, then goes at real time.
        #[arg(long, value_name = "ADDR", num_args = 0..=1,
              default_missing_value = servocell::record::DEFAULT_LIVE_ADDR)]
        live: Option<std::net::SocketAddr>,
        /// With --live: stream as fast as the run goes, not at real time.
        #[arg(long, requires = "live")]
        live_fast: bool,
    },
    /// Render the camera's image at one of the scenario's poses (or a world view).
    Render {
        scenario: PathBuf,
        #[arg(long, value_enum, default_value = "initial")]
        pose: PoseArg,
        /// Output PNG (default: out/<scenario file stem>/render_<pose>_<view>.png); a
        /// folder (one that exists, or a path ending in `/`) gets that file name in it.
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long, value_enum, default_value = "camera")]
        view: ViewArg,
        /// Graphics backend (default: [render] backend, else SERVOCELL_BACKEND, else auto).
        #[arg(long, value_enum)]
        backend: Option<BackendArg>,
        /// Write RGB instead of grey.
        #[arg(long)]
        rgb: bool,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// Plan off-line only; writes the planned trajectories and the FOV report.
    Plan {
        scenario: PathBuf,
        /// Output folder (default: out/<scenario file stem>).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Check a scenario and say what is wrong, by field.
    Validate {
        scenario: PathBuf,
        /// Also print every camera pose both ways: position with `zyz` and `rpy` angles,
        /// and as a look-at.
        #[arg(long)]
        explain: bool,
    },
    /// Sweep a scenario (parameters, random tasks, arms: docs/sweeps.md), or `sweep merge DIR`.
    Sweep {
        /// The sweep file, or `merge` followed by the folder of shard files.
        sweep: PathBuf,
        /// With `merge`: the folder holding `trials-K-of-N.csv`.
        dir: Option<PathBuf>,
        /// Output folder (default: out/sweeps/<sweep file stem>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only shard K of N (0 ≤ K < N): trials with index mod N = K.
        #[arg(long)]
        shard: Option<servocell::sweep::Shard>,
        /// Override the number of trials per cell and arm.
        #[arg(long)]
        trials: Option<usize>,
        /// Run every trial again (by default the trials already in the output's trials
        /// file, those of an interrupted run, are kept and not run again).
        #[arg(long)]
        restart: bool,
    },
    /// Detect the dots (centroids, rim ellipses, marker, labelling order) of PNG images:
    /// files, or folders of *.png (by name). Several images: one line each (with
    /// --json, a JSON object per line), with the time per image.
    Detect {
        #[arg(required = true)]
        images: Vec<PathBuf>,
        #[arg(long, value_enum, default_value = "planar")]
        target: TargetArg,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum TargetArg {
    Planar,
    Coaxial,
}

/// One (cell, arm) of a sweep, as `servocell sweep` and `sweep merge` print it.
fn group_line(g: &servocell::sweep::GroupAggregate) -> String {
    let mut line: Vec<String> = g.bins.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    line.push(format!("arm {}", g.arm));
    let failures: Vec<String> = g
        .statuses
        .iter()
        .filter(|(s, _)| *s != "converged")
        .map(|(s, n)| format!("{n} {s}"))
        .collect();
    let mut out = format!(
        "{}: {} trials, {} converged",
        line.join(", "),
        g.trials,
        g.converged
    );
    if !failures.is_empty() {
        out.push_str(&format!(" ({})", failures.join(", ")));
    }
    match (
        g.error("translation_error_percent"),
        g.error("rotation_error_percent"),
    ) {
        (Some(t), Some(r)) => out.push_str(&format!(
            ", translation {:.3} ± {:.3} %, rotation {:.3} ± {:.3} %",
            t.mean, t.std, r.mean, r.std
        )),
        _ => {
            if let (Some(t), Some(r)) = (
                g.error("translation_error_mm"),
                g.error("rotation_error_deg"),
            ) {
                out.push_str(&format!(
                    ", median error {:.3} mm, {:.3} deg",
                    t.median, r.median
                ));
            }
        }
    }
    out
}

/// Print a line to stdout; a closed pipe (`servocell run … | head`) is not an error.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

fn init_logs(verbose: u8) {
    let level = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(format!("servocell={level}")));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .without_time()
        .try_init();
}

/// Exit codes (README, "Exit codes"): the run met its `[expect]` (or converged) / other
/// commands succeeded.
const EXIT_OK: u8 = 0;
/// The run ended but did not meet its `[expect]` (or did not converge).
const EXIT_NOT_MET: u8 = 1;
/// The command failed: refused input, a file that could not be read, no renderer.
const EXIT_REFUSED: u8 = 2;
/// An output could not be written (no space, no permission, a path that is a file).
const EXIT_OUTPUT_FAILED: u8 = 3;
// SIGINT / SIGTERM: 130 / 143 (`Signal::exit_code`).

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_logs(cli.verbose);
    match dispatch(cli.command, cli.quiet) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(EXIT_REFUSED)
        }
    }
}

/// The WebSocket server of `run --live`, started (an address in use: exit 2).
fn start_live(addr: std::net::SocketAddr, fast: bool) -> Result<LiveServer> {
    let pacing = if fast {
        Pacing::AsFastAsItRuns
    } else {
        Pacing::RealTime
    };
    let server = LiveServer::start(addr, pacing, Some(interrupt()?))?;
    say!(
        "live: {} (Foxglove: Open connection → Foxglove WebSocket); the run starts when a client subscribes",
        server.url()
    );
    Ok(server)
}

/// The process' interrupt: from here on SIGINT/SIGTERM stop the command at its next
/// step (a second signal ends it at once).
fn interrupt() -> Result<&'static Interrupt> {
    Interrupt::process().context("cannot handle SIGINT and SIGTERM")
}

/// The exit code when a signal asked to stop, with a line on stderr.
fn interrupted(what: &str) -> Option<ExitCode> {
    let signal: Signal = Interrupt::process().ok()?.requested()?;
    eprintln!("{what}: interrupted by {}", signal.name());
    Some(ExitCode::from(signal.exit_code()))
}

/// Tell which outputs could not be written and which were written whole.
fn report_output_failure(e: &SessionError) -> ExitCode {
    for f in &e.failures {
        eprintln!("error: {f}");
    }
    if e.files.complete.is_empty() {
        eprintln!("written completely: nothing");
    } else {
        let names: Vec<String> = e
            .files
            .complete
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        eprintln!("written completely: {}", names.join(", "));
    }
    ExitCode::from(EXIT_OUTPUT_FAILED)
}

fn load(path: &Path, sensing: Option<SensingArg>) -> Result<Scenario> {
    let s = Scenario::load(path)?;
    let Some(kind) = sensing else { return Ok(s) };
    let mut file = s.file;
    file.sensing.kind = match kind {
        SensingArg::Projected => SensingKind::Projected,
        SensingArg::Rendered => SensingKind::Rendered,
    };
    Ok(Scenario::from_file(file, path)?)
}

fn dispatch(command: Command, quiet: bool) -> Result<ExitCode> {
    match command {
        Command::Detect {
            images,
            target,
            json,
        } => detect(&images, target, json),
        Command::Validate { scenario, explain } => validate(&scenario, explain),
        Command::Run {
            scenario,
            out,
            mcap,
            no_mcap,
            image_rate,
            image_every_step,
            mcap_encoding,
            gif,
            gif_fps,
            no_plots,
            reproducible,
            no_plan,
            compare_no_plan,
            sensing,
            frames,
            backend,
            live,
            live_fast,
        } => {
            let s = load(&scenario, sensing)?;
            let dir = out.unwrap_or_else(|| servocell::session::default_dir(&scenario));
            let mut outputs = OutputOptions::in_dir(&dir);
            if no_mcap {
                outputs.mcap = None;
            } else if let Some(m) = mcap {
                outputs.mcap = Some(m);
            }
            if let Some(rate) = image_rate {
                anyhow::ensure!(
                    rate.is_finite() && rate > 0.0,
                    "--image-rate: {rate} is not a positive number of images per second"
                );
            }
            let image_rate = image_rate
                .or(s.file.record.image_rate_hz)
                .unwrap_or(servocell::record::mcap_recorder::DEFAULT_IMAGE_RATE_HZ);
            outputs.mcap_options = if image_every_step {
                McapOptions::at_image_rate(0.0)
            } else {
                McapOptions::at_image_rate(image_rate)
            }
            .encoded(
                mcap_encoding
                    .or(s.file.record.mcap_encoding)
                    .unwrap_or_default(),
            );
            outputs.gif = gif;
            outputs.gif_fps = gif_fps;
            outputs.plots = !no_plots;
            outputs.compare_no_plan = compare_no_plan;
            outputs.reproducible = reproducible;
            outputs.quiet = quiet;
            outputs.frames = frames;
            outputs.frames_backend = backend.map(Into::into);
            let options = RunOptions {
                no_plan,
                backend: backend.map(Into::into),
                keep_trace: true,
                interrupt: Some(interrupt()?),
            };
            let live = match live {
                Some(addr) => Some(start_live(addr, live_fast)?),
                None => None,
            };
            run(&s, &options, &outputs, live)
        }
        Command::Render {
            scenario,
            pose,
            out,
            view,
            backend,
            rgb,
        } => render(&scenario, pose, out, view, backend, rgb),
        Command::Bench { what } => bench(what),
        Command::Sweep {
            sweep,
            dir,
            out,
            shard,
            trials,
            restart,
        } => match sweep.as_os_str() == "merge" {
            true => sweep_merge(dir),
            false => run_sweep(&sweep, out, shard, trials, restart, quiet),
        },
        Command::Plan { scenario, out } => {
            let out = out.unwrap_or_else(|| servocell::session::default_dir(&scenario));
            plan(&scenario, &out)
        }
    }
}

/// `servocell detect`.
fn detect(args: &[PathBuf], target: TargetArg, json: bool) -> Result<ExitCode> {
    let kind = match target {
        TargetArg::Planar => TargetKind::Planar,
        TargetArg::Coaxial => TargetKind::Coaxial,
    };
    let settings = servocell::sensing::VisionSettings::default().tracker.dots;
    let single = args.len() == 1 && !args[0].is_dir();
    let images = image_list(args).map_err(anyhow::Error::msg)?;
    let mut failed = 0usize;
    for item in detect_files(&images, kind, settings) {
        if let Some(e) = &item.error {
            failed += 1;
            if single {
                anyhow::bail!("{e}");
            }
            eprintln!("error: {e}");
        }
        match (&item.detection, json, single) {
            (Some(d), true, true) => say!("{}", serde_json::to_string_pretty(d)?),
            (Some(d), false, true) => {
                say!("{}", d.table());
                say!("({:.2} ms)", item.time_ms);
            }
            (_, true, false) => say!("{}", serde_json::to_string(&item)?),
            (Some(d), false, false) => {
                say!("== {} ({:.2} ms)", item.image.display(), item.time_ms);
                say!("{}", d.table());
            }
            (None, false, _) | (None, true, true) => {}
        }
    }
    if failed > 0 {
        eprintln!(
            "error: {failed} of {} images could not be read",
            images.len()
        );
        return Ok(ExitCode::from(2));
    }
    Ok(ExitCode::SUCCESS)
}

/// `servocell validate`.
fn validate(scenario: &Path, explain: bool) -> Result<ExitCode> {
    let s = load(scenario, None)?;
    if explain {
        for line in servocell::scenario::explain_poses(&s) {
            say!("{line}");
        }
    }
    say!(
        "{}: ok ({} points, platform {}, sensing {}, target in view in all {} views)",
        scenario.display(),
        s.points.len(),
        s.file.platform.name(),
        s.sensing().kind.name(),
        if s.target_from_auxiliary.is_some() {
            3
        } else {
            2
        }
    );
    Ok(ExitCode::SUCCESS)
}

/// `servocell run`: exit 0 when the run met its `[expect]` (or converged, without one).
///
/// An output that could not be written: exit 3, after every other output was written.
/// A signal: the run stopped at its next step as `interrupted`, its outputs finalized,
/// exit 130 (SIGINT) or 143 (SIGTERM).
fn run(
    s: &Scenario,
    options: &RunOptions,
    outputs: &OutputOptions,
    live: Option<LiveServer>,
) -> Result<ExitCode> {
    let (output, files) = match record_run_live(s, options, outputs, live) {
        Ok(written) => written,
        Err(e) => {
            if let Some(output) = &e.output {
                say!("{}", output.summary.one_line());
            }
            return Ok(report_output_failure(&e));
        }
    };
    say!("{}", output.summary.one_line());
    say!(
        "wrote {}{}{}{}",
        outputs.dir.display(),
        files
            .mcap
            .as_ref()
            .map(|(p, st)| format!(", {} ({} messages)", p.display(), st.messages))
            .unwrap_or_default(),
        files
            .gif
            .as_ref()
            .map(|(p, n)| format!(", {} ({n} frames)", p.display()))
            .unwrap_or_default(),
        if files.plots.is_empty() {
            String::new()
        } else {
            format!(", {} plot files", files.plots.len())
        }
    );
    if let Some((n, info)) = &files.frames {
        say!(
            "wrote {n}{} frames to {} ({info})",
            match output.trace.len() {
                steps if steps > *n => format!(" of {steps}"),
                _ => String::new(),
            },
            outputs.dir.join("frames").display()
        );
    }
    if let Some(code) = interrupted(&output.summary.scenario) {
        return Ok(code);
    }
    let expectations = s.file.expect.as_ref().map(|e| e.check(&output.summary));
    match &expectations {
        Some(Ok(())) => say!("expectations of [expect]: met"),
        Some(Err(failures)) => {
            for f in failures {
                say!("expectation not met: {f}");
            }
        }
        None => {}
    }
    let ok = match expectations {
        Some(result) => result.is_ok(),
        None => output.summary.status == Status::Converged,
    };
    Ok(ExitCode::from(if ok { EXIT_OK } else { EXIT_NOT_MET }))
}

/// `servocell render`.
fn render(
    scenario: &Path,
    pose: PoseArg,
    out: Option<PathBuf>,
    view: ViewArg,
    backend: Option<BackendArg>,
    rgb: bool,
) -> Result<ExitCode> {
    // An invalid scenario is still rendered, marked with what is wrong, if its camera,
    // target and poses could be built.
    let (s, problems) = Scenario::load_for_viewing(scenario)?;
    let (target_from_camera, pose_name) = match pose {
        PoseArg::Initial => (s.target_from_initial, "initial"),
        PoseArg::Goal => (s.target_from_goal, "goal"),
        PoseArg::Aux => (
            s.target_from_auxiliary.with_context(|| {
                format!(
                    "{}: the scenario has no [poses.auxiliary]",
                    scenario.display()
                )
            })?,
            "aux",
        ),
    };
    let (kind, view_name) = match view {
        ViewArg::Camera => (ViewKind::Camera, "camera"),
        ViewArg::World => (ViewKind::World, "world"),
    };
    let (image, info) = render_view(&s, &target_from_camera, kind, backend.map(Into::into), rgb)?;
    let image = if problems.is_empty() {
        image
    } else {
        let lines: Vec<String> = problems
            .iter()
            .map(|e| format!("field `{}`: {}", e.field, e.reason))
            .collect();
        servocell::record::problems::mark_problems(&image, &lines).into()
    };
    let file_name = format!("render_{pose_name}_{view_name}.png");
    let path = match out {
        Some(dir) if dir.is_dir() || dir.as_os_str().to_string_lossy().ends_with('/') => {
            dir.join(file_name)
        }
        Some(file) => file,
        None => servocell::session::default_dir(scenario).join(file_name),
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("{}: cannot create the folder", parent.display()))?;
    }
    image
        .save(&path)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    say!(
        "{}: {view_name} view at the {pose_name} pose → {} ({info})",
        s.name,
        path.display(),
    );
    if problems.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    let invalid = servocell::scenario::ScenarioError::Invalid {
        file: scenario.to_owned(),
        errors: problems,
    };
    eprintln!("error: {invalid}");
    eprintln!("(rendered all the same, marked with these errors)");
    Ok(ExitCode::from(EXIT_REFUSED))
}

/// `servocell bench …`.
fn bench(what: BenchCommand) -> Result<ExitCode> {
    match what {
        BenchCommand::Render { backend, frames } => {
            let b = bench_render(
                BackendChoice::resolve(backend.map(Into::into))?,
                frames.max(1),
            )?;
            say!("adapter: {}", b.info);
            for t in &b.scenes {
                say!(
                    "{}×{} {}: {:.3} ms/frame mean, {:.3} ms min ({} frames, incl. readback)",
                    b.width,
                    b.height,
                    t.scene,
                    t.mean_ms,
                    t.min_ms,
                    t.frames
                );
            }
        }
        BenchCommand::Vision {
            scenario,
            backend,
            frames,
        } => {
            let s = load(&scenario, None)?;
            if s.coaxial.is_some() {
                anyhow::bail!(
                    "{}: bench vision needs a planar scenario",
                    scenario.display()
                );
            }
            let b = servocell::bench::bench_vision(&s, backend.map(Into::into), frames)?;
            say!("{}", b.report());
        }
        BenchCommand::Run {
            scenario,
            sensing,
            backend,
            repeat,
            json,
        } => {
            let s = load(&scenario, sensing)?;
            let options = RunOptions {
                backend: backend.map(Into::into),
                interrupt: Some(interrupt()?),
                ..RunOptions::default()
            };
            let b = servocell::bench::bench_run(&s, &options, repeat);
            if b.status == Status::Interrupted {
                return Ok(interrupted(&format!("bench run {}", s.name))
                    .unwrap_or(ExitCode::from(EXIT_NOT_MET)));
            }
            if json {
                say!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                say!("{}", b.report());
            }
        }
        BenchCommand::Physics {
            scenario,
            steps,
            repeat,
            json,
        } => {
            let s = load(&scenario, None)?;
            let b = servocell::bench::bench_physics(&s, steps, repeat)
                .with_context(|| scenario.display().to_string())?;
            if json {
                say!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                say!("{}", b.report());
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `servocell sweep merge DIR`.
fn sweep_merge(dir: Option<PathBuf>) -> Result<ExitCode> {
    let dir = dir.context("`servocell sweep merge DIR`: give the folder of the shard files")?;
    let agg = match servocell::sweep::merge(&dir) {
        Ok(agg) => agg,
        Err(e @ servocell::sweep::SweepError::Output { .. }) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(EXIT_OUTPUT_FAILED));
        }
        Err(e) => return Err(e.into()),
    };
    for g in &agg {
        say!("{}", group_line(g));
    }
    say!("wrote {}", dir.join("trials.csv").display());
    Ok(ExitCode::SUCCESS)
}

/// The trials a sweep resumed from its trials file.
fn say_kept(kept: usize, path: &Path) {
    if kept > 0 {
        say!(
            "resumed: {kept} trials kept from {} (--restart runs them again)",
            path.display()
        );
    }
}

/// `servocell sweep SWEEP.toml`.
fn run_sweep(
    path: &Path,
    out: Option<PathBuf>,
    shard: Option<servocell::sweep::Shard>,
    trials: Option<usize>,
    restart: bool,
    quiet: bool,
) -> Result<ExitCode> {
    use servocell::sweep::{Sweep, SweepError, SweepOptions, SweepWritten};
    let mut sw = Sweep::load(path)?;
    if let Some(n) = trials {
        anyhow::ensure!(n > 0, "--trials must be at least 1");
        sw.trials = n;
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    let dir = out.unwrap_or_else(|| Path::new("out").join("sweeps").join(stem));
    let bar = servocell::progress::sweep_progress(sw.trial_count(shard) as u64, quiet);
    let options = SweepOptions {
        interrupt: Some(interrupt()?),
        restart,
    };
    let written = sw.run_into(shard, &dir, &|| bar.inc(1), options);
    bar.finish_and_clear();
    let written = match written {
        Ok(w) => w,
        Err(e @ SweepError::Output { .. }) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(EXIT_OUTPUT_FAILED));
        }
        Err(e) => return Err(e.into()),
    };
    match written {
        SweepWritten::Interrupted {
            path,
            written,
            total,
            signal,
        } => {
            say!(
                "interrupted by {}: {written} of {total} trials written to {} — run the same command again to resume",
                signal.name(),
                path.display()
            );
            return Ok(ExitCode::from(signal.exit_code()));
        }
        SweepWritten::Shard { path, trials, kept } => {
            say_kept(kept, &path);
            let s = shard.expect("a shard's file");
            say!(
                "shard {}/{}: {trials} trials — wrote {} (combine with `servocell sweep merge {}`)",
                s.index,
                s.count,
                path.display(),
                dir.display()
            );
        }
        SweepWritten::Whole { groups, kept } => {
            say_kept(kept, &dir.join("trials.csv"));
            for g in &groups {
                say!("{}", group_line(g));
            }
            say!("wrote {}", dir.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `servocell plan`.
fn plan(scenario: &Path, out: &Path) -> Result<ExitCode> {
    let s = load(scenario, None)?;
    let line = servocell::servo::plan(&s, &RunOptions::default(), out)
        .with_context(|| format!("{}: no plan", scenario.display()))?;
    say!("{}: {line} — wrote {}", s.name, out.display());
    Ok(ExitCode::SUCCESS)
}
