//! The final pose error of a run, thesis (6.6)–(6.7).

use nalgebra::Isometry3;
use serde::Serialize;

use crate::geometry::{rotation_angle, EulerConvention};

/// Final pose error, thesis (6.6)–(6.7), camera w.r.t. the target frame.
#[derive(Debug, Clone, Serialize)]
pub struct FinalError {
    /// `e_p = t_goal − t_reached` (mm), in the target frame.
    pub translation_mm: [f64; 3],
    /// `e_a = φ_goal − φ_reached` (deg) in `euler`, each wrapped to (−180, 180].
    pub rotation_deg: [f64; 3],
    /// The convention of `rotation_deg` (the goal pose's).
    pub euler: String,
    pub translation_norm_mm: f64,
    /// Angle of the relative rotation `R_goalᵀ R_reached` (deg).
    pub rotation_angle_deg: f64,
}

/// Thesis (6.6)–(6.7) for camera poses w.r.t. the target.
pub fn final_error(
    goal: &Isometry3<f64>,
    reached: &Isometry3<f64>,
    euler: EulerConvention,
) -> FinalError {
    let ep = (goal.translation.vector - reached.translation.vector) * 1000.0;
    let rg = goal.rotation.to_rotation_matrix().into_inner();
    let rr = reached.rotation.to_rotation_matrix().into_inner();
    let ag = euler.from_matrix(&rg);
    let ar = euler.from_matrix(&rr);
    let ea = [0, 1, 2].map(|i| crate::geometry::euler::wrap_angle(ag[i] - ar[i]).to_degrees());
    FinalError {
        translation_mm: [ep.x, ep.y, ep.z],
        rotation_deg: ea,
        euler: euler.name().to_owned(),
        translation_norm_mm: ep.norm(),
        rotation_angle_deg: rotation_angle(&(rg.transpose() * rr)).to_degrees(),
    }
}
