//! What a run leaves behind: `summary.json` (the final pose error and how the run went)
//! and `trace.csv` (one row per control step), camera frames (`frames/000000.png …`).

pub mod frames;
pub mod plan_files;
pub mod summary;
pub mod trace;

pub use frames::{frame_path, write_frames, FrameError};
pub use plan_files::write_plan;
pub use summary::{
    DepthSummary, FinalError, ImageErrorSummary, LostFeature, PlanSummary, ReconstructionSummary,
    Summary,
};
pub use trace::{write_trace_csv, StepRecord};
