//! servocell: a simulated robot workcell that positions an eye-in-hand camera by
//! Image-Based Visual Servoing along image paths planned off-line (thesis
//! "Path Planning for Image Based Visual Servoing"; equation numbers are the thesis').
//!
//! One module per stage of the data flow described in `ARCHITECTURE.md`.

pub mod bench;
pub mod coaxial;
pub mod control;
pub mod feature;
pub mod foxglove;
pub mod geometry;
pub mod observe;
pub mod outcome;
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
