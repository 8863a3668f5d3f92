//! `summary.json`: one document per run. Field names are part of the file format that
//! regression tests read; see `docs/scenarios.md` ("The summary").

use std::path::Path;

use serde::Serialize;

use super::{FinalError, Status};
use crate::planning::coaxial_helix::SingularPlanes;
use crate::planning::{FovReport, HelixParameters};
use crate::sensing::LossReason;

/// The whole summary.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub status: Status,
    /// Why the run ended that way, in words.
    pub status_detail: String,
    pub platform: String,
    pub sensing: String,
    pub seed: u64,
    pub final_error: FinalError,
    /// Joint tracking of the robot's PD loop (`platform = robot`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robot: Option<crate::platform::TrackingSummary>,
    pub image_error_px: ImageErrorSummary,
    /// The gain and the speed limits as the loop met them.
    pub control: ControlSummary,
    pub plan: PlanSummary,
    pub reconstruction: Option<ReconstructionSummary>,
    pub depth: DepthSummary,
    /// Set when the run ended with `features_lost`.
    pub lost_feature: Option<LostFeature>,
    /// Control steps executed.
    pub steps: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// The adapter and backend that rendered the frames (`run --frames`), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub render: Option<crate::render::RenderInfo>,
    /// Coaxial targets (thesis chapter 5): self-calibration, helix, errors in % of the
    /// displacement.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coaxial: Option<CoaxialSummary>,
    /// The auxiliary view chosen automatically (planar targets without
    /// `poses.auxiliary`); `null` when the file gives one or the target needs none.
    pub auxiliary_view: Option<AuxiliaryView>,
    /// Non-fatal problems of the scenario's validation (the robot model's).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// An automatic auxiliary view (`scenario::auxiliary`): the goal camera turned by
/// `turn_deg` about `axis_goal` (unit, goal camera frame) through `pivot_m` (the target's
/// centroid in T), to the camera position `position_m` (T).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AuxiliaryView {
    pub turn_deg: f64,
    pub axis_goal: [f64; 3],
    pub pivot_m: [f64; 3],
    pub position_m: [f64; 3],
    /// The separation of the two decompositions it gives on exact projections (deg);
    /// `null`: a single candidate.
    pub margin_deg: Option<f64>,
    /// A pure rotation whose plane normal no turn resolved (the run takes the more
    /// fronto-parallel candidate).
    pub normal_ambiguous: bool,
}

/// The coaxial part of the summary.
#[derive(Debug, Clone, Serialize)]
pub struct CoaxialSummary {
    /// `K̂` as `[fx, fy, skew, cx, cy]` and its relative errors (skew relative to fx).
    pub k_estimate: [f64; 5],
    pub k_true: [f64; 5],
    pub k_relative_error: [f64; 5],
    pub calibration_residual: f64,
    pub calibration_conditioning: f64,
    /// σ (px) of the refinement's prior on the principal point about the image centre
    /// (`self_calibration.principal_point_prior_px`); `null`: none.
    pub principal_point_prior_px: Option<f64>,
    /// Translational / rotational positioning error in % of the camera displacement
    /// (thesis §6.1.2.2, Fig. 6.18).
    pub translation_error_percent: f64,
    pub rotation_error_percent: f64,
    pub displacement_m: f64,
    pub displacement_deg: f64,
    pub helix_axis: String,
    pub helix_radius_initial: Option<f64>,
    pub helix_radius_final: Option<f64>,
    pub helix_angle_deg: Option<f64>,
    /// Predicted smallest margin of the planned quadrangle vertices (px, with `K̂`).
    pub planned_min_margin_px: Option<f64>,
    pub singular_planes: Option<SingularPlanes>,
    /// Scaled-pose reconstruction errors against ground truth.
    pub rotation_error_deg: f64,
    pub normal_error_deg: f64,
    pub scaled_translation_rel_error: f64,
}

/// Image errors in pixels.
#[derive(Debug, Clone, Serialize)]
pub struct ImageErrorSummary {
    /// RMS over the points of `‖p − p_d‖` at the last step.
    pub final_rms: f64,
    /// Largest `‖p − p_d‖` of any point at any step (`p_d` = planned position; the goal
    /// position without planning).
    pub max_tracking: f64,
    /// Largest `‖p − p_d‖` after the planned duration (the settling phase).
    pub max_after_plan: f64,
}

/// The control law as the loop ran it.
#[derive(Debug, Clone, Serialize)]
pub struct ControlSummary {
    /// `constant` or `adaptive` (`control.gain`).
    pub gain: String,
    /// The gain of the first and the last step (1/s).
    pub gain_first: f64,
    pub gain_last: f64,
    /// `saturate` or `stop` (`control.on_limit`).
    pub on_limit: String,
    /// Steps whose commanded twist was scaled into the speed limits, and their time (s).
    pub saturated_steps: u64,
    pub saturated_s: f64,
    /// The smallest factor a twist was scaled by (1: never beyond the limits).
    pub smallest_speed_scale: f64,
}

/// The plan that was executed.
#[derive(Debug, Clone, Serialize)]
pub struct PlanSummary {
    pub enabled: bool,
    /// Helix variant executed (`none` without planning).
    pub variant: String,
    /// How it was requested (`auto` or a name).
    pub requested: String,
    /// Smallest predicted distance of a planned point to the image border (px).
    pub min_margin_px: Option<f64>,
    pub feasible: Option<bool>,
    pub duration_s: Option<f64>,
    pub reason: String,
    pub helix: Option<HelixParameters>,
    /// The prediction of every variant.
    pub variants: Vec<FovReport>,
    /// Robot runs: the joint-space check of every variant checked, in the order tried
    /// (the first feasible one is executed).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub joint_check: Vec<crate::robot::JointCheck>,
    /// Robot runs: the pairs of bodies the check's collision test leaves out, and why
    /// (adjacent links, pairs within the clearance at rest).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub collision_excluded: Vec<crate::robot::ExcludedPair>,
}

/// The two-view reconstruction against ground truth.
#[derive(Debug, Clone, Serialize)]
pub struct ReconstructionSummary {
    /// `general`, `pure_rotation` or `pure_translation`.
    pub motion: String,
    /// Angle between the estimated and the true `R_f^i` (deg).
    pub rotation_error_deg: f64,
    /// Angle between the estimated and the true plane normal `n_i` (deg).
    pub normal_error_deg: f64,
    /// `‖ts_est − ts_true‖ / ‖ts_true‖` (0 when there is no translation).
    pub scaled_translation_rel_error: f64,
    /// How much worse the rejected decomposition matched the auxiliary view's normals
    /// (deg); absent when the positive-depth test alone left one candidate.
    pub disambiguation_margin_deg: Option<f64>,
    /// Angle between `n_i` from (I_i, I_f) and from (I_i, I_a) (deg): 0 on exact data.
    pub normal_consistency_deg: Option<f64>,
    /// Physically valid decompositions after the positive-depth test (1 or 2).
    pub candidates: usize,
    /// RMS transfer error of the pixel homography (px).
    pub transfer_rms_px: f64,
    /// Pure rotation whose plane normal the views could not determine: the more
    /// fronto-parallel candidate was used for the initial depths only.
    pub normal_ambiguous: bool,
    /// A non-planar target's two virtual planes (thesis §3.3.1.1, §3.3.3); the fields
    /// above then refer to the first (`normal_error_deg`: its normal, `transfer_rms_px`:
    /// its homography on its three points).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub virtual_planes: Option<VirtualPlanesSummary>,
}

/// The virtual planes of a non-planar target's reconstruction.
#[derive(Debug, Clone, Serialize)]
pub struct VirtualPlanesSummary {
    /// Each plane's reference triple and the conditioning of its system (3.31), the
    /// criterion that chose it.
    pub planes: [crate::twoview::TripleConditioning; 2],
    /// Angle between the rotations of the matched solutions of the two planes (deg).
    pub rotation_disagreement_deg: f64,
    /// The same for the runner-up candidate (deg): the disambiguation margin.
    pub runner_up_disagreement_deg: Option<f64>,
    /// Largest relative error of the triangulated scaled depths `Z_i / d_i` against
    /// ground truth (%).
    pub scaled_depth_error_max_percent: f64,
}

/// Depth estimation and the scale it reveals (thesis §6.1.2.1).
#[derive(Debug, Clone, Serialize)]
pub struct DepthSummary {
    pub adaptive: bool,
    /// Estimate of the unknown distance `d_i` of the initial camera from the target
    /// plane (m), from the final depth estimates (which estimate it at the goal):
    /// `null` when the run did not end there (`estimates_withheld` says why).
    pub scale_estimate: f64,
    /// The true `d_i` (m).
    pub true_scale: f64,
    pub scale_error_percent: f64,
    /// Estimated largest distance between two target points (m) = real target size;
    /// `null` with `scale_estimate`.
    pub target_size_estimate_m: f64,
    pub target_size_true_m: f64,
    /// Largest `|Z_j − Ẑ_j|` at the last step (m).
    pub final_depth_error_max_m: f64,
    /// Whether the camera translated enough for depth to be observable.
    pub observable: bool,
    /// The depth filter's final estimate of the relative error `ε` of its motion model
    /// (0: the innovations are white; e.g. 0.3 with a K 40 % off), `control/depth.rs`.
    pub model_error: f64,
    /// Time (s) during which the filter's model check withheld the depth correction.
    pub correction_withheld_s: f64,
    /// Why `scale_estimate`, `scale_error_percent` and `target_size_estimate_m` are
    /// `null` (the run diverged or lost its features away from the goal, where the
    /// depths do not give `d_i`); absent when they are given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimates_withheld: Option<String>,
}

/// The feature that ended a run with `features_lost`.
#[derive(Debug, Clone, Serialize)]
pub struct LostFeature {
    /// Name of the feature (`point 2`).
    pub feature: String,
    pub index: usize,
    pub frame: u64,
    pub time_s: f64,
    pub reason: LossReason,
}

impl Summary {
    /// Write as pretty JSON.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        self.write_as(path, false)
    }

    /// Write as pretty JSON, whole or not at all
    /// ([`crate::output_file::write_atomically`]); `reproducible` writes `wall_time_s` as `null`, the one
    /// field that depends on the machine, so that the same scenario and seed give a
    /// byte-identical file (`servocell run --reproducible`).
    pub fn write_as(&self, path: &Path, reproducible: bool) -> std::io::Result<()> {
        let mut value = serde_json::to_value(self).map_err(std::io::Error::other)?;
        if reproducible {
            value["wall_time_s"] = serde_json::Value::Null;
        }
        let text = serde_json::to_string_pretty(&value).map_err(std::io::Error::other)?;
        // Whole or absent: a temporary file renamed over `path`.
        crate::output_file::write_atomically(path, |w| {
            w.write_all(text.as_bytes())?;
            w.write_all(b"\n")
        })
    }

    /// The one line `servocell run` prints.
    pub fn one_line(&self) -> String {
        // A run that ended before its first control step has no image error to tell.
        let image = if self.steps == 0 {
            "no control step".to_owned()
        } else {
            format!(
                "final image rms {:.2e} px, max tracking {:.3} px",
                self.image_error_px.final_rms, self.image_error_px.max_tracking
            )
        };
        format!(
            "{}: {} after {:.2} s sim ({:.2} s wall) — |e_p| = {:.4} mm, rotation {:.5}°, {image}, plan {}",
            self.scenario,
            self.status.name(),
            self.sim_time_s,
            self.wall_time_s,
            self.final_error.translation_norm_mm,
            self.final_error.rotation_angle_deg,
            self.plan.variant,
        )
    }
}
