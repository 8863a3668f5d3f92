//! What a run leaves behind: `summary.json` (the final pose error and how the run went),
//! `trace.csv` (one row per control step), `run.mcap` (the whole run for Foxglove), the
//! thesis' figures in `plots/`, an animated GIF of the camera view and the camera frames
//! (`frames/000000.png …`); and the run streamed live to the Foxglove app (`live`).

pub(crate) mod camera_view;
pub(crate) mod canvas;
pub(crate) mod figure;
pub mod flush;
pub(crate) mod frames;
pub mod gif;
pub mod live;
pub mod mcap_recorder;
pub(crate) mod plots;
pub mod problems;
pub mod trace;

pub use frames::{frame_path, write_frames, FrameError};
pub use gif::GifRecorder;
pub use live::{LiveError, LiveServer, Pacing, DEFAULT_LIVE_ADDR};
pub use mcap_recorder::{McapOptions, McapRecorder, McapStats, RecordError};
pub use plots::{write_monte_carlo_plot, write_run_plots, JointLog, MonteCarloPoint, RunPlotInput};
pub use trace::{write_trace_csv, TraceRecorder};
