//! The planar structure-from-motion pipeline of §3.3 (DLT → Euclidean homography →
//! decomposition → positive depth → auxiliary-view disambiguation), from the pixels of
//! the same `n ≥ 4` coplanar points in the initial, goal and auxiliary views.

use nalgebra::{Matrix3, Vector2, Vector3};

use super::correspondences::check_pair;
use super::decomposition::{
    decompose_with_tol, is_pure_translation, prune_positive_depth, Decomposition, HomographyMotion,
    MotionKind, PURE_ROTATION_TOL, PURE_TRANSLATION_TOL_RAD,
};
use super::disambiguation::{
    disambiguate_with_auxiliary_margin, resolve_pure_rotation, Disambiguated, MIN_NORMAL_MARGIN_RAD,
};
use super::dlt::{pixel_homography, transfer_rms};
use super::error::TwoViewError;
use super::euclidean::euclidean_homography;
use crate::geometry::{homogeneous, Intrinsics};

/// Tolerances of [`reconstruct_planar_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarOptions {
    /// Pure-rotation threshold on `σ₁² − σ₃²` of each Euclidean homography (see
    /// [`PURE_ROTATION_TOL`]; ≈ 2 × the smallest `‖ts‖` treated as a translation).
    pub pure_rotation_tol: f64,
    /// Rotation angle (rad) below which the motion is reported as a pure translation.
    pub pure_translation_tol_rad: f64,
    /// Required normal-match margin (rad) of the auxiliary-view disambiguation (see
    /// [`MIN_NORMAL_MARGIN_RAD`]).
    pub min_normal_margin_rad: f64,
    /// Pure rotation between I_i and I_f with two candidate normals left by the
    /// auxiliary pair: `false` refuses ([`TwoViewError::AmbiguousNormal`]); `true` takes
    /// the candidate closer to the optical axis (the more fronto-parallel plane) and
    /// flags [`PlanarReconstruction::normal_ambiguous`]. The normal only sets the
    /// initial depth estimates; a pure rotation is planned (`H_d = R_dᵀ`, (4.74)) and
    /// servoed (the rotational columns of (4.21) do not depend on depth) without it.
    pub accept_ambiguous_pure_rotation_normal: bool,
}

impl Default for PlanarOptions {
    /// Tolerances for exact (noise-free) measurements: [`PURE_ROTATION_TOL`],
    /// [`PURE_TRANSLATION_TOL_RAD`], [`MIN_NORMAL_MARGIN_RAD`].
    fn default() -> Self {
        Self {
            pure_rotation_tol: PURE_ROTATION_TOL,
            pure_translation_tol_rad: PURE_TRANSLATION_TOL_RAD,
            min_normal_margin_rad: MIN_NORMAL_MARGIN_RAD,
            accept_ambiguous_pure_rotation_normal: false,
        }
    }
}

/// The result of [`reconstruct_planar`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarReconstruction {
    /// `H_i^f` (σ₂ = 1, sign of the corrected (3.51)).
    pub homography: Matrix3<f64>,
    /// `H_i^a`, the Euclidean homography to the auxiliary view.
    pub homography_auxiliary: Matrix3<f64>,
    /// The chosen `{R_i^f, ts_i^f, n_i}` (for a pure rotation `ts = 0` and `n_i` comes
    /// from the auxiliary pair).
    pub solution: Decomposition,
    /// The matched (I_i, I_a) solution (None when the goal pair alone was unique and the
    /// auxiliary pair was a pure rotation).
    pub auxiliary: Option<Decomposition>,
    /// General, pure rotation or pure translation.
    pub motion: MotionKind,
    /// Angle (rad) between `n_i` from (I_i, I_f) and from (I_i, I_a): a consistency
    /// measure (0 on exact data; 0 by construction for a pure rotation).
    pub normal_angle_error_rad: Option<f64>,
    /// How much worse (rad) the rejected candidate matched the auxiliary normals (None
    /// when the positive-depth test left a single candidate, or for a pure rotation).
    pub normal_margin_rad: Option<f64>,
    /// Physically valid (I_i, I_f) candidates after the positive-depth test (1 or 2;
    /// 0 for a pure rotation, which has no such candidates).
    pub candidates: usize,
    /// RMS transfer error (pixels) of the pixel homography `G_i^f` over the points.
    pub transfer_rms_px: f64,
    /// `Z_i^j / d_i = 1 / (n_iᵀ m̃_i^j)` for every point, in input order.
    pub scaled_depths_initial: Vec<f64>,
    /// True when `n_i` could not be determined (pure rotation, two candidates) and was
    /// chosen by [`PlanarOptions::accept_ambiguous_pure_rotation_normal`].
    pub normal_ambiguous: bool,
}

/// [`reconstruct_planar_with`] with [`PlanarOptions::default`] (exact-data tolerances).
pub fn reconstruct_planar(
    k: &Intrinsics,
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
    p_a: &[Vector2<f64>],
) -> Result<PlanarReconstruction, TwoViewError> {
    reconstruct_planar_with(k, p_i, p_f, p_a, &PlanarOptions::default())
}

/// §3.3 for a planar target: `G_i^f`, `G_i^a` by the normalized DLT (3.33)–(3.40);
/// `H = K⁻¹GK / σ₂` with the corrected sign test (3.51); the decompositions of Table 3.1;
/// the corrected positive-depth test (3.67) on the initial-view points; then the
/// (I_i, I_f) candidate whose `n_i` agrees with an (I_i, I_a) candidate (§3.3.3).
///
/// Pure rotation between I_i and I_f: `R_i^f` is the polar factor of `H_i^f`, `ts = 0`,
/// and `n_i` is taken from the (I_i, I_a) pair when the positive-depth test leaves it a
/// single normal; otherwise [`TwoViewError::AmbiguousNormal`] with both candidates.
pub fn reconstruct_planar_with(
    k: &Intrinsics,
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
    p_a: &[Vector2<f64>],
    options: &PlanarOptions,
) -> Result<PlanarReconstruction, TwoViewError> {
    k.check().map_err(TwoViewError::InvalidIntrinsics)?;
    check_pair("the planar structure from motion", 4, p_i, p_f, "goal")?;
    check_pair("the planar structure from motion", 4, p_i, p_a, "auxiliary")?;
    let m = |p: &[Vector2<f64>]| -> Vec<Vector3<f64>> {
        p.iter()
            .map(|x| homogeneous(k.pixel_to_normalized(*x)))
            .collect()
    };
    let (m_i, m_f, m_a) = (m(p_i), m(p_f), m(p_a));

    let g_f = pixel_homography(p_i, p_f)?;
    let h_f = euclidean_homography(&g_f, k, &m_i, &m_f)?;
    let g_a = pixel_homography(p_i, p_a).map_err(|e| rename_goal(e, "auxiliary"))?;
    let h_a = euclidean_homography(&g_a, k, &m_i, &m_a)?;
    let motion_f = decompose_with_tol(&h_f, options.pure_rotation_tol)?;
    let motion_a = decompose_with_tol(&h_a, options.pure_rotation_tol)?;
    let cands_a = prune_positive_depth(motion_a.solutions(), &m_i);
    let aux_is_rotation = matches!(motion_a, HomographyMotion::PureRotation { .. });

    let mut normal_ambiguous = false;
    let (chosen, motion): (Disambiguated, MotionKind) = match motion_f {
        HomographyMotion::PureRotation {
            rotation_goal_from_initial,
        } => {
            if aux_is_rotation {
                return Err(TwoViewError::AuxiliaryWithoutTranslation);
            }
            if cands_a.is_empty() {
                return Err(TwoViewError::NoPhysicalSolution { view: "auxiliary" });
            }
            let d = match resolve_pure_rotation(
                &rotation_goal_from_initial,
                &cands_a,
                options.min_normal_margin_rad,
            ) {
                Err(TwoViewError::AmbiguousNormal { candidates })
                    if options.accept_ambiguous_pure_rotation_normal =>
                {
                    normal_ambiguous = true;
                    let pick = if candidates[0].z >= candidates[1].z {
                        0
                    } else {
                        1
                    };
                    let aux = cands_a
                        .iter()
                        .copied()
                        .min_by(|a, b| {
                            let da = a.normal_initial.angle(&candidates[pick]);
                            let db = b.normal_initial.angle(&candidates[pick]);
                            da.total_cmp(&db)
                        })
                        .expect("two candidates");
                    Disambiguated {
                        solution: Decomposition {
                            rotation_goal_from_initial,
                            ts_goal_from_initial: Vector3::zeros(),
                            normal_initial: candidates[pick],
                        },
                        auxiliary: Some(aux),
                        normal_angle_rad: None,
                        margin_rad: None,
                        candidates: 0,
                    }
                }
                other => other?,
            };
            (d, MotionKind::PureRotation)
        }
        HomographyMotion::General(sols) => {
            let cands_f = prune_positive_depth(&sols, &m_i);
            if cands_f.is_empty() {
                return Err(TwoViewError::NoPhysicalSolution { view: "initial" });
            }
            let d = if aux_is_rotation {
                if cands_f.len() != 1 {
                    return Err(TwoViewError::AuxiliaryWithoutTranslation);
                }
                Disambiguated {
                    solution: cands_f[0],
                    auxiliary: None,
                    normal_angle_rad: None,
                    margin_rad: None,
                    candidates: 1,
                }
            } else {
                if cands_a.is_empty() {
                    return Err(TwoViewError::NoPhysicalSolution { view: "auxiliary" });
                }
                disambiguate_with_auxiliary_margin(
                    &cands_f,
                    &cands_a,
                    options.min_normal_margin_rad,
                )?
            };
            let kind = if is_pure_translation(&d.solution, options.pure_translation_tol_rad) {
                MotionKind::PureTranslation
            } else {
                MotionKind::General
            };
            (d, kind)
        }
    };
    Ok(PlanarReconstruction {
        homography: h_f,
        homography_auxiliary: h_a,
        solution: chosen.solution,
        auxiliary: chosen.auxiliary,
        motion,
        normal_angle_error_rad: chosen.normal_angle_rad,
        normal_margin_rad: chosen.margin_rad,
        candidates: chosen.candidates,
        transfer_rms_px: transfer_rms(&g_f, p_i, p_f),
        scaled_depths_initial: chosen.solution.scaled_depths_initial(&m_i),
        normal_ambiguous,
    })
}

/// The DLT names its second view "goal"; for the auxiliary pair, say "auxiliary".
fn rename_goal(e: TwoViewError, view: &'static str) -> TwoViewError {
    match e {
        TwoViewError::NonFinite {
            view: "goal",
            index,
        } => TwoViewError::NonFinite { view, index },
        TwoViewError::DuplicatePoints {
            view: "goal",
            first,
            second,
        } => TwoViewError::DuplicatePoints {
            view,
            first,
            second,
        },
        TwoViewError::Collinear {
            view: "goal",
            indices,
        } => TwoViewError::Collinear { view, indices },
        TwoViewError::LengthMismatch {
            view: "goal",
            expected,
            got,
        } => TwoViewError::LengthMismatch {
            view,
            expected,
            got,
        },
        other => other,
    }
}

#[cfg(test)]
mod tests;
