//! Why a two-view reconstruction failed. Every variant names the view and the point
//! indices involved where that makes sense, so a user can find the bad measurement.

use nalgebra::Vector3;

/// Errors of the two-view geometry stage (homography estimation, normalization,
/// decomposition, disambiguation).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TwoViewError {
    /// Not enough correspondences for the method.
    #[error("{method} needs at least {needed} point correspondences, got {got}")]
    TooFewPoints {
        method: &'static str,
        needed: usize,
        got: usize,
    },

    /// The point lists of two views have different lengths.
    #[error("the {view} view has {got} points but the initial view has {expected}")]
    LengthMismatch {
        view: &'static str,
        expected: usize,
        got: usize,
    },

    /// A coordinate is NaN or infinite.
    #[error("point {index} of the {view} view is not finite")]
    NonFinite { view: &'static str, index: usize },

    /// Two points of one view coincide (numerically).
    #[error("points {first} and {second} of the {view} view coincide")]
    DuplicatePoints {
        view: &'static str,
        first: usize,
        second: usize,
    },

    /// Three of four points are collinear, so the homography is not determined.
    #[error("points {indices:?} of the {view} view are collinear: a homography needs four points, no three of them collinear")]
    Collinear {
        view: &'static str,
        indices: [usize; 3],
    },

    /// The linear system does not have a well separated one-dimensional null space.
    #[error("degenerate configuration: {reason}")]
    Degenerate { reason: String },

    /// The camera intrinsics are unusable.
    #[error("invalid intrinsics: {0}")]
    InvalidIntrinsics(String),

    /// Corrected (3.51): the points disagree on the sign of `m̃_fᵀ H m̃_i`.
    #[error("the sign of the Euclidean homography is inconsistent over the points ({positive} positive, {negative} negative m_fᵀ H m_i): wrong correspondences or points off the plane")]
    InconsistentSign { positive: usize, negative: usize },

    /// No decomposition passes the positive-depth test (corrected (3.67)).
    #[error("no decomposition of the homography puts every point in front of the {view} camera")]
    NoPhysicalSolution { view: &'static str },

    /// A disambiguation step was given no candidates.
    #[error("no candidate solutions for the {pair} view pair")]
    NoCandidates { pair: &'static str },

    /// The third view (or the second virtual plane) does not separate the candidates.
    #[error("cannot choose between the two candidate solutions: best match {best_rad:.3e} rad, runner-up {runner_up_rad:.3e} rad (a margin of at least {min_margin_rad:.3e} rad is required)")]
    Ambiguous {
        best_rad: f64,
        runner_up_rad: f64,
        min_margin_rad: f64,
    },

    /// The motion (I_i, I_f) is a pure rotation, so n_i must come from (I_i, I_a), and
    /// that pair has two physically valid normals: n_i is not determined.
    #[error("the initial→goal motion is a pure rotation and the auxiliary view leaves two candidate plane normals {candidates:?}: n_i is ambiguous (use another auxiliary view)")]
    AmbiguousNormal { candidates: [Vector3<f64>; 2] },

    /// The auxiliary view was taken without translation from the initial view, so it
    /// carries no information on the plane normal.
    #[error("the initial→auxiliary motion is a pure rotation: the auxiliary view carries no information on the plane normal")]
    AuxiliaryWithoutTranslation,

    /// No parallax between the two views (pure rotation, or all points on the virtual
    /// plane): the virtual-plane method of §3.3.1.1 is undefined; use the DLT.
    #[error("no parallax between the views (pure rotation or a planar target): the virtual-plane method needs points off the plane and a translation; use the planar DLT")]
    NoParallax,

    /// A reference-point triple is invalid.
    #[error("invalid reference points {indices:?}: {reason}")]
    InvalidReference { indices: [usize; 3], reason: String },

    /// A numerical routine did not converge.
    #[error("{routine} did not converge")]
    NotConverged { routine: &'static str },
}
