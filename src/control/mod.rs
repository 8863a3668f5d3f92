//! The IBVS controller of thesis §4.2: the interaction matrix of image points, the
//! control law with planning feed-forward, and the adaptive estimation of point depths.

pub mod convergence;
pub mod depth;
pub mod ibvs;
pub mod interaction;

pub use convergence::{Convergence, StopSpec};
pub use depth::{DepthEstimator, DepthSettings};
pub use ibvs::{ControlError, IbvsLaw};
pub use interaction::{point_interaction, stacked_interaction};
