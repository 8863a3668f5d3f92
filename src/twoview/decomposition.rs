//! Decomposition of the Euclidean homography `H_i^f = R_i^f + ts_i^f n_iᵀ` into motion
//! and structure (thesis §3.3.3, (3.52)–(3.67), Table 3.1), with the errata of
//! `THESIS-ERRATA.md` applied: (3.56) normalized, (3.58) with `√(σ₁²−1)`, the
//! pure-rotation case, and the per-point positive-depth test replacing (3.67).

use nalgebra::{
    Isometry3, Matrix3, Rotation3, SymmetricEigen, Translation3, UnitQuaternion, Vector3, SVD,
};

use super::dlt::SVD_MAX_ITER;
use super::error::TwoViewError;
use crate::geometry::rotation_angle;

/// Pure-rotation test of [`decompose`]: `σ₁² − σ₃² <` this (after scaling to σ₂ = 1).
/// For `H = R + t nᵀ` with small `u = Rᵀt`, `σ₁² − σ₃² ≈ 2‖u‖`, so this treats
/// `‖ts‖ ≲ 5e-11` as no translation. That suits exact (noise-free) data: on true
/// rotations the pixel DLT of 4–9 points leaves `σ₁² − σ₃² ≤ 4e-12` (measured over
/// 2000 random rotations up to 0.4 rad with K of (6.1)). With noisy pixels, pass a
/// tolerance of about twice the expected error of `ts` to [`decompose_with_tol`].
pub const PURE_ROTATION_TOL: f64 = 1e-10;

/// Two solutions closer than this (sum of the Frobenius distances of `R`, `ts`, `n`)
/// are the same solution. They coincide when the translation is along the normal; that
/// is a branch point where a perturbation ε of `H` (rounding included) splits them by
/// O(√ε), so coinciding solutions come out up to ~1e-8 apart in f64.
pub const SAME_SOLUTION_TOL: f64 = 1e-6;

/// Default rotation angle (rad) below which a motion counts as a pure translation.
/// On exact data the recovered rotation is exact to ~1e-10 rad, so 1e-6 rad only
/// catches true pure translations. With pixel noise the rotation error is far larger
/// (median 2.5° for 8–10 points at 0.5 px in the random study of `planar::tests`), so
/// callers classifying noisy motions must pass a tolerance of that order instead.
pub const PURE_TRANSLATION_TOL_RAD: f64 = 1e-6;

/// Iteration cap of the symmetric eigen-solver.
const EIGEN_MAX_ITER: usize = 10_000;

/// One solution `{R_i^f, ts_i^f, n_i}` of (3.53).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decomposition {
    /// `R_i^f`, the rotation `goal_from_initial` (columns: axes of C_i in C_f).
    pub rotation_goal_from_initial: Matrix3<f64>,
    /// `ts_i^f = t_i^f / d_i`: origin of C_i in C_f over the distance `d_i` of C_i to
    /// the plane.
    pub ts_goal_from_initial: Vector3<f64>,
    /// `n_i`: unit plane normal in C_i pointing away from the camera, so that
    /// `n_iᵀ P = d_i > 0` for the plane points `P` in C_i.
    pub normal_initial: Vector3<f64>,
}

impl Decomposition {
    /// `R_f^i = R_i^fᵀ` (3.11).
    pub fn rotation_initial_from_goal(&self) -> Matrix3<f64> {
        self.rotation_goal_from_initial.transpose()
    }

    /// `ts_f^i = −R_f^i ts_i^f` (3.11): origin of C_f in C_i over `d_i`.
    pub fn ts_initial_from_goal(&self) -> Vector3<f64> {
        -self.rotation_initial_from_goal() * self.ts_goal_from_initial
    }

    /// `n_f = R_i^f n_i`, the plane normal in C_f.
    pub fn normal_goal(&self) -> Vector3<f64> {
        self.rotation_goal_from_initial * self.normal_initial
    }

    /// (3.14)/(3.52): `H_i^f = R_i^f + ts_i^f n_iᵀ`.
    pub fn homography(&self) -> Matrix3<f64> {
        self.rotation_goal_from_initial
            + self.ts_goal_from_initial * self.normal_initial.transpose()
    }

    /// Angle in `[0, π]` of `R_i^f`.
    pub fn rotation_angle(&self) -> f64 {
        rotation_angle(&self.rotation_goal_from_initial)
    }

    /// Scaled depths `Z_i^j / d_i = 1 / (n_iᵀ m̃_i^j)` of plane points seen at the
    /// normalized homogeneous points `m̃_i^j = [x, y, 1]`.
    pub fn scaled_depths_initial(&self, m_i: &[Vector3<f64>]) -> Vec<f64> {
        m_i.iter()
            .map(|m| m.z / self.normal_initial.dot(m))
            .collect()
    }

    /// The pose `goal_from_initial` once the scale `d_i` (metres) is known:
    /// `t_i^f = d_i ts_i^f`.
    pub fn goal_from_initial(&self, d_i: f64) -> Isometry3<f64> {
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            self.rotation_goal_from_initial,
        ));
        Isometry3::from_parts(Translation3::from(self.ts_goal_from_initial * d_i), rot)
    }

    fn distance(&self, other: &Decomposition) -> f64 {
        (self.rotation_goal_from_initial - other.rotation_goal_from_initial).norm()
            + (self.ts_goal_from_initial - other.ts_goal_from_initial).norm()
            + (self.normal_initial - other.normal_initial).norm()
    }
}

/// The motion a homography describes.
// Returned once per view pair and matched on at once; boxing the general variant would
// only add an allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HomographyMotion {
    /// The four analytic solutions of Table 3.1, in its order.
    General([Decomposition; 4]),
    /// `σ₁ = σ₃ = 1` (THESIS-ERRATA, (3.58) pure rotation): `ts = 0` and `n_i` is not
    /// observable from the two views.
    PureRotation {
        rotation_goal_from_initial: Matrix3<f64>,
    },
}

impl HomographyMotion {
    /// The four candidate solutions (empty for a pure rotation).
    pub fn solutions(&self) -> &[Decomposition] {
        match self {
            HomographyMotion::General(s) => s,
            HomographyMotion::PureRotation { .. } => &[],
        }
    }
}

/// The kind of camera motion between two views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionKind {
    /// Rotation and translation.
    General,
    /// No translation (`ts = 0`); the plane normal comes from another view.
    PureRotation,
    /// No rotation (below a stated tolerance).
    PureTranslation,
}

/// [`decompose_with_tol`] with [`PURE_ROTATION_TOL`].
pub fn decompose(h: &Matrix3<f64>) -> Result<HomographyMotion, TwoViewError> {
    decompose_with_tol(h, PURE_ROTATION_TOL)
}

/// §3.3.3: the four solutions of Table 3.1 for `H = R_i^f + ts_i^f n_iᵀ`, or the pure
/// rotation. `H` is first divided by its `σ₂` (a no-op for the output of
/// [`super::euclidean_homography`]); its sign must already be fixed by (3.51).
///
/// - (3.55): `HᵀH = V diag(σ₁², σ₂², σ₃²) Vᵀ` (symmetric eigen-decomposition, sorted
///   in decreasing order), `σ₂ = 1`;
/// - (3.56), normalized (erratum): `v₂ ∝ u ∧ n_i` is the unit eigenvector of σ₂²;
/// - (3.58), corrected (erratum; printed `√(σ₂²−1)`, always 0):
///   `u₁,₂ = (√(1−σ₃²) v₁ ± √(σ₁²−1) v₃) / √(σ₁²−σ₃²)`, negative radicands from
///   rounding clamped to 0;
/// - (3.62)–(3.65): `U_k = [v₂, u_k, v₂∧u_k]`, `W_k = [Hv₂, Hu_k, Hv₂∧Hu_k]`,
///   `R_k = W_k U_kᵀ`, `n = ±(v₂∧u_k)`; (3.66): `ts = (H − R) n`.
///
/// When the translation is along the normal (`u ∥ n`) two eigenvalues coincide, `v₂` is
/// any unit vector of their eigenspace and `u₂ = ±u₁`: the two subspaces (3.60) are
/// the same and solutions 1–4 reduce to two (the solutions stay exact).
///
/// Pure rotation (erratum): when `σ₁² − σ₃² < pure_rotation_tol` (3.58) is 0/0; the
/// rotation is then the orthonormal polar factor `U diag(1, 1, det(UVᵀ)) Vᵀ` of `H`.
pub fn decompose_with_tol(
    h: &Matrix3<f64>,
    pure_rotation_tol: f64,
) -> Result<HomographyMotion, TwoViewError> {
    if !h.iter().all(|x| x.is_finite()) {
        return Err(TwoViewError::Degenerate {
            reason: "the homography is not finite".into(),
        });
    }
    let eig = SymmetricEigen::try_new(h.transpose() * h, f64::EPSILON, EIGEN_MAX_ITER).ok_or(
        TwoViewError::NotConverged {
            routine: "eigen-decomposition of HᵀH",
        },
    )?;
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let lambda2 = eig.eigenvalues[order[1]];
    if lambda2.is_nan() || lambda2 <= 0.0 {
        return Err(TwoViewError::Degenerate {
            reason: "the homography has rank below 2".into(),
        });
    }
    let h = h / lambda2.sqrt();
    let s1 = eig.eigenvalues[order[0]] / lambda2; // σ₁²
    let s3 = eig.eigenvalues[order[2]] / lambda2; // σ₃²
    if s1 - s3 < pure_rotation_tol {
        return Ok(HomographyMotion::PureRotation {
            rotation_goal_from_initial: polar_rotation(&h)?,
        });
    }
    let v = |k: usize| -> Vector3<f64> { eig.eigenvectors.column(order[k]).into_owned() };
    let (v1, v2, v3) = (v(0), v(1), v(2));
    let a = (1.0 - s3).max(0.0).sqrt();
    let b = (s1 - 1.0).max(0.0).sqrt();
    let c = (s1 - s3).sqrt();
    let u1 = (v1 * a + v3 * b) / c;
    let u2 = (v1 * a - v3 * b) / c;
    let hv2 = h * v2;
    let solve = |u: Vector3<f64>| -> [Decomposition; 2] {
        let n = v2.cross(&u);
        let hu = h * u;
        let big_u = Matrix3::from_columns(&[v2, u, n]);
        let big_w = Matrix3::from_columns(&[hv2, hu, hv2.cross(&hu)]);
        let r = big_w * big_u.transpose();
        let ts = (h - r) * n;
        [
            Decomposition {
                rotation_goal_from_initial: r,
                ts_goal_from_initial: ts,
                normal_initial: n,
            },
            Decomposition {
                rotation_goal_from_initial: r,
                ts_goal_from_initial: -ts,
                normal_initial: -n,
            },
        ]
    };
    let [s_1, s_2] = solve(u1);
    let [s_3, s_4] = solve(u2);
    Ok(HomographyMotion::General([s_1, s_2, s_3, s_4]))
}

/// The rotation nearest to `m` in the Frobenius norm (its orthonormal polar factor).
pub fn polar_rotation(m: &Matrix3<f64>) -> Result<Matrix3<f64>, TwoViewError> {
    let svd = SVD::try_new(*m, true, true, f64::EPSILON, SVD_MAX_ITER).ok_or(
        TwoViewError::NotConverged {
            routine: "SVD of the homography",
        },
    )?;
    let (u, v_t) = (svd.u.expect("U requested"), svd.v_t.expect("V requested"));
    let d = (u * v_t).determinant().signum();
    Ok(u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t)
}

/// True when the rotation of `d` is below `tol` radians.
pub fn is_pure_translation(d: &Decomposition, tol: f64) -> bool {
    d.rotation_angle() < tol
}

/// Positive-depth test, corrected (3.67) (THESIS-ERRATA; printed `n_i3 > 0, n_f3 > 0`,
/// which discards the true solution in grazing views): keep the solutions with
/// `n_iᵀ m̃_i^j > 0` for every point `j` (then `Z_i^j = d_i / (n_iᵀ m̃_i^j) > 0`, and
/// `Z_f^j > 0` follows from the sign of (3.51)). `m_i` are the normalized homogeneous
/// points of the plane in the initial view. Solutions that coincide (translation along
/// the normal) are returned once.
pub fn prune_positive_depth(
    solutions: &[Decomposition],
    m_i: &[Vector3<f64>],
) -> Vec<Decomposition> {
    let mut kept: Vec<Decomposition> = Vec::new();
    for s in solutions {
        if m_i.iter().all(|m| s.normal_initial.dot(m) > 0.0)
            && kept.iter().all(|k| k.distance(s) > SAME_SOLUTION_TOL)
        {
            kept.push(*s);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::rodrigues;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.norm() > 0.1 && v.norm() < 1.0 {
                return v.normalize();
            }
        }
    }

    fn matches(a: &Decomposition, b: &Decomposition, tol: f64) -> bool {
        a.distance(b) < tol
    }

    #[test]
    fn one_of_the_four_solutions_is_the_truth_and_all_recompose_h() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..2000 {
            let truth = Decomposition {
                rotation_goal_from_initial: rodrigues(&unit(&mut rng), rng.random_range(0.02..3.1)),
                ts_goal_from_initial: unit(&mut rng) * rng.random_range(0.05..2.0),
                normal_initial: unit(&mut rng),
            };
            let h = truth.homography();
            // Only physically meaningful homographies: det H = d_f/d_i = 1 + n_iᵀ R_f^i ts_i^f > 0.
            if h.determinant() <= 0.05 {
                continue;
            }
            let sols = match decompose(&h).unwrap() {
                HomographyMotion::General(s) => s,
                other => panic!("unexpected {other:?}"),
            };
            for s in &sols {
                assert!((s.homography() - h).norm() < 1e-9 * h.norm());
                let r = s.rotation_goal_from_initial;
                assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
                assert!((r.determinant() - 1.0).abs() < 1e-12);
                assert!((s.normal_initial.norm() - 1.0).abs() < 1e-12);
            }
            assert!(
                sols.iter().any(|s| matches(s, &truth, 1e-8)),
                "truth {truth:?} not in {sols:?}"
            );
        }
    }

    #[test]
    fn translation_along_the_normal_gives_coinciding_solutions() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for k in 0..200 {
            let r = rodrigues(&unit(&mut rng), rng.random_range(0.1..2.5));
            let n = unit(&mut rng);
            // u = Rᵀ ts ∥ n; s > -1 keeps det H = 1 + s > 0; both signs: σ₁ > σ₂ = σ₃
            // (moving away) and σ₁ = σ₂ > σ₃ (moving closer).
            let s = if k % 2 == 0 {
                rng.random_range(0.1..2.0)
            } else {
                rng.random_range(-0.9..-0.1)
            };
            let truth = Decomposition {
                rotation_goal_from_initial: r,
                ts_goal_from_initial: r * n * s,
                normal_initial: n,
            };
            let sols = decompose(&truth.homography()).unwrap();
            // A branch point: exact only to O(√ε) (see SAME_SOLUTION_TOL).
            let best = sols
                .solutions()
                .iter()
                .map(|x| x.distance(&truth))
                .fold(f64::INFINITY, f64::min);
            assert!(best < 1e-6, "k={k}: {best:e} {sols:?}");
            // Points in front of C_i on the plane: the physical solutions collapse to one.
            let m_i: Vec<_> = (0..5)
                .map(|_| {
                    Vector3::new(
                        rng.random_range(-0.3..0.3),
                        rng.random_range(-0.3..0.3),
                        1.0,
                    )
                })
                .filter(|m| n.dot(m) > 0.0)
                .collect();
            if m_i.is_empty() {
                continue;
            }
            let kept = prune_positive_depth(sols.solutions(), &m_i);
            assert_eq!(kept.len(), 1, "k={k}: {kept:?}");
            assert!(matches(&kept[0], &truth, 1e-6));
        }
    }

    #[test]
    fn pure_rotation_is_recognised() {
        let r = rodrigues(&Vector3::new(0.2, 0.9, -0.3).normalize(), 0.7);
        for scale in [1.0, 3.0] {
            match decompose(&(r * scale)).unwrap() {
                HomographyMotion::PureRotation {
                    rotation_goal_from_initial,
                } => {
                    assert!((rotation_goal_from_initial - r).norm() < 1e-12)
                }
                other => panic!("{other:?}"),
            }
        }
        // A translation above the tolerance is a general motion.
        let h = r + Vector3::new(1e-6, 0.0, 0.0) * Vector3::z().transpose();
        assert!(matches!(
            decompose(&h).unwrap(),
            HomographyMotion::General(_)
        ));
        assert!(matches!(
            decompose_with_tol(&h, 1e-3).unwrap(),
            HomographyMotion::PureRotation { .. }
        ));
    }

    #[test]
    fn accessors_follow_the_notation() {
        let r = rodrigues(&Vector3::new(0.0, 1.0, 0.0), 0.3);
        let d = Decomposition {
            rotation_goal_from_initial: r,
            ts_goal_from_initial: Vector3::new(0.1, 0.2, 0.3),
            normal_initial: Vector3::z(),
        };
        assert!((d.ts_initial_from_goal() + r.transpose() * d.ts_goal_from_initial).norm() < 1e-15);
        assert!((d.normal_goal() - r * Vector3::z()).norm() < 1e-15);
        let iso = d.goal_from_initial(2.0);
        assert!((iso.translation.vector - Vector3::new(0.2, 0.4, 0.6)).norm() < 1e-15);
        assert!((iso.rotation.to_rotation_matrix().into_inner() - r).norm() < 1e-12);
        assert!(!is_pure_translation(&d, 1e-6));
        assert!(decompose(&Matrix3::from_element(f64::NAN)).is_err());
    }
}
