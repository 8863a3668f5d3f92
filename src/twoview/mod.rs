//! Geometry of two views (thesis chapter 3): pixel homography estimation (§3.3.1), the
//! Euclidean homography (§3.3.2), its decomposition into `{R_i^f, ts_i^f, n_i}` and the
//! choice of the true solution (§3.3.3), for planar targets (DLT + auxiliary view) and
//! for general 3D targets (virtual planes).
//!
//! Notation (ARCHITECTURE.md, "Frames and naming"): `H_i^f` maps the normalized homogeneous points `m̃_i` of the
//! initial view to those of the goal view, `m̃_f ∝ H_i^f m̃_i`, with
//! `H_i^f = R_i^f + ts_i^f n_iᵀ` (3.14), (3.52); `R_i^f` is `goal_from_initial`,
//! `ts_i^f = t_i^f / d_i`, and `n_i` is the unit plane normal in C_i pointing away from
//! the camera (`n_iᵀ P = d_i > 0` on the plane). Printed equations known to be wrong
//! are implemented in their corrected form (`THESIS-ERRATA.md`), cited in each item.

mod correspondences;
pub mod decomposition;
pub mod disambiguation;
pub mod dlt;
pub mod error;
pub mod euclidean;
pub mod general;
mod normalization;
pub mod planar;
#[cfg(test)]
mod synthetic;

pub use correspondences::{COLLINEAR_TOL, DUPLICATE_TOL};
pub use decomposition::{
    decompose, decompose_with_tol, is_pure_translation, polar_rotation, prune_positive_depth,
    Decomposition, HomographyMotion, MotionKind, PURE_ROTATION_TOL, PURE_TRANSLATION_TOL_RAD,
};
pub use disambiguation::{
    disambiguate_with_auxiliary, disambiguate_with_auxiliary_margin, normal_angle,
    normal_from_auxiliary, resolve_pure_rotation, Disambiguated, MIN_NORMAL_MARGIN_RAD,
};
pub use dlt::{pixel_homography, transfer_rms};
pub use error::TwoViewError;
pub use euclidean::{euclidean_homography, euclidean_homography_normalized};
pub use general::{
    best_conditioned_plane, best_reference_triple, reconstruct_general, triangulate_scaled_depths,
    virtual_plane, virtual_plane_homography, GeneralReconstruction, TripleConditioning,
    VirtualPlane,
};
pub use planar::{
    reconstruct_planar, reconstruct_planar_with, PlanarOptions, PlanarReconstruction,
};
