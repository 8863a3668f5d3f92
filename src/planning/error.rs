//! Why a plan could not be built from the given inputs.

/// Invalid input to the planner. Each message names the offending quantity and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanningError {
    /// The planning time `t_f` of (4.44) must be positive and finite.
    #[error("planning duration t_f must be a positive finite number of seconds, got {0}")]
    InvalidDuration(f64),
    /// An input holds a NaN or an infinity.
    #[error("{what} contains a non-finite value")]
    NonFinite { what: &'static str },
    /// `R_f^i` is not a proper rotation (to the tolerance [`super::fov::INPUT_TOL`]).
    #[error(
        "R_f^i is not a rotation matrix: |R^T R - I| = {orthogonality_error:e}, det R = {det}"
    )]
    NotARotation { orthogonality_error: f64, det: f64 },
    /// `n_i` must be a unit vector: the helix depends on how `ts_f^i n_iᵀ` is split.
    #[error("the plane normal n_i must be a unit vector, its norm is {0}")]
    NormalNotUnit(f64),
    /// Nothing to plan.
    #[error("no feature points to plan for")]
    NoPoints,
    /// Corrected (3.51)/(3.67): `n_iᵀ m̃_i = d_i / Z_i` must be positive for a point of
    /// the plane seen by the initial camera.
    #[error(
        "initial point {index} is not on the visible side of the plane: n_i^T m_i = {value} (must be > 0)"
    )]
    PointNotOnPlane { index: usize, value: f64 },
    /// A point off the features' plane must be in front of the initial camera: its
    /// scaled depth `ζ = Z_i / d_i` positive and finite.
    #[error(
        "initial point {index} has scaled depth Z_i/d_i = {value} (must be positive and finite)"
    )]
    InvalidDepth { index: usize, value: f64 },
    /// One scaled depth per point.
    #[error("{depths} scaled depths for {points} points")]
    DepthCount { depths: usize, points: usize },
    /// The camera model cannot be used for the field-of-view prediction.
    #[error("camera: {0}")]
    InvalidCamera(String),
    /// The required image margin must be a finite number of pixels.
    #[error("field-of-view margin must be a finite number of pixels, got {0}")]
    InvalidMargin(f64),
    /// The helix axis of §5.1.3.2 cannot be built (the message says why).
    #[error("helix axis: {0}")]
    DegenerateAxis(String),
}
