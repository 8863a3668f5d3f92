//! Everything `servocell run` writes, in one call: the run with its observers (progress
//! bar, MCAP, GIF), then `summary.json`, `trace.csv` and the figures.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::observe::RunObserver;
use crate::outcome::StepRecord;
use crate::progress::RunProgress;
use crate::record::write_frames;
use crate::record::{
    write_run_plots, write_trace_csv, GifRecorder, JointLog, McapOptions, McapRecorder, McapStats,
    RecordError, RunPlotInput,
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
    pub mcap: Option<(PathBuf, McapStats)>,
    /// The GIF and its frame count.
    pub gif: Option<(PathBuf, u64)>,
    pub plots: Vec<PathBuf>,
    /// The camera frames written and the adapter that rendered them.
    pub frames: Option<(usize, RenderInfo)>,
    /// Wall-clock time spent writing outputs after the run (s): summary, trace, plots.
    pub write_time_s: f64,
}

fn io_error(path: &Path, e: std::io::Error) -> RecordError {
    RecordError {
        path: path.to_owned(),
        reason: e.to_string(),
    }
}

/// Run `scenario` and write its outputs. The run itself never fails; an error here
/// names the file that could not be written (files written before it stay readable).
pub fn record_run(
    scenario: &Scenario,
    options: &RunOptions,
    out: &OutputOptions,
) -> Result<(RunOutput, RunFiles), RecordError> {
    std::fs::create_dir_all(&out.dir).map_err(|e| io_error(&out.dir, e))?;
    let mut mcap = out
        .mcap
        .as_deref()
        .map(|p| McapRecorder::create_with(p, out.mcap_options))
        .transpose()?;
    let mut gif = out
        .gif
        .as_deref()
        .map(|p| GifRecorder::create(p, out.gif_fps))
        .transpose()?;
    let mut progress = RunProgress::new(out.quiet);
    let mut joints = JointLog::default();
    let output = {
        let mut observers: Vec<&mut dyn RunObserver> = vec![&mut progress, &mut joints];
        if let Some(m) = mcap.as_mut() {
            observers.push(m);
        }
        if let Some(g) = gif.as_mut() {
            observers.push(g);
        }
        run_observed(scenario, options, &mut observers)
    };
    let started = Instant::now();
    let mut output = output;
    // The frames first: their adapter goes into the summary. A failure is reported
    // after every other file is written.
    let frames = out.frames.then(|| {
        let dir = out.dir.join("frames");
        render_frames(scenario, out.frames_backend, &dir, &output.trace).map_err(|e| RecordError {
            path: dir,
            reason: e.to_string(),
        })
    });
    if let Some(Ok((_, info))) = &frames {
        output.summary.render = Some(info.clone());
    }
    let mut files = RunFiles {
        summary: out.dir.join("summary.json"),
        trace: out.dir.join("trace.csv"),
        ..RunFiles::default()
    };
    output
        .summary
        .write_as(&files.summary, out.reproducible)
        .map_err(|e| io_error(&files.summary, e))?;
    write_trace_csv(&files.trace, &output.trace).map_err(|e| io_error(&files.trace, e))?;
    if let Some(mut m) = mcap {
        let stats = m.finish()?;
        tracing::info!(path = %m.path().display(), messages = stats.messages, bytes = stats.bytes, "MCAP written");
        files.mcap = Some((m.path().to_owned(), stats));
    }
    if let (Some(mut g), Some(path)) = (gif, out.gif.clone()) {
        let frames = g.finish()?;
        tracing::info!(path = %path.display(), frames, "GIF written");
        files.gif = Some((path, frames));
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
        files.plots = write_run_plots(&dir, &input).map_err(|e| io_error(&dir, e))?;
        tracing::info!(dir = %dir.display(), files = files.plots.len(), "plots written");
    }
    files.frames = frames.transpose()?;
    files.write_time_s = started.elapsed().as_secs_f64();
    Ok((output, files))
}

/// `run --frames`: the camera at every step of `trace`, `dir/000000.png …`.
fn render_frames(
    s: &Scenario,
    backend: Option<BackendChoice>,
    dir: &Path,
    trace: &[StepRecord],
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
    )?;
    Ok((n, renderer.info().clone()))
}
