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
    virtual_plane(p_i, p_f, reference).map(|v| v.homography)
}

/// How well the cubic system (3.31) of a reference triple determines its null vector
/// `x`: the larger [`Self::rank_margin`] and the smaller [`Self::null_separation`],
/// the less a pixel of noise moves `x` (its perturbation is about
/// `‖noise‖ / σ6`: σ6 is the smallest singular value of the rank-6 part).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TripleConditioning {
    /// The reference triple (indices of the points defining the virtual plane).
    pub triple: [usize; 3],
    /// `σ6 / σ1` of `C` in (3.31) (0: the system has rank below 6).
    pub rank_margin: f64,
    /// `σ7 / σ6` of `C` (0 on exact data; the noise's share of the null vector).
    pub null_separation: f64,
    /// The product of the triple's two image triangle areas (px⁴), the thesis' choice.
    pub area_product_px4: f64,
}

/// The homography of a virtual plane with the conditioning of its system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualPlane {
    /// `G_i^f` (‖G‖_F = 1, det G > 0).
    pub homography: Matrix3<f64>,
    pub conditioning: TripleConditioning,
}

/// [`virtual_plane_homography`] with the conditioning of (3.31).
pub fn virtual_plane(
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
    reference: [usize; 3],
) -> Result<VirtualPlane, TwoViewError> {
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
    let [a, b, c] = reference;
    Ok(VirtualPlane {
        homography: denormalize(&g_n, &t_i, &t_f)?,
        conditioning: TripleConditioning {
            triple: reference,
            rank_margin: s[5] / s[0],
            null_separation: s[6] / s[5],
            area_product_px4: area2(p_i[a], p_i[b], p_i[c]) * area2(p_f[a], p_f[b], p_f[c]) / 4.0,
        },
    })
}

/// At most this many reference triples, the largest by area product, are tried for
/// each virtual plane in [`reconstruct_general`].
pub const TRIPLE_CANDIDATES: usize = 12;

/// The triples `(a, b, c)` of the points `allowed`, non-collinear in both views, in
/// decreasing order of their area product (the thesis' criterion), at most `limit`.
fn candidate_triples(
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
    allowed: impl Fn(usize) -> bool,
    limit: usize,
) -> Vec<[usize; 3]> {
    let idx: Vec<usize> = (0..p_i.len().min(p_f.len()))
        .filter(|&j| allowed(j))
        .collect();
    let mut all: Vec<(f64, [usize; 3])> = Vec::new();
    for (x, &a) in idx.iter().enumerate() {
        for (y, &b) in idx.iter().enumerate().skip(x + 1) {
            for &c in idx.iter().skip(y + 1) {
                if flatness(p_i[a], p_i[b], p_i[c]) < COLLINEAR_TOL
                    || flatness(p_f[a], p_f[b], p_f[c]) < COLLINEAR_TOL
                {
                    continue;
                }
                let score = area2(p_i[a], p_i[b], p_i[c]) * area2(p_f[a], p_f[b], p_f[c]);
                all.push((score, [a, b, c]));
            }
        }
    }
    all.sort_by(|p, q| q.0.total_cmp(&p.0).then(p.1.cmp(&q.1)));
    all.truncate(limit);
    all.into_iter().map(|(_, t)| t).collect()
}

/// §3.3.1.1, "selecting different feature points combinations": among the
/// [`TRIPLE_CANDIDATES`] triples of largest area product (of the points `allowed`),
/// the virtual plane whose system (3.31) is best conditioned (largest `σ6 / σ1`; ties
/// to the larger area product). The error of the first candidate when none works.
pub fn best_conditioned_plane(
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
    allowed: impl Fn(usize) -> bool,
) -> Result<VirtualPlane, TwoViewError> {
    let candidates = candidate_triples(p_i, p_f, allowed, TRIPLE_CANDIDATES);
    let mut best: Option<VirtualPlane> = None;
    let mut first_error = None;
    for t in candidates {
        match virtual_plane(p_i, p_f, t) {
            Ok(v) => {
                if best.is_none_or(|b| v.conditioning.rank_margin > b.conditioning.rank_margin) {
                    best = Some(v);
                }
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    best.ok_or_else(|| {
        first_error.unwrap_or(TwoViewError::Degenerate {
            reason: "no three points are non-collinear in both views".into(),
        })
    })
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
    /// The conditioning of the two planes' systems (3.31) (the triples chosen by it).
    pub conditioning: [TripleConditioning; 2],
    /// `ζ_j = Z_i^j / d_i` of every point, `d_i` the distance of the initial camera from
    /// the first virtual plane ([`triangulate_scaled_depths`]).
    pub scaled_depths_initial: Vec<f64>,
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
/// Runs the virtual-plane method on two planes — the first the best conditioned of the
/// triples of largest area product ([`best_conditioned_plane`]), the second the triple
/// disjoint from it that best separates the first plane's candidates — each with
/// (3.42)–(3.51) (the sign test on the plane's three reference points, the only points
/// known to lie on it), the decomposition, the corrected positive-depth test (3.67) on
/// the reference points and then on every triangulated point in both views; it keeps
/// the solution of the first plane whose `R_i^f` agrees best with one of the second
/// plane's (§3.3.3) and triangulates every point's scaled depth with it. Errors as
/// [`virtual_plane_homography`], plus [`TwoViewError::Ambiguous`] when the runner-up
/// rotation agrees within the margin, and [`TwoViewError::Degenerate`] when a point
/// triangulates behind the initial camera.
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
    let m = |p: &[Vector2<f64>]| -> Vec<Vector3<f64>> {
        p.iter()
            .map(|x| homogeneous(k.pixel_to_normalized(*x)))
            .collect()
    };
    let (m_i, m_f) = (m(p_i), m(p_f));
    let run = |plane: &VirtualPlane| -> Result<(Matrix3<f64>, Vec<Decomposition>), TwoViewError> {
        let reference = plane.conditioning.triple;
        let g = plane.homography;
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
                    Ok((h, in_front_of_both(kept, &m_i, &m_f)))
                }
            }
        }
    };
    let plane1 = best_conditioned_plane(p_i, p_f, |_| true)?;
    let first = plane1.conditioning.triple;
    let (h1, c1) = run(&plane1)?;
    // The second plane: among the candidate triples disjoint from the first, the one
    // that separates the first plane's candidates best (largest margin between the
    // matched rotation and the runner-up; ties to the better conditioned).
    let mut second: Option<(f64, VirtualPlane, Matrix3<f64>, Vec<Decomposition>)> = None;
    let mut second_error = None;
    for t in candidate_triples(p_i, p_f, |j| !first.contains(&j), TRIPLE_CANDIDATES) {
        let attempt = virtual_plane(p_i, p_f, t).and_then(|v| run(&v).map(|(h, c)| (v, h, c)));
        match attempt {
            Ok((plane, h, c2)) => {
                let matches = rotation_matches(&c1, &c2);
                let margin = matches
                    .get(1)
                    .map(|r| r.0 - matches[0].0)
                    .unwrap_or(f64::INFINITY);
                let better = second.as_ref().is_none_or(|(m, p, _, _)| {
                    margin > *m
                        || (margin == *m
                            && plane.conditioning.rank_margin > p.conditioning.rank_margin)
                });
                if better {
                    second = Some((margin, plane, h, c2));
                }
            }
            Err(e) => {
                second_error.get_or_insert(e);
            }
        }
    }
    let Some((_, plane2, h2, c2)) = second else {
        return Err(second_error.unwrap_or(TwoViewError::Degenerate {
            reason: "no second virtual plane: fewer than three points off the first triple are non-collinear in both views".into(),
        }));
    };
    let second = plane2.conditioning.triple;
    let rot_dist = |a: &Decomposition, b: &Decomposition| {
        rotation_angle(&(a.rotation_goal_from_initial * b.rotation_initial_from_goal()))
    };
    let matches = rotation_matches(&c1, &c2);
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
    let scaled_depths_initial = triangulate_scaled_depths(&solution, &m_i, &m_f);
    if let Some((j, z)) = scaled_depths_initial
        .iter()
        .enumerate()
        .find(|(_, z)| !(z.is_finite() && **z > 0.0))
    {
        return Err(TwoViewError::Degenerate {
            reason: format!(
                "point {j} triangulates at scaled depth {z:.3e} (behind the initial camera or on the baseline)"
            ),
        });
    }
    Ok(GeneralReconstruction {
        solution,
        solution_second_plane: c2[y],
        reference: [first, second],
        conditioning: [plane1.conditioning, plane2.conditioning],
        scaled_depths_initial,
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

/// For each candidate of the first plane `(angle, index, matched index)` of the
/// closest rotation among `c2`'s, sorted by angle.
fn rotation_matches(c1: &[Decomposition], c2: &[Decomposition]) -> Vec<(f64, usize, usize)> {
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
    matches
}

/// The positive-depth test of (3.51) on every point, not only the plane's three: the
/// candidates whose triangulated points ([`triangulate_scaled_depths`]) are all in
/// front of both cameras; when none is, those with the most points in front (the
/// caller's final depth check then reports the point).
fn in_front_of_both(
    candidates: Vec<Decomposition>,
    m_i: &[Vector3<f64>],
    m_f: &[Vector3<f64>],
) -> Vec<Decomposition> {
    let in_front = |d: &Decomposition| -> usize {
        triangulate_scaled_depths(d, m_i, m_f)
            .iter()
            .zip(m_i)
            .filter(|(z, m)| {
                let goal_depth =
                    (d.rotation_goal_from_initial * *m * **z + d.ts_goal_from_initial).z;
                **z > 0.0 && goal_depth > 0.0
            })
            .count()
    };
    let counts: Vec<usize> = candidates.iter().map(in_front).collect();
    let most = counts.iter().copied().max().unwrap_or(0);
    candidates
        .into_iter()
        .zip(counts)
        .filter(|(_, c)| *c == most)
        .map(|(d, _)| d)
        .collect()
}

/// The scaled depths `ζ_j = Z_i^j / d_i` of points seen at the normalized homogeneous
/// `m̃_i`, `m̃_f` by the scaled motion of `solution`: the rigid motion (3.16) of the
/// point `ζ m̃_i` gives `m̃_f ∝ ζ R_i^f m̃_i + ts_i^f`, so with `a = m̃_f ∧ R_i^f m̃_i`,
/// `b = m̃_f ∧ ts_i^f`: `ζ a = −b`, solved in least squares, `ζ = −aᵀb / aᵀa` (NaN
/// for a point on the baseline, `a = 0`).
pub fn triangulate_scaled_depths(
    solution: &Decomposition,
    m_i: &[Vector3<f64>],
    m_f: &[Vector3<f64>],
) -> Vec<f64> {
    let r = solution.rotation_goal_from_initial;
    let ts = solution.ts_goal_from_initial;
    m_i.iter()
        .zip(m_f)
        .map(|(mi, mf)| {
            let a = mf.cross(&(r * mi));
            let b = mf.cross(&ts);
            -a.dot(&b) / a.dot(&a)
        })
        .collect()
}

#[cfg(test)]
mod tests;
