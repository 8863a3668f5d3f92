//! The vision pipeline (thesis §4.1.1: features extraction, matching, tracking): from a
//! grey-level image to the pixel coordinates of the target's features, in the target's
//! point order, frame after frame.
//!
//! - [`threshold`]: Otsu's threshold per window (adapts to the lighting);
//! - [`components`]: connected components with holes, reusable buffers;
//! - [`colour`]: the colour marker of rendered (colour) images;
//! - [`dots`]: area/shape filters, sub-pixel intensity-weighted centroids, ring markers;
//! - [`perspective`]: the perspective bias of a disc's centroid and its correction;
//! - [`edges`]: sub-pixel rim points from the image gradient along normals;
//! - [`coaxial_rims`]: the two circles and `p_r` of a rendered solid of revolution;
//! - [`robust_fit`]: RANSAC and refits of rim points on the direct ellipse fit of
//!   [`crate::geometry::conic`] (where the conic of (2.6) and the ellipse live);
//! - [`correspondence`]: the automatic labelling rule between views;
//! - [`corners`]: Shi–Tomasi corners of natural targets, sub-pixel (Förstner);
//! - [`klt`]: pyramidal Lucas–Kanade tracking with a forward–backward check;
//! - [`solid_layout`]: labelling the dots of a non-planar target by its known layout
//!   (P3P hypotheses, a DLT refit), hidden points reported as hidden;
//! - [`tiles`]: detection by tiles, each with its own threshold (shaded solids);
//! - [`tracking`]: identities kept frame to frame, losses reported by feature and reason;
//! - [`detection`]: one-shot detection of a whole image (`servocell detect`);
//! - [`undistort`]: measured pixels to undistorted ones (§2.4.4.1).

pub mod coaxial_rims;
pub(crate) mod colour;
pub(crate) mod components;
pub mod corners;
pub(crate) mod correspondence;
pub mod detection;
pub(crate) mod dots;
pub(crate) mod edges;
pub mod klt;
pub(crate) mod loss;
pub(crate) mod perspective;
pub(crate) mod robust_fit;
pub mod solid_layout;
pub(crate) mod threshold;
pub(crate) mod tiles;
pub(crate) mod tracking;
#[cfg(test)]
mod undistort;

#[cfg(test)]
pub(crate) mod fixture;
#[cfg(test)]
mod tests;

pub use crate::geometry::conic::{Conic, ConicFitError, Ellipse};
pub use components::{Labeller, Polarity, Window};
pub use correspondence::{CorrespondenceError, PlanarLayout};
pub use dots::{Dot, DotDetector, DotSettings};
pub use edges::{rim_points, RimSearch};
pub use loss::{FeatureLost, LossReason};
pub use robust_fit::{fit_ellipse_robust, RobustFit};
pub use tracking::{Tracker, TrackerSettings};
