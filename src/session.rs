//! Everything `servocell run` writes, in one call: the run with its observers (progress
//! bar, `trace.csv`, MCAP, GIF, the live stream to Foxglove: written as the run goes, handed to the OS about every
//! second, `crate::record::flush`), then `summary.json` (whole or absent, `crate::output_file`) and the figures.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::observe::RunObserver;
use crate::outcome::StepRecord;
use crate::progress::RunProgress;
use crate::record::write_frames;
use crate::record::{
    write_run_plots, GifRecorder, JointLog, LiveServer, McapOptions, McapRecorder, McapStats,
    RecordError, RunPlotInput, TraceRecorder,
};
use crate::render::{BackendChoice, RenderInfo, Renderer};
use crate::scenario::{scenario_scene, scenario_settings, Scenario};
use crate::servo::{run, run_observed, RunOptions, RunOutput};

/// What to write besides `summary.json` and `trace.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputOptions {
    /// The output folder.
    pub dir: PathBuf,
    /// The MCAP file (`None`: no MCAP).
    pub mcap: Option<PathBuf>,
    /// What the MCAP writes at which rate.
    pub mcap_options: McapOptions,
    /// The animated GIF of the camera view (`None`: none).
    pub gif: Option<PathBuf>,
    /// GIF frames per simulated second.
    pub gif_fps: f64,
    /// Write the figures to `dir/plots/`.
    pub plots: bool,
    /// Also run the task by plain IBVS (`x_d = x_f`, no recorders) and overlay it on
    /// the figures; the summary is the planned run's.
    pub compare_no_plan: bool,
    /// No progress bar.
    pub quiet: bool,
    /// `summary.json` without the wall time (byte-identical for the same seed).
    pub reproducible: bool,
    /// Render the camera at every control step into `dir/frames/` (after the run,
    /// from its trace; the adapter goes into the summary's `render`).
    pub frames: bool,
    /// The graphics backend of the frames (`None`: the scenario's, else the
    /// environment's, else auto).
    pub frames_backend: Option<BackendChoice>,
}

/// The default output folder of a scenario file: `out/<file stem>` (two files with one
/// `name` do not share it).
pub fn default_dir(scenario_file: &Path) -> PathBuf {
    let stem = scenario_file
        .file_stem()
        .map_or_else(|| "scenario".into(), |s| s.to_string_lossy().into_owned());
    Path::new("out").join(stem)
}

/// Remove from `out.dir` what an earlier run wrote there (`summary.json`, `trace.csv`,
/// `run.mcap`, the figures in `plots/`, the frames in `frames/`), so that the folder never
/// mixes two runs: a file this run does not write again would otherwise stay beside its
/// outputs. Only those names are touched; anything else in the folder is left alone.
fn clear_earlier_outputs(out: &OutputOptions) -> Result<(), RecordError> {
    let remove = |path: &Path| match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io_error(path, e)),
    };
    for name in ["summary.json", "trace.csv", "run.mcap"] {
        remove(&out.dir.join(name))?;
    }
    let ours = |dir: &str, p: &Path| match dir {
        "plots" => p.extension().is_some_and(|x| x == "png" || x == "svg"),
        _ => {
            p.extension().is_some_and(|x| x == "png")
                && p.file_stem().is_some_and(|s| {
                    s.len() == 6 && s.to_string_lossy().bytes().all(|b| b.is_ascii_digit())
                })
        }
    };
    for dir in ["plots", "frames"] {
        let folder = out.dir.join(dir);
        let Ok(entries) = std::fs::read_dir(&folder) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_file() && ours(dir, &p) {
                remove(&p)?;
            }
        }
        // Left in place when it holds anything else.
        let _ = std::fs::remove_dir(&folder);
    }
    Ok(())
}

impl OutputOptions {
    /// The defaults of `servocell run`: `dir/run.mcap`, plots, no GIF.
    pub fn in_dir(dir: &Path) -> Self {
        Self {
            dir: dir.to_owned(),
            mcap: Some(dir.join("run.mcap")),
            mcap_options: McapOptions::default(),
            gif: None,
            gif_fps: crate::record::gif::GIF_FPS,
            plots: true,
            compare_no_plan: false,
            quiet: false,
            reproducible: false,
            frames: false,
            frames_backend: None,
        }
    }
}

/// The files a run wrote.
#[derive(Debug, Clone, Default)]
pub struct RunFiles {
    pub summary: PathBuf,
    pub trace: PathBuf,
    /// The trace's rows.
    pub trace_rows: u64,
    pub mcap: Option<(PathBuf, McapStats)>,
    /// The GIF and its frame count.
    pub gif: Option<(PathBuf, u64)>,
    pub plots: Vec<PathBuf>,
    /// The camera frames written (fewer than the trace's steps when an interrupt
    /// stopped them) and the adapter that rendered them.
    pub frames: Option<(usize, RenderInfo)>,
    /// Every file written whole, in the order written (a folder: all of its files).
    pub complete: Vec<PathBuf>,
    /// Wall-clock time spent writing outputs after the run (s): summary, trace, plots.
    pub write_time_s: f64,
}

/// Outputs of a run that could not be written.
#[derive(Debug)]
pub struct SessionError {
    /// Each file that could not be written, and why.
    pub failures: Vec<RecordError>,
    /// The run, when it ran (`None`: its outputs could not be created).
    pub output: Option<Box<RunOutput>>,
    /// What was written (`complete`: the files written whole).
    pub files: Box<RunFiles>,
}

impl std::fmt::Display for SessionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let failures: Vec<String> = self.failures.iter().map(|e| e.to_string()).collect();
        write!(f, "{}", failures.join("; "))
    }
}

impl std::error::Error for SessionError {}

impl SessionError {
    fn before_the_run(failure: RecordError) -> Self {
        Self {
            failures: vec![failure],
            output: None,
            files: Box::default(),
        }
    }
}

fn io_error(path: &Path, e: std::io::Error) -> RecordError {
    RecordError {
        path: path.to_owned(),
        reason: e.to_string(),
    }
}

/// Run `scenario` and write its outputs. The run itself never fails (an interrupt ends
/// it as `interrupted`, with every output finalized); every output is attempted, and an
/// error names each file that could not be written and why, with the files that were
/// written whole ([`SessionError`]). `summary.json` is written whole or not at all.
pub fn record_run(
    scenario: &Scenario,
    options: &RunOptions,
    out: &OutputOptions,
) -> Result<(RunOutput, RunFiles), SessionError> {
    record_run_live(scenario, options, out, None)
}

/// [`record_run`], and the run streamed live to the Foxglove app through `live` (the
/// channels and messages of `run.mcap`, at `out.mcap_options`' image rate; the server
/// stops when the run ends).
pub fn record_run_live(
    scenario: &Scenario,
    options: &RunOptions,
    out: &OutputOptions,
    live: Option<LiveServer>,
) -> Result<(RunOutput, RunFiles), SessionError> {
    let setup = |e| SessionError::before_the_run(e);
    std::fs::create_dir_all(&out.dir).map_err(|e| setup(io_error(&out.dir, e)))?;
    clear_earlier_outputs(out).map_err(setup)?;
    let mut files = RunFiles {
        summary: out.dir.join("summary.json"),
        trace: out.dir.join("trace.csv"),
        ..RunFiles::default()
    };
    let mut trace = TraceRecorder::create(&files.trace).map_err(setup)?;
    let mut mcap = out
        .mcap
        .as_deref()
        .map(|p| McapRecorder::create_with(p, out.mcap_options))
        .transpose()
        .map_err(setup)?;
    let mut gif = out
        .gif
        .as_deref()
        .map(|p| GifRecorder::create(p, out.gif_fps))
        .transpose()
        .map_err(setup)?;
    let mut live = live.map(|server| McapRecorder::live(server, out.mcap_options));
    let mut progress = RunProgress::new(out.quiet);
    let mut joints = JointLog::default();
    let output = {
        let mut observers: Vec<&mut dyn RunObserver> = vec![&mut progress, &mut joints, &mut trace];
        if let Some(m) = mcap.as_mut() {
            observers.push(m);
        }
        if let Some(g) = gif.as_mut() {
            observers.push(g);
        }
        if let Some(l) = live.as_mut() {
            observers.push(l);
        }
        run_observed(scenario, options, &mut observers)
    };
    // The live stream ends with the run (a client's failure does not fail the run).
    if let Some(mut l) = live {
        let _ = l.finish();
    }
    let started = Instant::now();
    let mut output = output;
    let mut failures = Vec::new();
    // The frames first: their adapter goes into the summary.
    if out.frames {
        let dir = out.dir.join("frames");
        match render_frames(scenario, out.frames_backend, &dir, &output.trace, options) {
            Ok((n, info)) => {
                output.summary.render = Some(info.clone());
                // Fewer frames than steps: an interrupt stopped them (each one written is
                // whole).
                if n == output.trace.len() {
                    files.complete.push(dir);
                }
                files.frames = Some((n, info));
            }
            Err(e) => failures.push(RecordError {
                path: dir,
                reason: e.to_string(),
            }),
        }
    }
    match output.summary.write_as(&files.summary, out.reproducible) {
        Ok(()) => files.complete.push(files.summary.clone()),
        Err(e) => failures.push(io_error(&files.summary, e)),
    }
    match trace.finish() {
        Ok(rows) => {
            files.trace_rows = rows;
            files.complete.push(files.trace.clone());
        }
        Err(e) => failures.push(e),
    }
    if let Some(mut m) = mcap {
        match m.finish() {
            Ok(stats) => {
                tracing::info!(path = %m.path().display(), messages = stats.messages, bytes = stats.bytes, "MCAP written");
                files.complete.push(m.path().to_owned());
                files.mcap = Some((m.path().to_owned(), stats));
            }
            Err(mut e) => {
                e.reason += &match m.flushed_to_s() {
                    Some(t) => format!(
                        " (its chunks up to t = {t:.3} s at least are whole and readable: docs/scenarios.md, \"Recovering an unfinished recording\")"
                    ),
                    None => " (the chunks it holds whole, if any, are readable: docs/scenarios.md, \"Recovering an unfinished recording\")".to_owned(),
                };
                failures.push(e);
            }
        }
    }
    if let (Some(mut g), Some(path)) = (gif, out.gif.clone()) {
        match g.finish() {
            Ok(0) => {
                tracing::info!(path = %path.display(), "no GIF: the run ended before its first frame")
            }
            Ok(frames) => {
                tracing::info!(path = %path.display(), frames, "GIF written");
                files.complete.push(path.clone());
                files.gif = Some((path, frames));
            }
            Err(e) => failures.push(e),
        }
    }
    if out.plots {
        let dir = out.dir.join("plots");
        let compared = out.compare_no_plan.then(|| {
            let plain = RunOptions {
                no_plan: true,
                keep_trace: true,
                ..*options
            };
            run(scenario, &plain).trace
        });
        let input = RunPlotInput {
            scenario,
            trace: &output.trace,
            plan: output.reference.as_ref().and_then(|r| r.planned_paths()),
            views: output
                .views
                .as_ref()
                .map(|[i, g]| [i.as_slice(), g.as_slice()]),
            joints: &joints.0,
            compare: compared.as_deref(),
        };
        match write_run_plots(&dir, &input) {
            Ok(plots) => {
                tracing::info!(dir = %dir.display(), files = plots.len(), "plots written");
                files.complete.extend(plots.iter().cloned());
                files.plots = plots;
            }
            Err(e) => failures.push(io_error(&dir, e)),
        }
    }
    files.write_time_s = started.elapsed().as_secs_f64();
    if failures.is_empty() {
        Ok((output, files))
    } else {
        Err(SessionError {
            failures,
            output: Some(Box::new(output)),
            files: Box::new(files),
        })
    }
}

/// `run --frames`: the camera at every step of `trace`, `dir/000000.png …`.
/// Stops early (fewer frames) when `options.interrupt` asks to.
fn render_frames(
    s: &Scenario,
    backend: Option<BackendChoice>,
    dir: &Path,
    trace: &[StepRecord],
    options: &RunOptions,
) -> Result<(usize, RenderInfo), Box<dyn std::error::Error>> {
    let settings = scenario_settings(s, backend)?;
    let mut renderer = Renderer::new(&s.camera, &settings)?;
    let mut scene = renderer.upload(&scenario_scene(s))?;
    let n = write_frames(
        dir,
        &mut renderer,
        &mut scene,
        trace.iter().map(|r| (&r.target_from_camera, r.time_s)),
        s.file.occluder.as_ref(),
        options.interrupt,
    )?;
    Ok((n, renderer.info().clone()))
}
