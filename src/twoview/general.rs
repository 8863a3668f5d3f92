//! The pixel homography of a *virtual* plane for non-planar targets (thesis §3.3.1.1,
//! (3.18)–(3.32), after \[MCB00\]), and the two-plane structure from motion that
//! resolves the decomposition ambiguity (§3.3.3, first bullet).
//!
//! Three reference points define the virtual plane π. In the projective bases of their
//! images (3.23)–(3.25) the homography of π is diagonal (3.27), and the epipolar lines
//! `l^j = p̃_f^j ∧ G̃ p̃_i^j` of the other points must be concurrent (3.20): each triple
//! `(j, k, l)` gives one cubic equation (3.28), linear in the 7 monomials `x` of (3.30).
//!
//! Conditioning: the pixels are first normalized with Hartley's similarity in each image
//! (the method is projectively invariant, so this does not change the solution on exact
//! data), and every transformed point `p̃ = M p` is scaled to unit norm before forming
//! its line (a homogeneous rescaling, which only reweights the rows of (3.31)).

use nalgebra::{DMatrix, Matrix3, SMatrix, Vector2, Vector3, SVD};

use super::correspondences::{check_pair, flatness, COLLINEAR_TOL};
use super::decomposition::{
    decompose, is_pure_translation, prune_positive_depth, Decomposition, HomographyMotion,
    MotionKind, PURE_TRANSLATION_TOL_RAD,
};
use super::dlt::{denormalize, pixel_homography, transfer_rms, SVD_MAX_ITER};
use super::error::TwoViewError;
use super::euclidean::euclidean_homography;
use super::normalization::hartley_transform;
use crate::geometry::{homogeneous, rotation_angle, Intrinsics};

/// The virtual-plane method needs 3 reference points and at least 5 more (§3.3.1.1).
pub const GENERAL_MIN_POINTS: usize = 8;

/// At most this many triples of epipolar lines are stacked into (3.31); beyond it an
/// evenly strided, deterministic subset of all triples is used.
pub const MAX_TRIPLES: usize = 20_000;

/// Rank test of (3.31): the 6th singular value of `C` must exceed this fraction of the
/// largest.
pub const CUBIC_RANK_TOL: f64 = 1e-9;

/// The 7th singular value of `C` must be below this fraction of the 6th.
pub const CUBIC_NULL_SEPARATION: f64 = 0.5;

/// Default required margin (rad) between the best and the runner-up rotation match of
/// the two virtual planes in [`reconstruct_general`].
pub const MIN_ROTATION_MARGIN_RAD: f64 = 0.01;

/// The cubic monomials `g_a g_b g_c` (`u = 0, v = 1, w = 2`, sorted indices): first the
/// three cubes (whose coefficients vanish identically), then the seven of (3.30) in the
/// thesis' order `[gu²gv, gv²gu, gu²gw, gv²gw, gw²gu, gw²gv, gu gv gw]`.
const MONOMIALS: [[usize; 3]; 10] = [
    [0, 0, 0],
    [1, 1, 1],
    [2, 2, 2],
    [0, 0, 1],
    [0, 1, 1],
    [0, 0, 2],
    [1, 1, 2],
    [0, 2, 2],
    [1, 2, 2],
    [0, 1, 2],
];

fn monomial_index(mut s: [usize; 3]) -> usize {
    s.sort_unstable();
    MONOMIALS
        .iter()
        .position(|m| *m == s)
        .expect("every sorted triple is listed")
}

/// The epipolar line (3.19) in the transformed bases as a linear map of
/// `g = (g̃_u, g̃_v, g̃_w)`: `l = p̃_f ∧ diag(g) p̃_i = L g`, with column `s` of `L`
/// equal to `p̃_i[s] (p̃_f ∧ e_s)`.
pub(crate) fn line_matrix(p_f: &Vector3<f64>, p_i: &Vector3<f64>) -> Matrix3<f64> {
    let cols: [Vector3<f64>; 3] =
        std::array::from_fn(|s| p_f.cross(&Vector3::ith(s, 1.0)) * p_i[s]);
    Matrix3::from_columns(&cols)
}

/// The coefficients, in the order of `MONOMIALS`, of the cubic
/// `det[L_j g, L_k g, L_l g]` of (3.28). The determinant is trilinear in its columns, so
/// the coefficient of `g_a g_b g_c` collects `det[L_j e_a', L_k e_b', L_l e_c']` over
/// the orderings `(a', b', c')` of `(a, b, c)`. The three cube coefficients vanish:
/// every column `L e_s` is orthogonal to `e_s`, so the three columns of the cube term
/// lie in one plane.
pub(crate) fn cubic_coefficients(
    lj: &Matrix3<f64>,
    lk: &Matrix3<f64>,
    ll: &Matrix3<f64>,
) -> [f64; 10] {
    let mut c = [0.0; 10];
    for a in 0..3 {
        for b in 0..3 {
            for d in 0..3 {
                let m = Matrix3::from_columns(&[
                    lj.column(a).into_owned(),
                    lk.column(b).into_owned(),
                    ll.column(d).into_owned(),
                ]);
                c[monomial_index([a, b, d])] += m.determinant();
            }
        }
    }
    c
}

/// The row `C^{jkl}` of (3.29): the last seven coefficients of [`cubic_coefficients`].
pub(crate) fn measurement_row(lj: &Matrix3<f64>, lk: &Matrix3<f64>, ll: &Matrix3<f64>) -> [f64; 7] {
    let c = cubic_coefficients(lj, lk, ll);
    std::array::from_fn(|k| c[3 + k])
}

/// The 8 × 3 matrix of (3.32) (as printed; every row vanishes on `x(g)`, checked in the
/// tests), with `x̄` the null vector of (3.31) in the order of (3.30).
pub(crate) fn g_system(x: &[f64; 7]) -> SMatrix<f64, 8, 3> {
    let [x1, x2, x3, x4, x5, x6, x7] = *x;
    SMatrix::<f64, 8, 3>::from_row_slice(&[
        -x2, x1, 0.0, //
        x5, 0.0, -x3, //
        -x7, x3, 0.0, //
        x7, 0.0, -x1, //
        -x4, x7, 0.0, //
        x4, 0.0, -x2, //
        -x6, 0.0, x7, //
        0.0, -x6, x4,
    ])
}

/// Twice the area of a triangle.
fn area2(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>) -> f64 {
    let (ab, ac) = (b - a, c - a);
    (ab.x * ac.y - ab.y * ac.x).abs()
}

/// §3.3.1.1: the reference triple maximizing the product of its two image triangle
/// areas, among the points for which `allowed` holds. None with fewer than 3 points.
pub fn best_reference_triple_where(
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
    allowed: impl Fn(usize) -> bool,
) -> Option<[usize; 3]> {
    let idx: Vec<usize> = (0..p_i.len().min(p_f.len()))
        .filter(|&j| allowed(j))
        .collect();
    let mut best: Option<(f64, [usize; 3])> = None;
    for (x, &a) in idx.iter().enumerate() {
        for (y, &b) in idx.iter().enumerate().skip(x + 1) {
            for &c in idx.iter().skip(y + 1) {
                let score = area2(p_i[a], p_i[b], p_i[c]) * area2(p_f[a], p_f[b], p_f[c]);
                if best.is_none_or(|(s, _)| score > s) {
                    best = Some((score, [a, b, c]));
                }
            }
        }
    }
    best.map(|(_, t)| t)
}

/// [`best_reference_triple_where`] over all points.
pub fn best_reference_triple(p_i: &[Vector2<f64>], p_f: &[Vector2<f64>]) -> Option<[usize; 3]> {
    best_reference_triple_where(p_i, p_f, |_| true)
}

fn check_reference(
    reference: [usize; 3],
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
) -> Result<(), TwoViewError> {
    let [a, b, c] = reference;
    let bad = |reason: &str| {
        Err(TwoViewError::InvalidReference {
            indices: reference,
            reason: reason.into(),
        })
    };
    if reference.iter().any(|&j| j >= p_i.len()) {
        return bad("index out of range");
    }
    if a == b || a == c || b == c {
        return bad("indices must be distinct");
    }
    if flatness(p_i[a], p_i[b], p_i[c]) < COLLINEAR_TOL {
        return bad("collinear in the initial view");
    }
    if flatness(p_f[a], p_f[b], p_f[c]) < COLLINEAR_TOL {
        return bad("collinear in the goal view");
    }
    Ok(())
}

/// The triples `(j, k, l)`, `j < k < l < m`, all of them or an evenly strided subset of
/// at most [`MAX_TRIPLES`].
fn triples(m: usize) -> Vec<[usize; 3]> {
    let total = m * m.saturating_sub(1) * m.saturating_sub(2) / 6;
    let stride = total.div_ceil(MAX_TRIPLES).max(1);
    let mut out = Vec::with_capacity(total.min(MAX_TRIPLES));
    let mut count = 0usize;
    for j in 0..m {
        for k in j + 1..m {
            for l in k + 1..m {
                if count % stride == 0 {
                    out.push([j, k, l]);
                }
                count += 1;
            }
        }
    }
    out
}

/// §3.3.1.1, (3.18)–(3.32): the pixel homography `G_i^f` (‖G‖_F = 1, det G > 0) of the
/// virtual plane through the three points `reference`, from `n ≥ 8` correspondences of
/// a non-planar target.
///
/// - (3.23)–(3.24): `M = [p¹ p² p³]⁻¹` in each image, `p̃ = M p`;
/// - (3.28)–(3.30): one row `C^{jkl}` per triple of non-reference points
///   (the 7 coefficients of the expanded cubic);
/// - (3.31): `x` = the right singular vector of the smallest singular value of the
///   stacked `C` (the thesis' SVD of `C`; the equivalent eigen-decomposition of `CᵀC`
///   would square the condition number);
/// - (3.32): `g` = the null vector of the 8 × 3 system, `G̃ = diag(g)` (3.27);
/// - inverse of (3.26): `G = M_f⁻¹ G̃ M_i`.
///
/// Errors: fewer than 8 points, invalid input (as for the DLT), an invalid reference
/// triple, [`TwoViewError::NoParallax`] when one homography maps all points (pure
/// rotation or planar target), [`TwoViewError::Degenerate`] when (3.31) or (3.32) has
/// no well separated null vector.
pub fn virtual_plane_homography(
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
    reference: [usize; 3],
) -> Result<Matrix3<f64>, TwoViewError> {
    check_pair(
        "the virtual-plane homography",
        GENERAL_MIN_POINTS,
        p_i,
        p_f,
        "goal",
    )?;
    check_reference(reference, p_i, p_f)?;
    let t_i = hartley_transform(p_i);
    let t_f = hartley_transform(p_f);
    let q = |t: &Matrix3<f64>, p: &Vector2<f64>| -> Vector3<f64> { t * homogeneous(*p) };
    let basis = |t: &Matrix3<f64>, p: &[Vector2<f64>]| -> Matrix3<f64> {
        Matrix3::from_columns(&reference.map(|j| q(t, &p[j])))
    };
    let (b_i, b_f) = (basis(&t_i, p_i), basis(&t_f, p_f));
    let not_invertible = || TwoViewError::InvalidReference {
        indices: reference,
        reason: "singular basis (3.23)".into(),
    };
    let m_i = b_i.try_inverse().ok_or_else(not_invertible)?; // (3.23)
    let m_f = b_f.try_inverse().ok_or_else(not_invertible)?;
    let lines: Vec<Matrix3<f64>> = (0..p_i.len())
        .filter(|j| !reference.contains(j))
        .map(|j| {
            let pf = (m_f * q(&t_f, &p_f[j])).normalize(); // (3.24)
            let pi = (m_i * q(&t_i, &p_i[j])).normalize();
            line_matrix(&pf, &pi)
        })
        .collect();
    let tri = triples(lines.len());
    let mut c = DMatrix::<f64>::zeros(tri.len(), 7);
    for (r, [j, k, l]) in tri.iter().enumerate() {
        let row = measurement_row(&lines[*j], &lines[*k], &lines[*l]);
        for (col, v) in row.iter().enumerate() {
            c[(r, col)] = *v;
        }
    }
    let svd = SVD::try_new(c, false, true, f64::EPSILON, SVD_MAX_ITER).ok_or(
        TwoViewError::NotConverged {
            routine: "SVD of (3.31)",
        },
    )?;
    let s = &svd.singular_values;
    if s[0].is_nan()
        || s[0] <= 0.0
        || s[5] <= CUBIC_RANK_TOL * s[0]
        || s[6] > CUBIC_NULL_SEPARATION * s[5]
    {
        return Err(no_parallax_or_degenerate(
            p_i,
            p_f,
            s[5] / s[0],
            s[6] / s[5],
        ));
    }
    let v_t = svd.v_t.as_ref().expect("V requested");
    let x: [f64; 7] = std::array::from_fn(|k| v_t[(6, k)]);
    let b = g_system(&x);
    let svd_b = SVD::try_new(b, false, true, f64::EPSILON, SVD_MAX_ITER).ok_or(
        TwoViewError::NotConverged {
            routine: "SVD of (3.32)",
        },
    )?;
    let sb = &svd_b.singular_values;
    if sb[1] <= CUBIC_RANK_TOL * sb[0] {
        return Err(TwoViewError::Degenerate {
            reason: format!(
                "the system (3.32) has rank below 2 (σ2/σ1 = {:.2e})",
                sb[1] / sb[0]
            ),
        });
    }
    let g = svd_b.v_t.as_ref().expect("V requested").row(2).transpose();
    let g_tilde = Matrix3::from_diagonal(&g); // (3.27)
    let g_n = b_f * g_tilde * m_i; // inverse of (3.26), M_f⁻¹ = b_f
    denormalize(&g_n, &t_i, &t_f)
}

/// The reason (3.31) failed: one homography fits every point (no parallax) or not.
fn no_parallax_or_degenerate(
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
    r6: f64,
    r7: f64,
) -> TwoViewError {
    if let Ok(g) = pixel_homography(p_i, p_f) {
        let scale = p_f.iter().map(|p| p.norm()).fold(0.0, f64::max).max(1.0);
        if transfer_rms(&g, p_i, p_f) <= 1e-9 * scale {
            return TwoViewError::NoParallax;
        }
    }
    TwoViewError::Degenerate {
        reason: format!(
            "the cubic system (3.31) has no well separated null vector (σ6/σ1 = {r6:.2e}, σ7/σ6 = {r7:.2}): too few points off the virtual plane or points in a critical configuration"
        ),
    }
}

/// The result of [`reconstruct_general`].
#[derive(Debug, Clone, PartialEq)]
pub struct GeneralReconstruction {
    /// The chosen solution, with `n_i`, `ts_i^f` relative to the first virtual plane.
    pub solution: Decomposition,
    /// The matching solution of the second virtual plane (same rotation up to noise).
    pub solution_second_plane: Decomposition,
    /// The reference triples of the two virtual planes.
    pub reference: [[usize; 3]; 2],
    /// The Euclidean homographies `H_i^f` of the two virtual planes.
    pub homographies: [nalgebra::Matrix3<f64>; 2],
    /// General or pure translation (rotation angle below [`PURE_TRANSLATION_TOL_RAD`]).
    pub motion: MotionKind,
    /// Angle (rad) between the rotations of the matched solutions of the two planes.
    pub rotation_disagreement_rad: f64,
    /// The same for the runner-up candidate of the first plane (None if it had only one).
    pub runner_up_disagreement_rad: Option<f64>,
}

/// §3.3.3, first bullet: structure from motion for a non-planar target, `n ≥ 8` pixel
/// correspondences, with [`MIN_ROTATION_MARGIN_RAD`].
///
/// Runs the virtual-plane method twice — on the reference triple of largest area product
/// and on the best triple disjoint from it — then (3.42)–(3.51) (the sign test on each
/// plane's three reference points, the only points known to lie on it), the
/// decomposition, the corrected positive-depth test (3.67) on the reference points, and
/// keeps the solution of the first plane whose `R_i^f` agrees best with one of the
/// second plane's. Errors as [`virtual_plane_homography`], plus
/// [`TwoViewError::Ambiguous`] when the runner-up rotation agrees within the margin.
pub fn reconstruct_general(
    k: &Intrinsics,
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
) -> Result<GeneralReconstruction, TwoViewError> {
    k.check().map_err(TwoViewError::InvalidIntrinsics)?;
    check_pair(
        "the general structure from motion",
        GENERAL_MIN_POINTS,
        p_i,
        p_f,
        "goal",
    )?;
    let first = best_reference_triple(p_i, p_f).expect("n ≥ 8");
    let second = best_reference_triple_where(p_i, p_f, |j| !first.contains(&j)).expect("n ≥ 8");
    let m = |p: &[Vector2<f64>]| -> Vec<Vector3<f64>> {
        p.iter()
            .map(|x| homogeneous(k.pixel_to_normalized(*x)))
            .collect()
    };
    let (m_i, m_f) = (m(p_i), m(p_f));
    let run = |reference: [usize; 3]| -> Result<(Matrix3<f64>, Vec<Decomposition>), TwoViewError> {
        let g = virtual_plane_homography(p_i, p_f, reference)?;
        let ri: Vec<_> = reference.iter().map(|&j| m_i[j]).collect();
        let rf: Vec<_> = reference.iter().map(|&j| m_f[j]).collect();
        let h = euclidean_homography(&g, k, &ri, &rf)?;
        match decompose(&h)? {
            HomographyMotion::PureRotation { .. } => Err(TwoViewError::NoParallax),
            HomographyMotion::General(s) => {
                let kept = prune_positive_depth(&s, &ri);
                if kept.is_empty() {
                    Err(TwoViewError::NoPhysicalSolution { view: "initial" })
                } else {
                    Ok((h, kept))
                }
            }
        }
    };
    let (h1, c1) = run(first)?;
    let (h2, c2) = run(second)?;
    let rot_dist = |a: &Decomposition, b: &Decomposition| {
        rotation_angle(&(a.rotation_goal_from_initial * b.rotation_initial_from_goal()))
    };
    let mut matches: Vec<(f64, usize, usize)> = c1
        .iter()
        .enumerate()
        .map(|(x, a)| {
            let (d, y) = c2
                .iter()
                .enumerate()
                .map(|(y, b)| (rot_dist(a, b), y))
                .min_by(|p, q| p.0.total_cmp(&q.0))
                .expect("non-empty");
            (d, x, y)
        })
        .collect();
    matches.sort_by(|p, q| p.0.total_cmp(&q.0));
    let (best, x, y) = matches[0];
    let runner_up = matches.get(1).map(|m| m.0);
    if let Some(&(ru, r, _)) = matches.get(1) {
        let coincide = rot_dist(&c1[x], &c1[r]) < MIN_ROTATION_MARGIN_RAD;
        if ru - best < MIN_ROTATION_MARGIN_RAD && !coincide {
            return Err(TwoViewError::Ambiguous {
                best_rad: best,
                runner_up_rad: ru,
                min_margin_rad: MIN_ROTATION_MARGIN_RAD,
            });
        }
    }
    let solution = c1[x];
    Ok(GeneralReconstruction {
        solution,
        solution_second_plane: c2[y],
        reference: [first, second],
        homographies: [h1, h2],
        motion: if is_pure_translation(&solution, PURE_TRANSLATION_TOL_RAD) {
            MotionKind::PureTranslation
        } else {
            MotionKind::General
        },
        rotation_disagreement_rad: best,
        runner_up_disagreement_rad: runner_up,
    })
}

#[cfg(test)]
mod tests;
