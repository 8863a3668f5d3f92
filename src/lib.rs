//! servocell: a simulated robot workcell that positions an eye-in-hand camera by
//! Image-Based Visual Servoing along image paths planned off-line (thesis
//! "Path Planning for Image Based Visual Servoing"; equation numbers are the thesis').
//! ARCHITECTURE.md describes the data flow, the modules and their layers.
//!
//! What a user of the crate calls:
//! - load and check a scenario: [`Scenario::load`] ([`scenario`]);
//! - run it: [`run`] / [`run_observed`] ([`servo`], the one servo loop), or with every
//!   output file: [`record_run`] ([`session`]); the off-line stage alone: [`plan`];
//!   what a run gives: [`Summary`], [`Status`] ([`outcome`]); watch a run:
//!   [`observe::RunObserver`]; recorders and figures: [`record`]; progress bars:
//!   [`progress`];
//! - sweep many runs: [`Sweep`] ([`sweep`]); measure speed: [`bench`];
//! - render a camera image: [`render::Renderer`], [`scenario::render_view`]; detect
//!   features in an image: [`vision::detection::detect_file`];
//! - the building blocks: [`geometry`] (SE(3), camera model, conics), [`twoview`]
//!   (homographies and their decomposition), [`planning`] (helices, time law, image
//!   trajectories, field of view), [`control`] (IBVS law, depth estimation), [`coaxial`]
//!   (solids of revolution, self-calibration), [`robot`] (URDF, kinematics, the rapier
//!   arm), [`platform`], [`sensing`], [`feature`] (the loop's front-ends);
//! - stop on SIGINT/SIGTERM: [`interrupt`]; files whole or absent: [`output_file`].

pub mod bench;
pub mod coaxial;
pub mod control;
pub mod feature;
pub mod foxglove;
pub mod geometry;
pub mod interrupt;
pub mod observe;
pub mod outcome;
pub mod output_file;
pub mod planning;
pub mod platform;
pub mod progress;
pub mod record;
pub mod render;
pub mod robot;
pub mod scenario;
pub mod sensing;
pub mod servo;
pub mod session;
pub mod sweep;
pub mod twoview;
pub mod vision;

pub use outcome::{Status, Summary};
pub use scenario::Scenario;
pub use servo::{plan, run, run_observed, RunOptions, RunOutput};
pub use session::{record_run, record_run_live, OutputOptions};
pub use sweep::Sweep;
