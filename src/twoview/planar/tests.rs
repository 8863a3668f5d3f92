//! Tests of [`super`]: the random planar studies (exact and noisy), pure motions, the
//! (3.67) erratum and bad input.

use super::*;
use crate::geometry::rotation_angle;
use crate::twoview::decomposition::decompose;
use crate::twoview::disambiguation::normal_angle;
use crate::twoview::synthetic::{
    k61, look_at, noisy, pose, project_all, random_planar_config, zyz_pose, PlanarConfig,
};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Errors of an estimate: rotation (deg), normal (deg), direction of ts (deg),
/// relative error of ‖ts‖.
fn errors(est: &Decomposition, truth: &Decomposition) -> [f64; 4] {
    let r = rotation_angle(&(est.rotation_goal_from_initial * truth.rotation_initial_from_goal()));
    let n = normal_angle(&est.normal_initial, &truth.normal_initial);
    let t = normal_angle(&est.ts_goal_from_initial, &truth.ts_goal_from_initial);
    let s = (est.ts_goal_from_initial.norm() - truth.ts_goal_from_initial.norm()).abs()
        / truth.ts_goal_from_initial.norm();
    [r.to_degrees(), n.to_degrees(), t.to_degrees(), s]
}

/// The documented exclusion rule for near-degenerate draws: ‖ts_i^f‖ < 0.05,
/// rotation (I_i, I_f) < 1°, or ‖ts_i^a‖ < 0.05 (the auxiliary view needs a
/// translation to observe the normal).
fn excluded(c: &PlanarConfig) -> bool {
    let (f, a) = (c.truth(1), c.truth(2));
    f.ts_goal_from_initial.norm() < 0.05
        || f.rotation_angle() < 1f64.to_radians()
        || a.ts_goal_from_initial.norm() < 0.05
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

const DRAWS: usize = 1100;

fn configurations() -> (Vec<PlanarConfig>, usize, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(20_261_201);
    let (mut kept, mut excl, mut redrawn) = (Vec::new(), 0, 0);
    for _ in 0..DRAWS {
        let (c, r) = random_planar_config(&mut rng);
        redrawn += r;
        if excluded(&c) {
            excl += 1;
        } else {
            kept.push(c);
        }
    }
    (kept, excl, redrawn)
}

#[test]
fn exact_pixels_recover_motion_and_structure_on_random_configurations() {
    let k = k61();
    let (configs, excl, redrawn) = configurations();
    assert!(
        configs.len() >= 1000,
        "only {} configurations kept",
        configs.len()
    );
    // Measured: 52 of 1100 draws excluded (4.7 %).
    assert!(excl * 100 <= 6 * DRAWS, "{excl} of {DRAWS} excluded");
    let (mut unique, mut two, mut ambiguous) = (0, 0, 0);
    let mut worst = [0.0f64; 4];
    let mut min_margin = f64::INFINITY;
    for (idx, c) in configs.iter().enumerate() {
        let [p_i, p_f, p_a] = &c.pixels;
        let rec = match reconstruct_planar(&k, p_i, p_f, p_a) {
            Ok(r) => r,
            Err(TwoViewError::Ambiguous { .. }) => {
                ambiguous += 1;
                continue;
            }
            Err(e) => panic!("config {idx}: {e}"),
        };
        let truth = c.truth(1);
        let e = errors(&rec.solution, &truth);
        assert!(
            e[0].to_radians() < 1e-9,
            "config {idx}: rotation error {:e} rad",
            e[0].to_radians()
        );
        assert!(
            (rec.solution.normal_initial - truth.normal_initial).norm() < 1e-9,
            "config {idx}: normal"
        );
        let dt = (rec.solution.ts_goal_from_initial - truth.ts_goal_from_initial).norm();
        assert!(
            dt < 1e-9 * truth.ts_goal_from_initial.norm().max(1.0),
            "config {idx}: ts error {dt:e}"
        );
        for (z, zt) in rec
            .scaled_depths_initial
            .iter()
            .zip(c.scaled_depths_initial())
        {
            assert!(
                (z - zt).abs() < 1e-9 * zt,
                "config {idx}: depth {z} vs {zt}"
            );
        }
        assert!((rec.homography - truth.homography()).norm() < 1e-9 * truth.homography().norm());
        assert_eq!(rec.motion, MotionKind::General);
        assert!(rec.transfer_rms_px < 1e-8);
        for q in 0..4 {
            worst[q] = worst[q].max(e[q]);
        }
        match rec.candidates {
            1 => unique += 1,
            2 => {
                two += 1;
                min_margin = min_margin.min(rec.normal_margin_rad.unwrap());
            }
            n => panic!("{n} candidates"),
        }
    }
    eprintln!(
        "exact: {} configs ({excl} excluded, {redrawn} views redrawn for visibility): {unique} unique by positive depth, \
         {two} resolved by the auxiliary view (smallest margin {min_margin:.4} rad), {ambiguous} ambiguous; \
         worst errors rot {:.1e}°, n {:.1e}°, ts dir {:.1e}°, ‖ts‖ rel {:.1e}",
        configs.len(),
        worst[0],
        worst[1],
        worst[2],
        worst[3]
    );
    // Measured: 0 ambiguous draws.
    assert!(ambiguous * 100 <= configs.len(), "{ambiguous} ambiguous");
}

/// 0.5 px Gaussian noise on every coordinate of the three views, over the same
/// configurations. Errors of the chosen solution against the truth, per number of
/// points. "Wrong choice" counts the configurations where the chosen candidate is
/// not the positive-depth candidate nearest the truth.
///
/// Measured (seeded, 1097 configurations, p50 / p95):
///
/// | n    | configs | failures | wrong | rot (deg)   | n_i (deg)   | ts dir (deg) | ‖ts‖ rel     |
/// |------|---------|----------|-------|-------------|-------------|--------------|--------------|
/// | 4    | 183     | 10       | 19    | 19.9 / 116  | 16.1 / 92.8 | 19.9 / 95.2  | 0.21 / 6.6   |
/// | 5–7  | 454     | 3        | 8     | 4.77 / 25.5 | 2.95 / 23.5 | 4.07 / 37.9  | 0.053 / 0.41 |
/// | 8–10 | 460     | 0        | 8     | 2.53 / 10.1 | 1.70 / 10.7 | 2.43 / 12.8  | 0.027 / 0.17 |
///
/// These are large because the draws include small targets (random points in a
/// 0.4 m square seen from up to 1.5 m, often spanning only ~100 px): the homography
/// of a narrow field of view separates rotation from translation poorly. The errors
/// scale linearly with the noise (checked at 0.005 px: n = 4 median 0.20°, n = 8–10
/// median 0.03°), so this is conditioning, not a defect of the pipeline. The 13
/// failures are 7 `InconsistentSign` (the homography is too wrong for the sign test
/// (3.51)), 5 `Ambiguous` and 1 `Degenerate` (DLT null vector not separated). The
/// assertions allow 1.5× the measured percentiles and failure and
/// wrong-choice counts of 1.5× + 3.
#[test]
fn noise_study_half_pixel() {
    let k = k61();
    let (configs, _, _) = configurations();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let groups: [(usize, usize); 3] = [(4, 4), (5, 7), (8, 10)];
    let mut errs: Vec<[Vec<f64>; 4]> =
        vec![Default::default(), Default::default(), Default::default()];
    let mut failures = [0usize; 3];
    let mut wrong = [0usize; 3];
    let mut counts = [0usize; 3];
    for c in &configs {
        let g = groups
            .iter()
            .position(|&(a, b)| (a..=b).contains(&c.points.len()))
            .unwrap();
        counts[g] += 1;
        let [p_i, p_f, p_a] = &c.pixels;
        let (q_i, q_f, q_a) = (
            noisy(&mut rng, p_i, 0.5),
            noisy(&mut rng, p_f, 0.5),
            noisy(&mut rng, p_a, 0.5),
        );
        let truth = c.truth(1);
        match reconstruct_planar(&k, &q_i, &q_f, &q_a) {
            Ok(rec) => {
                let e = errors(&rec.solution, &truth);
                for q in 0..4 {
                    errs[g][q].push(e[q]);
                }
                let m_i: Vec<_> = q_i
                    .iter()
                    .map(|p| homogeneous(k.pixel_to_normalized(*p)))
                    .collect();
                let cands =
                    prune_positive_depth(decompose(&rec.homography).unwrap().solutions(), &m_i);
                let nearest = cands
                    .iter()
                    .min_by(|a, b| {
                        normal_angle(&a.normal_initial, &truth.normal_initial)
                            .total_cmp(&normal_angle(&b.normal_initial, &truth.normal_initial))
                    })
                    .unwrap();
                if nearest != &rec.solution {
                    wrong[g] += 1;
                }
            }
            Err(_) => failures[g] += 1,
        }
    }
    let mut report = String::new();
    let mut p95 = [[0.0; 4]; 3];
    for g in 0..3 {
        let mut line = format!(
            "n={}..{}: {} configs, {} failures, {} wrong choices;",
            groups[g].0, groups[g].1, counts[g], failures[g], wrong[g]
        );
        for (q, name) in ["rot deg", "n deg", "ts dir deg", "ts rel"]
            .iter()
            .enumerate()
        {
            let p50 = percentile(&mut errs[g][q], 0.5);
            p95[g][q] = percentile(&mut errs[g][q], 0.95);
            line += &format!(" {name} {p50:.3}/{:.3}", p95[g][q]);
        }
        report += &line;
        report.push('\n');
    }
    eprintln!("0.5 px noise (p50/p95):\n{report}");
    const MEASURED: [[[f64; 2]; 4]; 3] = [
        [
            [19.909, 115.974],
            [16.067, 92.793],
            [19.909, 95.192],
            [0.207, 6.634],
        ],
        [
            [4.774, 25.482],
            [2.951, 23.477],
            [4.070, 37.896],
            [0.053, 0.407],
        ],
        [
            [2.528, 10.079],
            [1.701, 10.666],
            [2.427, 12.805],
            [0.027, 0.166],
        ],
    ];
    const MEASURED_FAILURES: [usize; 3] = [10, 3, 0];
    const MEASURED_WRONG: [usize; 3] = [19, 8, 8];
    for g in 0..3 {
        for q in 0..4 {
            let p50 = percentile(&mut errs[g][q], 0.5);
            assert!(
                p50 <= 1.5 * MEASURED[g][q][0],
                "group {g} metric {q}: p50 {p50}"
            );
            assert!(
                p95[g][q] <= 1.5 * MEASURED[g][q][1],
                "group {g} metric {q}: p95 {}",
                p95[g][q]
            );
        }
        assert!(
            failures[g] * 2 <= MEASURED_FAILURES[g] * 3 + 6,
            "group {g}: {} failures",
            failures[g]
        );
        assert!(
            wrong[g] * 2 <= MEASURED_WRONG[g] * 3 + 6,
            "group {g}: {} wrong choices",
            wrong[g]
        );
    }
}

/// The thesis' own simulations I and II (§6.1.1: the 0.4 m square's four corners),
/// auxiliary view from above, 0.5 px noise, 500 seeded draws each.
///
/// Measured (p50 / p95; rotation, n_i, ts direction in degrees, relative ‖ts‖):
/// - simulation I (goal 3.6 m away, target ~50 px wide there): 6.4 / 14.1°,
///   5.2 / 10.7°, 1.6 / 3.5°, 0.079 / 0.23; 2 of 500 draws fail;
/// - simulation II (grazing goal view): 21.5 / 54.4°, 19.8 / 55.2°, 9.6 / 28.7°,
///   0.23 / 0.92; 3 of 500 draws fail.
///
/// Four points at 0.5 px give a poorly conditioned decomposition in both; the
/// assertions allow 1.5× the measured 95th percentiles.
#[test]
fn noise_on_the_thesis_simulations() {
    let k = k61();
    let pts: Vec<_> = [(-0.2, -0.2), (0.2, -0.2), (0.2, 0.2), (-0.2, 0.2)]
        .iter()
        .map(|&(x, y)| Point3::new(x, y, 0.0))
        .collect();
    let sims = [
        (
            "I",
            zyz_pose([-0.6, 0.7, -1.0], [-35.0, 40.0, 65.0]),
            zyz_pose([1.5, 2.8, -3.0], [90.0, -50.0, 170.0]),
        ),
        (
            "II",
            zyz_pose([-0.4, 0.5, -1.0], [-25.0, 30.0, 35.0]),
            zyz_pose([0.6, 1.8, -0.1], [90.0, -100.0, 20.0]),
        ),
    ];
    let ca = zyz_pose([0.1, -0.1, -1.0], [0.0, 0.0, 0.0]);
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    let mut out = Vec::new();
    for (name, ci, cf) in sims {
        let c = PlanarConfig {
            points: pts.clone(),
            views: [ci, cf, ca],
            pixels: [ci, cf, ca].map(|v| project_all(&v, &pts).expect("visible")),
        };
        let truth = c.truth(1);
        let mut errs: [Vec<f64>; 4] = Default::default();
        let mut failures = 0;
        for _ in 0..500 {
            let q = c.pixels.clone().map(|p| noisy(&mut rng, &p, 0.5));
            match reconstruct_planar(&k, &q[0], &q[1], &q[2]) {
                Ok(rec) => {
                    for (v, e) in errs.iter_mut().zip(errors(&rec.solution, &truth)) {
                        v.push(e);
                    }
                }
                Err(_) => failures += 1,
            }
        }
        let stats: Vec<[f64; 2]> = errs
            .iter_mut()
            .map(|v| [percentile(v, 0.5), percentile(v, 0.95)])
            .collect();
        eprintln!("simulation {name}: {failures} failures; rot/n/ts dir (deg), ts rel, p50/p95: {stats:.3?}");
        out.push((failures, stats));
    }
    const MEASURED: [[[f64; 2]; 4]; 2] = [
        [
            [6.405, 14.084],
            [5.243, 10.702],
            [1.596, 3.534],
            [0.079, 0.226],
        ],
        [
            [21.456, 54.379],
            [19.775, 55.183],
            [9.561, 28.727],
            [0.226, 0.922],
        ],
    ];
    for (s, (failures, stats)) in out.iter().enumerate() {
        assert!(*failures <= 10, "simulation {s}: {failures} failures");
        for q in 0..4 {
            assert!(
                stats[q][1] <= 1.5 * MEASURED[s][q][1],
                "simulation {s} metric {q}: {:?}",
                stats[q]
            );
        }
    }
}

fn is_truth(est: &Decomposition, truth: &Decomposition, tol: f64) -> bool {
    let e = errors(est, truth);
    e[0].to_radians() < tol
        && (est.normal_initial - truth.normal_initial).norm() < tol
        && (est.ts_goal_from_initial - truth.ts_goal_from_initial).norm()
            < tol * truth.ts_goal_from_initial.norm().max(1.0)
}

#[test]
fn pure_rotation_is_recognised_and_takes_the_normal_from_the_auxiliary_view() {
    let k = k61();
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let (mut resolved, mut ambiguous) = (0, 0);
    while resolved + ambiguous < 300 {
        let (c, _) = random_planar_config(&mut rng);
        let eye = c.views[0].translation.vector;
        let at = Vector3::new(
            rng.random_range(-0.1..0.1),
            rng.random_range(-0.1..0.1),
            0.0,
        );
        let goal = look_at(eye, at, rng.random_range(-3.1..3.1));
        let Some(p_f) = project_all(&goal, &c.points) else {
            continue;
        };
        let mut c = c;
        c.views[1] = goal;
        c.pixels[1] = p_f;
        let (truth, aux) = (c.truth(1), c.truth(2));
        if truth.rotation_angle() < 1f64.to_radians() || aux.ts_goal_from_initial.norm() < 0.05 {
            continue;
        }
        let [p_i, p_f, p_a] = &c.pixels;
        match reconstruct_planar(&k, p_i, p_f, p_a) {
            Ok(rec) => {
                assert_eq!(rec.motion, MotionKind::PureRotation);
                assert_eq!(rec.solution.ts_goal_from_initial, Vector3::zeros());
                assert!(
                    is_truth(&rec.solution, &truth, 1e-9),
                    "{:?} vs {truth:?}",
                    rec.solution
                );
                resolved += 1;
            }
            Err(TwoViewError::AmbiguousNormal { candidates }) => {
                assert!(candidates
                    .iter()
                    .any(|n| (n - truth.normal_initial).norm() < 1e-9));
                ambiguous += 1;
            }
            Err(e) => panic!("{e}"),
        }
    }
    eprintln!("pure rotation: {resolved} resolved by the auxiliary view, {ambiguous} with two candidate normals");
    assert!(resolved > 0 && ambiguous > 0);
}

#[test]
fn pure_translation_is_recognised() {
    let k = k61();
    let mut rng = ChaCha8Rng::seed_from_u64(37);
    let mut done = 0;
    while done < 300 {
        let (c, _) = random_planar_config(&mut rng);
        let delta = Vector3::new(
            rng.random_range(-0.4..0.4),
            rng.random_range(-0.4..0.4),
            rng.random_range(-0.4..0.4),
        );
        let vi = c.views[0];
        let goal = pose(
            vi.rotation.to_rotation_matrix().into_inner(),
            vi.translation.vector + delta,
        );
        let Some(p_f) = project_all(&goal, &c.points) else {
            continue;
        };
        let mut c = c;
        c.views[1] = goal;
        c.pixels[1] = p_f;
        if c.truth(1).ts_goal_from_initial.norm() < 0.05
            || c.truth(2).ts_goal_from_initial.norm() < 0.05
        {
            continue;
        }
        let [p_i, p_f, p_a] = &c.pixels;
        let rec = match reconstruct_planar(&k, p_i, p_f, p_a) {
            Ok(r) => r,
            Err(TwoViewError::Ambiguous { .. }) => continue,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(rec.motion, MotionKind::PureTranslation);
        assert!(is_truth(&rec.solution, &c.truth(1), 1e-9));
        done += 1;
    }
}

/// Thesis §6.1.1 simulation II: the goal view grazes the target plane (the true
/// n_f3 = −0.17 < 0), so the printed test (3.67) n_i3 > 0, n_f3 > 0 rejects the
/// true solution, while the corrected per-point test keeps it.
#[test]
fn printed_3_67_discards_the_true_solution_of_simulation_ii() {
    let k = k61();
    let ci = zyz_pose([-0.4, 0.5, -1.0], [-25.0, 30.0, 35.0]);
    let cf = zyz_pose([0.6, 1.8, -0.1], [90.0, -100.0, 20.0]);
    let ca = zyz_pose([0.1, -0.1, -1.0], [0.0, 0.0, 0.0]);
    let pts: Vec<_> = [(-0.2, -0.2), (0.2, -0.2), (0.2, 0.2), (-0.2, 0.2)]
        .iter()
        .map(|&(x, y)| Point3::new(x, y, 0.0))
        .collect();
    let [p_i, p_f, p_a] =
        [ci, cf, ca].map(|v| project_all(&v, &pts).expect("all points in the 640 × 480 image"));
    let c = PlanarConfig {
        points: pts,
        views: [ci, cf, ca],
        pixels: [p_i.clone(), p_f.clone(), p_a.clone()],
    };
    let truth = c.truth(1);
    assert!(
        truth.normal_goal().z < -0.1,
        "premise: n_f3 = {}",
        truth.normal_goal().z
    );
    let m = |p: &[Vector2<f64>]| -> Vec<Vector3<f64>> {
        p.iter()
            .map(|x| homogeneous(k.pixel_to_normalized(*x)))
            .collect()
    };
    let h = euclidean_homography(
        &pixel_homography(&p_i, &p_f).unwrap(),
        &k,
        &m(&p_i),
        &m(&p_f),
    )
    .unwrap();
    let sols = decompose(&h).unwrap();
    let printed: Vec<_> = sols
        .solutions()
        .iter()
        .filter(|s| s.normal_initial.z > 0.0 && s.normal_goal().z > 0.0)
        .collect();
    assert!(
        !printed.iter().any(|s| is_truth(s, &truth, 1e-9)),
        "printed (3.67) kept the truth"
    );
    // It keeps exactly one solution, a wrong one (measured: 112° rotation error).
    assert_eq!(printed.len(), 1);
    assert!(errors(printed[0], &truth)[0] > 90.0);
    let corrected = prune_positive_depth(sols.solutions(), &m(&p_i));
    assert!(
        corrected.iter().any(|s| is_truth(s, &truth, 1e-9)),
        "corrected (3.67) lost the truth"
    );
    let rec = reconstruct_planar(&k, &p_i, &p_f, &p_a).unwrap();
    assert!(is_truth(&rec.solution, &truth, 1e-9));
}

#[test]
fn bad_input_is_reported() {
    let k = k61();
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let (c, _) = random_planar_config(&mut rng);
    let [p_i, p_f, p_a] = &c.pixels;
    assert!(matches!(
        reconstruct_planar(&k, &p_i[..3], &p_f[..3], &p_a[..3]),
        Err(TwoViewError::TooFewPoints {
            needed: 4,
            got: 3,
            ..
        })
    ));
    let line: Vec<_> = [
        (100.0, 100.0),
        (200.0, 150.0),
        (300.0, 200.0),
        (150.0, 300.0),
    ]
    .map(|(x, y)| Vector2::new(x, y))
    .into();
    let other: Vec<_> = [(110.0, 90.0), (420.0, 95.0), (400.0, 390.0), (120.0, 360.0)]
        .map(|(x, y)| Vector2::new(x, y))
        .into();
    assert!(matches!(
        reconstruct_planar(&k, &line, &other, &other),
        Err(TwoViewError::Collinear {
            view: "initial",
            ..
        })
    ));
    assert!(matches!(
        reconstruct_planar(&k, &other, &other, &line),
        Err(TwoViewError::Collinear {
            view: "auxiliary",
            ..
        })
    ));
    let mut nan = p_f.clone();
    nan[1].x = f64::NAN;
    assert_eq!(
        reconstruct_planar(&k, p_i, &nan, p_a),
        Err(TwoViewError::NonFinite {
            view: "goal",
            index: 1
        })
    );
    assert!(matches!(
        reconstruct_planar(&k, p_i, p_f, &p_a[1..]),
        Err(TwoViewError::LengthMismatch {
            view: "auxiliary",
            ..
        })
    ));
    let bad_k = Intrinsics { fx: 0.0, ..k };
    assert!(matches!(
        reconstruct_planar(&bad_k, p_i, p_f, p_a),
        Err(TwoViewError::InvalidIntrinsics(_))
    ));
}
