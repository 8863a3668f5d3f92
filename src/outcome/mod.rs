//! What a run produces, below the loop that produces it: how it ended ([`Status`]),
//! the summary and its sections, the per-step record, the final pose error, where the
//! wall time went, and the seeds of its random streams. Recorders, scenarios, sweeps
//! and benchmarks read these types without importing the loop (ARCHITECTURE.md,
//! "Layers").

mod pose_error;
mod status;
mod step;
mod summary;
mod timing;

pub use pose_error::{final_error, FinalError};
pub use status::Status;
pub use step::StepRecord;
pub use summary::{
    AuxiliaryView, CoaxialSummary, ControlSummary, DepthSummary, ImageErrorSummary, LostFeature,
    PlanSummary, ReconstructionSummary, Summary, VirtualPlanesSummary,
};
pub use timing::RunTiming;

/// Seeds of the independent random streams of a run, derived from the scenario seed.
pub fn stream_seed(seed: u64, stream: u64) -> u64 {
    // SplitMix64 step: decorrelates the streams of neighbouring seeds.
    let mut z = seed.wrapping_add(stream.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
