//! Off-line image path planning (thesis §4.3): the quintic time law `s(t)` (4.44)–(4.45),
//! the reference homography `H_d(s) = R_d(s)ᵀ(I − ts_d(s) n_iᵀ)` (4.49) built from a
//! reference rotation (4.51)–(4.55) and a helical scaled translation (4.56)–(4.75), the
//! §4.3.3 modifications of the helix (4.76)–(4.78), the planned image trajectories
//! `x_d(t)`, `ẋ_d(t)` (4.42)–(4.43) and a field-of-view prediction that chooses among the
//! helix variants by image margin.
//!
//! Inputs come from the two-view reconstruction, in the notation of ARCHITECTURE.md ("Frames and naming"):
//! `R_f^i` (rotation of `C_f` w.r.t. `C_i`, `initial_from_goal`), `ts_f^i = t_f^i / d_i`
//! (origin of `C_f` in `C_i` over the distance `d_i` of `C_i` from the target plane) and
//! `n_i` (unit plane normal in `C_i`, `n_iᵀP = d_i > 0` on the plane). Translations here
//! are *scaled*: in units of the unknown `d_i`.
//!
//! Reading of the printed equations (see `THESIS-ERRATA.md`): (4.55) with its sign
//! corrected, the transpose of (4.49) kept, `M_G^{Ci}` = `[v_p, v_t⊥u, u]` mapping `G` to
//! `C_i`, `M_E^G` mapping `E` to `G` with `R_E^G = Rz(−θ/2)` as printed in (4.67). With
//! this reading the original helix is the constant-twist screw motion from `C_i` to `C_f`.

pub mod coaxial_helix;
pub mod duration;
mod error;
pub mod fov;
pub mod helix;
pub mod reference;
pub mod rotation;
pub mod thesis_rule;
pub mod time_law;
pub mod trajectory;
pub mod variant;

#[cfg(test)]
mod fixtures;

pub use duration::{AutoDuration, DurationSpec, PlanTime, SpeedBudget};
pub use error::PlanningError;
pub use fov::{
    choose_plan, choose_plan_at_depths, planned_margin, predict_fov, FovReport, PlanChoice,
    PlannedMargin, BEHIND_CAMERA_MARGIN_PX,
};
pub use helix::{HelixCase, HelixParameters, ReferenceTranslation, SUBCASE_TOL};
pub use reference::ReferencePath;
pub use rotation::ReferenceRotation;
pub use thesis_rule::ThesisRule;
pub use time_law::QuinticTimeLaw;
pub use trajectory::{HomographyPath, ImagePlan};
pub use variant::{HelixVariant, VariantChoice};
