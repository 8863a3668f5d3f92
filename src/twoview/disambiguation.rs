//! Choosing the true decomposition among the physically valid ones with a third view
//! (thesis §3.3.3, second bullet): the plane normal `n_i` is a property of the target and
//! of C_i only, so the true (I_i, I_f) solution and the true (I_i, I_a) solution share it,
//! while the wrong normals of the two pairs differ (the wrong normal of a pair lies in the
//! plane spanned by `n_i` and that pair's translation, and the two planes meet only along
//! `n_i`).

use nalgebra::{Matrix3, Vector3};

use super::decomposition::Decomposition;
use super::error::TwoViewError;
use crate::geometry::rotation_angle;

/// Default required margin (radians, about 0.57°) between the best and the runner-up
/// normal match. It only rejects near-ties: on exact data over 1097 random planar
/// configurations (`planar::tests`) the smallest margin was 0.0142 rad and none fell
/// below this; with 0.5 px noise 5 of the 1097 draws (0.5 %) do. Two candidates that are
/// themselves closer than it (translation nearly along the normal) are not a tie: both
/// are equally good and the closer one is returned.
pub const MIN_NORMAL_MARGIN_RAD: f64 = 0.01;

/// The outcome of a disambiguation, with what a user needs to judge it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disambiguated {
    /// The chosen (I_i, I_f) solution.
    pub solution: Decomposition,
    /// The (I_i, I_a) solution whose normal matched (None when no auxiliary pair was
    /// needed or usable).
    pub auxiliary: Option<Decomposition>,
    /// Angle (rad) between the chosen `n_i` and the matched auxiliary `n_i` (0 on exact
    /// data; about the normal's noise otherwise). None without an auxiliary match.
    pub normal_angle_rad: Option<f64>,
    /// How much worse (rad) the runner-up candidate's best match is. None when there was
    /// a single candidate (nothing to separate).
    pub margin_rad: Option<f64>,
    /// Number of physically valid (I_i, I_f) candidates considered.
    pub candidates: usize,
}

/// Angle in `[0, π]` between two vectors (robust at 0 and π).
pub fn normal_angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// [`disambiguate_with_auxiliary_margin`] with [`MIN_NORMAL_MARGIN_RAD`].
pub fn disambiguate_with_auxiliary(
    candidates_if: &[Decomposition],
    candidates_ia: &[Decomposition],
) -> Result<Disambiguated, TwoViewError> {
    disambiguate_with_auxiliary_margin(candidates_if, candidates_ia, MIN_NORMAL_MARGIN_RAD)
}

/// §3.3.3, second bullet: among the (I_i, I_f) candidates (already pruned by the
/// positive-depth test), the one whose `n_i` is closest to a (I_i, I_a) candidate's
/// `n_i`.
///
/// Errors: no candidates in either list; or the runner-up's best match is less than
/// `min_margin_rad` worse than the winner's while the two (I_i, I_f) candidates differ
/// by more than `min_margin_rad` (in normal or rotation) — the auxiliary view then
/// cannot tell them apart. When the two candidates nearly coincide (translation close
/// to the normal direction) the closer one is returned with its small margin.
pub fn disambiguate_with_auxiliary_margin(
    candidates_if: &[Decomposition],
    candidates_ia: &[Decomposition],
    min_margin_rad: f64,
) -> Result<Disambiguated, TwoViewError> {
    if candidates_if.is_empty() {
        return Err(TwoViewError::NoCandidates {
            pair: "initial–goal",
        });
    }
    if candidates_ia.is_empty() {
        return Err(TwoViewError::NoCandidates {
            pair: "initial–auxiliary",
        });
    }
    // For every (I_i, I_f) candidate: its best match among the auxiliary candidates.
    let mut matches: Vec<(f64, usize, usize)> = candidates_if
        .iter()
        .enumerate()
        .map(|(c, s)| {
            let (angle, a) = candidates_ia
                .iter()
                .enumerate()
                .map(|(a, x)| (normal_angle(&s.normal_initial, &x.normal_initial), a))
                .min_by(|x, y| x.0.total_cmp(&y.0))
                .expect("non-empty");
            (angle, c, a)
        })
        .collect();
    matches.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (best, c, a) = matches[0];
    let margin = matches.get(1).map(|m| m.0 - best);
    if let (Some(margin), Some(&(runner_up, r, _))) = (margin, matches.get(1)) {
        let (w, o) = (&candidates_if[c], &candidates_if[r]);
        let coincide = normal_angle(&w.normal_initial, &o.normal_initial) < min_margin_rad
            && rotation_angle(&(w.rotation_goal_from_initial * o.rotation_initial_from_goal()))
                < min_margin_rad;
        if margin < min_margin_rad && !coincide {
            return Err(TwoViewError::Ambiguous {
                best_rad: best,
                runner_up_rad: runner_up,
                min_margin_rad,
            });
        }
    }
    Ok(Disambiguated {
        solution: candidates_if[c],
        auxiliary: Some(candidates_ia[a]),
        normal_angle_rad: Some(best),
        margin_rad: margin,
        candidates: candidates_if.len(),
    })
}

/// The distinct candidate normals `n_i` that the (I_i, I_a) pair leaves after the
/// positive-depth test, with the solution each comes from. One entry: `n_i` is known;
/// two: it is ambiguous from these views (the caller may pick one, e.g. with prior
/// knowledge of the target's orientation). Normals closer than
/// [`super::decomposition::SAME_SOLUTION_TOL`] are returned once.
pub fn normal_from_auxiliary(
    candidates_ia: &[Decomposition],
) -> Vec<(Vector3<f64>, Decomposition)> {
    let mut out: Vec<(Vector3<f64>, Decomposition)> = Vec::new();
    for s in candidates_ia {
        let n = s.normal_initial;
        if out
            .iter()
            .all(|(m, _)| (m - n).norm() > super::decomposition::SAME_SOLUTION_TOL)
        {
            out.push((n, *s));
        }
    }
    out
}

/// The pure-rotation case of §3.3.3 (THESIS-ERRATA, (3.58)): (I_i, I_f) gives only
/// `R_i^f` (`ts = 0`), so `n_i` must come from (I_i, I_a), whose candidates are
/// `candidates_ia` (positive-depth pruned). Two candidates whose normals differ by
/// less than `min_margin_rad` count as one (the first is taken).
///
/// Errors: [`TwoViewError::NoCandidates`] if `candidates_ia` is empty;
/// [`TwoViewError::AmbiguousNormal`] when two distinct normals remain (see
/// [`normal_from_auxiliary`] to get both).
pub fn resolve_pure_rotation(
    rotation_goal_from_initial: &Matrix3<f64>,
    candidates_ia: &[Decomposition],
    min_margin_rad: f64,
) -> Result<Disambiguated, TwoViewError> {
    let normals = normal_from_auxiliary(candidates_ia);
    let chosen = match normals.as_slice() {
        [] => {
            return Err(TwoViewError::NoCandidates {
                pair: "initial–auxiliary",
            })
        }
        [only] => only.1,
        [first, second, ..] => {
            if normal_angle(&first.0, &second.0) >= min_margin_rad {
                return Err(TwoViewError::AmbiguousNormal {
                    candidates: [first.0, second.0],
                });
            }
            first.1
        }
    };
    Ok(Disambiguated {
        solution: Decomposition {
            rotation_goal_from_initial: *rotation_goal_from_initial,
            ts_goal_from_initial: Vector3::zeros(),
            normal_initial: chosen.normal_initial,
        },
        auxiliary: Some(chosen),
        normal_angle_rad: Some(0.0),
        margin_rad: None,
        candidates: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::rodrigues;

    fn sol(n: Vector3<f64>, angle: f64) -> Decomposition {
        Decomposition {
            rotation_goal_from_initial: rodrigues(&Vector3::z(), angle),
            ts_goal_from_initial: Vector3::new(0.1, 0.0, 0.0),
            normal_initial: n.normalize(),
        }
    }

    #[test]
    fn picks_the_shared_normal_and_reports_the_margin() {
        let truth = Vector3::new(0.1, 0.2, 1.0);
        let cif = [sol(Vector3::new(0.8, 0.0, 0.6), 0.3), sol(truth, 0.5)];
        let cia = [sol(truth, 0.1), sol(Vector3::new(0.0, -0.7, 0.7), 0.2)];
        let d = disambiguate_with_auxiliary(&cif, &cia).unwrap();
        assert_eq!(d.solution, cif[1]);
        assert_eq!(d.auxiliary, Some(cia[0]));
        assert!(d.normal_angle_rad.unwrap() < 1e-15);
        let expected = normal_angle(&cif[0].normal_initial, &cia[0].normal_initial)
            .min(normal_angle(&cif[0].normal_initial, &cia[1].normal_initial));
        assert!((d.margin_rad.unwrap() - expected).abs() < 1e-15);
        assert_eq!(d.candidates, 2);
    }

    #[test]
    fn equally_close_candidates_are_ambiguous() {
        let a = Vector3::new(0.3, 0.0, 1.0);
        let b = Vector3::new(-0.3, 0.0, 1.0);
        // The auxiliary normal is the bisector: both candidates match equally well.
        let cif = [sol(a, 0.3), sol(b, 0.5)];
        let cia = [sol(Vector3::z(), 0.1)];
        assert!(matches!(
            disambiguate_with_auxiliary(&cif, &cia),
            Err(TwoViewError::Ambiguous { .. })
        ));
        assert!(matches!(
            disambiguate_with_auxiliary(&[], &cia),
            Err(TwoViewError::NoCandidates { .. })
        ));
        // Coinciding candidates are not an ambiguity.
        let cif = [sol(a, 0.3), sol(a, 0.3 + 1e-4)];
        assert!(disambiguate_with_auxiliary(&cif, &cia).is_ok());
    }

    #[test]
    fn pure_rotation_takes_the_auxiliary_normal_or_reports_both() {
        let r = rodrigues(&Vector3::x(), 0.4);
        let n1 = Vector3::new(0.1, 0.0, 1.0);
        let n2 = Vector3::new(0.0, 0.6, 0.8);
        let d = resolve_pure_rotation(&r, &[sol(n1, 0.2)], MIN_NORMAL_MARGIN_RAD).unwrap();
        assert_eq!(d.solution.rotation_goal_from_initial, r);
        assert_eq!(d.solution.ts_goal_from_initial, Vector3::zeros());
        assert!((d.solution.normal_initial - n1.normalize()).norm() < 1e-15);
        match resolve_pure_rotation(&r, &[sol(n1, 0.2), sol(n2, 0.3)], MIN_NORMAL_MARGIN_RAD) {
            Err(TwoViewError::AmbiguousNormal { candidates }) => {
                assert!((candidates[0] - n1.normalize()).norm() < 1e-15);
                assert!((candidates[1] - n2.normalize()).norm() < 1e-15);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            normal_from_auxiliary(&[sol(n1, 0.2), sol(n2, 0.3)]).len(),
            2
        );
    }
}
