//! The IBVS controller of thesis §4.2: the interaction matrix of image points, the
//! control law with planning feed-forward and its gain, the speed limits, the adaptive
//! estimation of point depths, and when a run has converged or diverged.

pub mod convergence;
pub mod depth;
pub mod divergence;
pub mod gain;
pub mod ibvs;
pub mod interaction;
pub mod limits;

pub use convergence::{Convergence, StopSpec};
pub use depth::{DepthEstimator, DepthSettings};
pub use divergence::DepthDivergence;
pub use gain::{AdaptiveGain, Gain};
pub use ibvs::{ControlError, IbvsLaw};
pub use interaction::{point_interaction, stacked_interaction};
pub use limits::{Limited, OnLimit, SpeedLimits};
