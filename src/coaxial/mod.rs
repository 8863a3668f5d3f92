//! Servoing on solids of revolution (thesis chapter 5): two coaxial circles plus one
//! reference point, the camera self-calibrated from the initial and goal views.
//!
//! - [`target`]: the target model (§5.1.1), the reference quadrangle, self-occlusion;
//! - [`imaged`]: `l_∞`, `v_∞`, `l_s`, `i`, `j`, `o₁`, `o₂`, `v_r`, `q_r` (§5.1.2.1, (5.1)–(5.2));
//! - [`calibration`]: `K` from two views (§5.1.2.2, (5.3)–(5.5));
//! - [`reconstruction`]: scaled pose from the quadrangles (§5.1.2.3, (5.6)–(5.7));
//! - [`refine`]: maximum-likelihood refinement of `K`, shape and poses from both views;
//! - [`sensor`]: the projected measurement of the rims (points, noise, fit);
//! - [`rendered`]: the rendered measurement (the renderer's views, the vision's rims);
//!
//! The planner of §5.1.3.2 is [`crate::planning::coaxial_helix`]; the loop's front-end
//! (§5.1.3.1, (5.8)–(5.11)) is [`crate::feature::coaxial`]. The conics (image of a
//! circle, direct ellipse fit, line–conic intersections, pencils) are
//! [`crate::geometry::conic`]'s.

pub(crate) mod calibration;
pub(crate) mod imaged;
pub(crate) mod reconstruction;
pub(crate) mod refine;
pub(crate) mod rendered;
pub(crate) mod sensor;
pub(crate) mod target;

pub use calibration::{
    calibrate, intrinsics_from_iac, relative_errors, CalibrationError, SelfCalibration, RANK_TOL,
};
pub use imaged::{
    axis_candidates, imaged_target, AxisGeometry, ImagedCandidates, ImagedError, ImagedTarget,
};
pub use reconstruction::{reconstruct, CoaxialError, CoaxialReconstruction};
pub use target::{Circle, CoaxialTarget};
