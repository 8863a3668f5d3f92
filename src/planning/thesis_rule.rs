//! The thesis' own rules for choosing the §4.3.3 modifications, kept for the report.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::{HelixVariant, ReferencePath};

/// What §4.3.3 prescribes: the long way (4.78) when the optical axis meets the target
/// plane behind the camera (at negative depth) in the initial or the goal view, and the
/// convexity flip (4.76)–(4.77) when `v_pᵀ n_i > 0`. The thesis does not say which `v_p`
/// to test after (4.78); this uses that of the helix in use (built with `u_new = −u`,
/// so `v_p` changes sign), because the premise of the rule — the helix lies in the half
/// space `v_pᵀx ≥ 0` of its own frame `G` — holds for the long-way helix too (tested).
///
/// `THESIS-ERRATA.md`: these rules can pick a variant whose planned points leave the
/// image; [`super::choose_plan`] chooses by predicted margin and only reports them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThesisRule {
    /// The variant the rules pick.
    pub variant: HelixVariant,
    /// The initial optical axis meets the plane at negative depth: `n_i,z < 0`
    /// (the axis point `λ e_z` lies on the plane for `λ = d_i / n_i,z`, `d_i > 0`).
    pub initial_axis_meets_plane_behind: bool,
    /// The goal optical axis meets the plane at negative depth: `d_f / n_f,z < 0` with
    /// `n_f = R_f^{iT} n_i` and `d_f / d_i = 1 − n_iᵀ ts_f^i`.
    pub goal_axis_meets_plane_behind: bool,
    /// `v_pᵀ n_i` of the helix in use; `None` when there is no helix (line or pure
    /// rotation), where the flip has no effect and is not applied.
    pub v_p_dot_n: Option<f64>,
}

impl ThesisRule {
    /// Apply the §4.3.3 rules to the reconstruction `R_f^i`, `ts_f^i`, `n_i`.
    pub fn evaluate(r_f_i: &Matrix3<f64>, ts_f_i: &Vector3<f64>, n_i: &Vector3<f64>) -> Self {
        let initial_behind = n_i.z < 0.0;
        let n_f = r_f_i.transpose() * n_i;
        let d_f_over_d_i = 1.0 - n_i.dot(ts_f_i);
        let goal_behind = d_f_over_d_i * n_f.z < 0.0;
        let long_way = initial_behind || goal_behind;
        let base = HelixVariant::from_flags(long_way, false);
        let v_p_dot_n = ReferencePath::new(r_f_i, ts_f_i, n_i, base)
            .parameters()
            .v_p
            .map(|v| v.dot(n_i));
        let flip = v_p_dot_n.is_some_and(|d| d > 0.0);
        Self {
            variant: HelixVariant::from_flags(long_way, flip),
            initial_axis_meets_plane_behind: initial_behind,
            goal_axis_meets_plane_behind: goal_behind,
            v_p_dot_n,
        }
    }

    /// A sentence explaining the pick.
    pub fn describe(&self) -> String {
        let axis = match (
            self.initial_axis_meets_plane_behind,
            self.goal_axis_meets_plane_behind,
        ) {
            (false, false) => {
                "the optical axis meets the plane in front of the camera in both views".to_string()
            }
            (true, false) => {
                "the initial optical axis meets the plane behind the camera".to_string()
            }
            (false, true) => "the goal optical axis meets the plane behind the camera".to_string(),
            (true, true) => {
                "the optical axis meets the plane behind the camera in both views".to_string()
            }
        };
        let convexity = match self.v_p_dot_n {
            Some(d) => format!("v_p^T n_i = {d:.3}"),
            None => "no helix, so no convexity to flip".to_string(),
        };
        format!(
            "the thesis' rules (§4.3.3) would pick {} ({axis}; {convexity})",
            self.variant
        )
    }
}
