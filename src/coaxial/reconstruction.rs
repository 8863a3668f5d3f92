//! Scaled reconstruction from the two imaged quadrangles (thesis §5.1.2.3): the pixel
//! homography of the quadrangle `G_i^f` (5.6), the Euclidean homography with the
//! self-calibrated `K̂`, its decomposition (5.7), and the choice between the two
//! physical solutions with the synthetic view of Fig. 5.3 — all through the planar
//! pipeline of `twoview` ([`reconstruct_planar_with`]), the synthetic quadrangle of the
//! goal image playing the auxiliary view. The homography is fitted to the six points of
//! `π_r` (the vertices and the antipodes `p_v`, `q_v`), see [`reconstruct_quadrangles`].
//!
//! The synthetic view: rotating the target about its axis by π maps the quadrangle
//! `P_r O₁ O₂ Q_r` onto `P_v O₁ O₂ Q_v` (`P_v` the antipode of `P_r`), so the goal image
//! of `[p_v, o₁, o₂, q_v]` is the image of `[P_r, O₁, O₂, Q_r]` seen from the goal camera
//! turned by −π about the axis: a genuine third view of `π_r`, from its other side. The
//! antipode maximises the disambiguation margin (`THESIS-ERRATA.md`); the per-point
//! positive-depth test replaces (3.67) as in `twoview`.

use nalgebra::{Matrix3, Vector2, Vector3};

use super::calibration::{calibrate, CalibrationError, SelfCalibration};
use super::imaged::{quadrangle_pixels, ImagedCandidates, ImagedError, ImagedTarget, Quadrangle2};
use crate::twoview::{reconstruct_planar_with, PlanarOptions, PlanarReconstruction, TwoViewError};

/// Why the off-line reconstruction failed.
#[derive(Debug, thiserror::Error)]
pub enum CoaxialError {
    #[error("{view} view: {source}")]
    Imaged {
        view: &'static str,
        source: ImagedError,
    },
    #[error("self-calibration: {0}")]
    Calibration(#[from] CalibrationError),
    #[error("two-view reconstruction of the reference quadrangle: {0}")]
    TwoView(#[from] TwoViewError),
}

/// What the off-line vision of §5.1.2 produced.
#[derive(Debug, Clone, PartialEq)]
pub struct CoaxialReconstruction {
    /// `K̂`, `ω̂`.
    pub calibration: SelfCalibration,
    /// The imaged target of the initial view (with `ω̂` choosing `l_∞`).
    pub initial: ImagedTarget,
    /// The imaged target of the goal view.
    pub goal: ImagedTarget,
    /// `{R, ts, n_r}` of the quadrangle plane `π_r`, (5.7).
    pub planar: PlanarReconstruction,
    /// Scaled 3D circle centres `O₁`, `O₂` in `C_i` (units of the distance `d_i` of `C_i`
    /// from `π_r`).
    pub centres_scaled: [Vector3<f64>; 2],
}

/// §5.1.2.2–5.1.2.3 from the ellipses and the imaged reference point of the initial and
/// goal views.
pub fn reconstruct(
    initial: (&ImagedCandidates, Vector2<f64>),
    goal: (&ImagedCandidates, Vector2<f64>),
    rank_tol: f64,
    options: &PlanarOptions,
) -> Result<CoaxialReconstruction, CoaxialError> {
    let calibration = calibrate(initial.0, goal.0, rank_tol)?;
    let img = |c: &ImagedCandidates, p: Vector2<f64>, which: usize, view: &'static str| {
        imaged_target_with(c, p, &calibration, which)
            .map_err(|source| CoaxialError::Imaged { view, source })
    };
    let im_i = img(initial.0, initial.1, calibration.chosen[0], "initial")?;
    let im_f = img(goal.0, goal.1, calibration.chosen[1], "goal")?;
    let planar = reconstruct_quadrangles(&calibration, &im_i, &im_f, options)?;
    let k_inv = calibration.intrinsics.inverse();
    let n = planar.solution.normal_initial;
    let scaled = |x: &Vector3<f64>| {
        let m = k_inv * x;
        m / n.dot(&m)
    };
    Ok(CoaxialReconstruction {
        centres_scaled: [scaled(&im_i.quadrangle[1]), scaled(&im_i.quadrangle[2])],
        calibration,
        initial: im_i,
        goal: im_f,
        planar,
    })
}

fn imaged_target_with(
    c: &ImagedCandidates,
    p: Vector2<f64>,
    cal: &SelfCalibration,
    which: usize,
) -> Result<ImagedTarget, ImagedError> {
    let axis = c
        .candidates
        .get(which)
        .unwrap_or_else(|| c.select_with_iac(&cal.omega));
    super::imaged::imaged_target(c, axis, p)
}

/// (5.6)–(5.7) and the synthetic-view disambiguation, with `K̂`.
///
/// The homography `G_i^f` of `π_r` is fitted to six points, not only to the four
/// vertices of (5.6): `π_r` contains the axis, so it also contains the antipodes `P_v`
/// of `P_r` on `C₁` and `Q_v` of `Q_r` on `C₂` (Fig. 5.3), imaged at the second
/// intersections `p_v`, `q_v` of the lines `o₁ ∧ v_r`, `o₂ ∧ v_r` with the ellipses.
/// The quadrangle is thin (a few tens of pixels across `o₁p_r` and `o₂q_r`), and when
/// a view is close to the plane of a rim (a singular plane of Fig. 5.5) `q_r` carries
/// pixel-sized errors; with four points the homography interpolates them exactly, and
/// at σ = 0.2 px about a quarter of the reconstructions put the goal camera on the
/// wrong side of `π₁`, so that the planned helix crossed it. The synthetic
/// view gets the six points in the order of the turned target: `[p_v, o₁, o₂, q_v, p_r,
/// q_r]`. Only the depths of the four vertices are returned (the control uses them).
pub fn reconstruct_quadrangles(
    calibration: &SelfCalibration,
    initial: &ImagedTarget,
    goal: &ImagedTarget,
    options: &PlanarOptions,
) -> Result<PlanarReconstruction, TwoViewError> {
    let six = |a: &Quadrangle2, b: &Quadrangle2| -> Vec<Vector2<f64>> {
        let (a, b) = (quadrangle_pixels(a), quadrangle_pixels(b));
        vec![a[0], a[1], a[2], a[3], b[0], b[3]]
    };
    let q_i = six(&initial.quadrangle, &initial.synthetic);
    let q_f = six(&goal.quadrangle, &goal.synthetic);
    let q_v = six(&goal.synthetic, &goal.quadrangle);
    let mut rec = reconstruct_planar_with(&calibration.intrinsics, &q_i, &q_f, &q_v, options)?;
    rec.scaled_depths_initial.truncate(4);
    Ok(rec)
}

/// `n = Kᵀl / ‖Kᵀl‖`: the unit normal, in the camera frame, of the plane through the
/// camera centre that projects onto the image line `l` (thesis §5.1.3.2 step i).
pub fn back_projected_plane_normal(k: &Matrix3<f64>, l: &Vector3<f64>) -> Vector3<f64> {
    (k.transpose() * l).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coaxial::calibration::RANK_TOL;
    use crate::coaxial::imaged::axis_candidates;
    use crate::coaxial::imaged::tests::{k62, project, random_view, vase};
    use crate::geometry::rotation_angle;
    use nalgebra::Isometry3;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn view(k: &Matrix3<f64>, tfc: &Isometry3<f64>) -> (ImagedCandidates, Vector2<f64>) {
        let t = vase();
        let c1 = t.circles[0].image(k, tfc).unwrap();
        let c2 = t.circles[1].image(k, tfc).unwrap();
        let p = project(k, tfc, &t.reference_point());
        (axis_candidates(&c1, &c2).unwrap(), Vector2::new(p.x, p.y))
    }

    #[test]
    fn exact_views_recover_the_scaled_motion() {
        let k = k62();
        let t = vase();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let mut done = 0;
        for _ in 0..150 {
            let (a, b) = (random_view(&mut rng), random_view(&mut rng));
            let (va, vb) = (view(&k, &a), view(&k, &b));
            let exact = PlanarOptions {
                min_normal_margin_rad: 1e-6,
                ..Default::default()
            };
            let rec = match reconstruct((&va.0, va.1), (&vb.0, vb.1), RANK_TOL, &exact) {
                Ok(r) => r,
                Err(CoaxialError::Calibration(CalibrationError::Degenerate { .. })) => continue,
                Err(e) => panic!("{e}"),
            };
            if rec.calibration.conditioning < 1e-3 {
                continue;
            }
            done += 1;
            let goal_from_initial = b.inverse() * a;
            let r_true = goal_from_initial.rotation.to_rotation_matrix().into_inner();
            let (n_true, d_i) = t.reference_plane_in_camera(&a);
            let ts_true = goal_from_initial.translation.vector / d_i;
            let s = rec.planar.solution;
            let er = rotation_angle(&(r_true.transpose() * s.rotation_goal_from_initial));
            assert!(
                er < 1e-5,
                "rotation error {er}, candidates {}, margin {:?}, cond {}",
                rec.planar.candidates,
                rec.planar.normal_margin_rad,
                rec.calibration.conditioning
            );
            assert!((s.normal_initial - n_true).norm() < 1e-5);
            assert!((s.ts_goal_from_initial - ts_true).norm() < 1e-5 * (1.0 + ts_true.norm()));
            let o1 = (a.inverse() * t.circles[0].centre()).coords / d_i;
            assert!((rec.centres_scaled[0] - o1).norm() < 1e-5);
        }
        assert!(done > 100, "{done}");
    }
}
