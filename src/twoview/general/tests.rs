//! Tests of [`super`]: the cubic expansion, the printed (3.32), virtual-plane
//! homographies and the two-plane reconstruction on random non-planar targets.

use super::*;
use crate::twoview::synthetic::{k61, plane_truth, project_all, random_view};
use nalgebra::{Isometry3, Point3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rand_vec(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    )
}

fn x_of(g: &Vector3<f64>) -> [f64; 7] {
    let (u, v, w) = (g.x, g.y, g.z);
    [
        u * u * v,
        v * v * u,
        u * u * w,
        v * v * w,
        w * w * u,
        w * w * v,
        u * v * w,
    ]
}

#[test]
fn cubic_expansion_is_exact_and_has_no_cubes() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..500 {
        let l: Vec<Matrix3<f64>> = (0..3)
            .map(|_| line_matrix(&rand_vec(&mut rng), &rand_vec(&mut rng)))
            .collect();
        let c = cubic_coefficients(&l[0], &l[1], &l[2]);
        let scale = c.iter().map(|x| x.abs()).fold(0.0, f64::max);
        for (name, cube) in ["gu³", "gv³", "gw³"].iter().zip(&c[..3]) {
            assert!(
                cube.abs() <= 1e-14 * scale,
                "{name} coefficient {cube:e} (scale {scale:e})"
            );
        }
        let row = measurement_row(&l[0], &l[1], &l[2]);
        for _ in 0..5 {
            let g = rand_vec(&mut rng);
            let direct = Matrix3::from_columns(&[l[0] * g, l[1] * g, l[2] * g]).determinant();
            let poly: f64 = row.iter().zip(x_of(&g)).map(|(a, b)| a * b).sum();
            assert!(
                (direct - poly).abs() <= 1e-13 * scale.max(1.0),
                "{direct} vs {poly}"
            );
        }
    }
}

#[test]
fn every_row_of_the_printed_3_32_vanishes_on_exact_data() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..100 {
        let g = rand_vec(&mut rng);
        let b = g_system(&x_of(&g));
        for r in 0..8 {
            assert!((b.row(r) * g)[0].abs() < 1e-15, "row {r}");
        }
        // And g is its only null direction (rank 2).
        let s = b.singular_values();
        assert!(s[1] > 1e-3 * s[0], "{s:?}");
    }
}

/// A random non-planar target of 8–12 points in a 0.4 × 0.4 × 0.3 m box and two
/// views seeing all of them with some parallax (‖t‖ ≥ 0.1 m).
type Scene = (
    Vec<Point3<f64>>,
    Isometry3<f64>,
    Isometry3<f64>,
    Vec<Vector2<f64>>,
    Vec<Vector2<f64>>,
);

/// `n` random points in the 0.4 × 0.4 × 0.3 m box centred at T's origin.
fn box_points(rng: &mut ChaCha8Rng, n: usize) -> Vec<Point3<f64>> {
    (0..n)
        .map(|_| {
            Point3::new(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.15..0.15),
            )
        })
        .collect()
}

fn scene(rng: &mut ChaCha8Rng) -> Scene {
    loop {
        let n = rng.random_range(8..=12);
        let pts = box_points(rng, n);
        let ci = random_view(rng, (0.8, 1.6), 50.0);
        let cf = random_view(rng, (0.8, 1.6), 50.0);
        if (ci.translation.vector - cf.translation.vector).norm() < 0.1 {
            continue;
        }
        if let (Some(p_i), Some(p_f)) = (project_all(&ci, &pts), project_all(&cf, &pts)) {
            return (pts, ci, cf, p_i, p_f);
        }
    }
}

fn same_up_to_scale(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let (a, b) = (a / a.norm(), b / b.norm());
    (a - b).norm().min((a + b).norm())
}

#[test]
fn virtual_plane_homography_matches_the_plane_through_the_reference_points() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let k = k61();
    let mut worst: f64 = 0.0;
    for trial in 0..300 {
        let (pts, ci, cf, p_i, p_f) = scene(&mut rng);
        let reference = if trial % 2 == 0 {
            best_reference_triple(&p_i, &p_f).unwrap()
        } else {
            [0, 1, 2]
        };
        let [a, b, c] = reference.map(|j| pts[j]);
        let truth = plane_truth(&ci, &cf, (b - a).cross(&(c - a)), a);
        let g_true = k.matrix() * truth.homography() * k.inverse();
        let g = virtual_plane_homography(&p_i, &p_f, reference).unwrap();
        let err = same_up_to_scale(&g, &g_true);
        worst = worst.max(err);
        assert!(err < 1e-8, "trial {trial}: {err:e}");
    }
    eprintln!("virtual-plane homography, worst ‖Ĝ − G‖_F (unit norm) over 300 scenes: {worst:.2e}");
}

#[test]
fn general_reconstruction_recovers_the_motion() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let k = k61();
    let mut margins = Vec::new();
    for trial in 0..300 {
        let (pts, ci, cf, p_i, p_f) = scene(&mut rng);
        let rec = reconstruct_general(&k, &p_i, &p_f).unwrap();
        let [a, b, c] = rec.reference[0].map(|j| pts[j]);
        let truth = plane_truth(&ci, &cf, (b - a).cross(&(c - a)), a);
        let r_err = rotation_angle(
            &(rec.solution.rotation_goal_from_initial * truth.rotation_initial_from_goal()),
        );
        assert!(r_err < 1e-8, "trial {trial}: rotation error {r_err:e}");
        assert!(
            (rec.solution.normal_initial - truth.normal_initial).norm() < 1e-8,
            "trial {trial}"
        );
        assert!(
            (rec.solution.ts_goal_from_initial - truth.ts_goal_from_initial).norm()
                < 1e-8 * truth.ts_goal_from_initial.norm().max(1.0),
            "trial {trial}"
        );
        assert!(rec.rotation_disagreement_rad < 1e-8);
        assert_eq!(rec.motion, MotionKind::General);
        // Every point's scaled depth, triangulated with the solution.
        let d = (a.coords - ci.translation.vector).dot(&(ci.rotation * truth.normal_initial));
        let inv = ci.inverse();
        for (j, (x, z)) in pts.iter().zip(&rec.scaled_depths_initial).enumerate() {
            let z_true = (inv * x).z / d;
            assert!(
                (z - z_true).abs() < 1e-9 * z_true,
                "trial {trial}, point {j}: ζ {z} against {z_true}"
            );
        }
        for (p, c) in rec.reference.iter().zip(&rec.conditioning) {
            assert_eq!(*p, c.triple);
            assert!(c.rank_margin > CUBIC_RANK_TOL && c.null_separation < 1e-6);
        }
        if let Some(m) = rec.runner_up_disagreement_rad {
            margins.push(m);
        }
    }
    margins.sort_by(f64::total_cmp);
    eprintln!(
        "general SFM: {} scenes with two candidates; runner-up rotation disagreement min {:.3} rad, median {:.3} rad",
        margins.len(),
        margins.first().copied().unwrap_or(f64::NAN),
        margins.get(margins.len() / 2).copied().unwrap_or(f64::NAN)
    );
}

#[test]
fn no_parallax_and_bad_input_are_reported() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let k = k61();
    let (pts, ci, _, p_i, _) = scene(&mut rng);
    // Pure rotation: same centre, other orientation.
    let rot = crate::twoview::synthetic::look_at(
        ci.translation.vector,
        Vector3::new(0.03, -0.02, 0.0),
        0.3,
    );
    let p_r = project_all(&rot, &pts).expect("visible");
    assert_eq!(
        virtual_plane_homography(&p_i, &p_r, [0, 1, 2]),
        Err(TwoViewError::NoParallax)
    );
    assert!(matches!(
        reconstruct_general(&k, &p_i, &p_r),
        Err(TwoViewError::NoParallax)
    ));
    // Too few points, bad references, NaN.
    assert!(matches!(
        virtual_plane_homography(&p_i[..7], &p_i[..7], [0, 1, 2]),
        Err(TwoViewError::TooFewPoints {
            needed: 8,
            got: 7,
            ..
        })
    ));
    assert!(matches!(
        virtual_plane_homography(&p_i, &p_r, [0, 1, 1]),
        Err(TwoViewError::InvalidReference { .. })
    ));
    assert!(matches!(
        virtual_plane_homography(&p_i, &p_r, [0, 1, 99]),
        Err(TwoViewError::InvalidReference { .. })
    ));
    let mut bad = p_r.clone();
    bad[4].x = f64::INFINITY;
    assert_eq!(
        reconstruct_general(&k, &p_i, &bad),
        Err(TwoViewError::NonFinite {
            view: "goal",
            index: 4
        })
    );
}

/// Errors of one reconstruction against the truth: rotation (deg), translation
/// direction (deg), largest relative scaled-depth error (%).
fn errors(
    sol: &Decomposition,
    truth: &Decomposition,
    depths: &[f64],
    true_depths: &[f64],
) -> [f64; 3] {
    let r = rotation_angle(&(sol.rotation_goal_from_initial * truth.rotation_initial_from_goal()));
    let t = sol.ts_goal_from_initial.angle(&truth.ts_goal_from_initial);
    let z = depths
        .iter()
        .zip(true_depths)
        .map(|(a, b)| 100.0 * ((a - b) / b).abs())
        .fold(0.0, f64::max);
    [r.to_degrees(), t.to_degrees(), z]
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// 0.5 px of noise on 12 points, the general method against the planar one (DLT and an
/// auxiliary view) on a planar target of the same number of points seen from the same
/// kind of views (0.8–1.6 m, a 0.4 m target); the medians over 200 scenes are the
/// figures of docs/nonplanar.md. Measured (seed 31): general rotation
/// 7.07°, translation direction 7.76°, largest depth error 7.2 %, no failure; planar
/// 2.86°, 3.55°, 1.6 %, 2 failures. The bounds leave 50 % of room.
#[test]
fn with_half_a_pixel_of_noise_the_general_method_stays_within_its_measured_bounds() {
    use crate::twoview::synthetic::{noisy, random_planar_target};
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let k = k61();
    let sigma = 0.5;
    let n = 12;
    let (mut g_err, mut p_err): (Vec<[f64; 3]>, Vec<[f64; 3]>) = (Vec::new(), Vec::new());
    let mut failures = [0usize; 2];
    while g_err.len() + failures[0] < 200 {
        // The general target: 12 points in the 0.4 × 0.4 × 0.3 m box.
        let pts = box_points(&mut rng, n);
        let ci = random_view(&mut rng, (0.8, 1.6), 50.0);
        let cf = random_view(&mut rng, (0.8, 1.6), 50.0);
        let ca = random_view(&mut rng, (0.8, 1.6), 50.0);
        if (ci.translation.vector - cf.translation.vector).norm() < 0.1 {
            continue;
        }
        let planar = random_planar_target(&mut rng, n);
        let (Some(p_i), Some(p_f), Some(q_i), Some(q_f), Some(q_a)) = (
            project_all(&ci, &pts),
            project_all(&cf, &pts),
            project_all(&ci, &planar),
            project_all(&cf, &planar),
            project_all(&ca, &planar),
        ) else {
            continue;
        };
        let inv = ci.inverse();
        match reconstruct_general(
            &k,
            &noisy(&mut rng, &p_i, sigma),
            &noisy(&mut rng, &p_f, sigma),
        ) {
            Ok(rec) => {
                let [a, b, c] = rec.reference[0].map(|j| pts[j]);
                let truth = plane_truth(&ci, &cf, (b - a).cross(&(c - a)), a);
                let d =
                    (a.coords - ci.translation.vector).dot(&(ci.rotation * truth.normal_initial));
                let z: Vec<f64> = pts.iter().map(|x| (inv * x).z / d).collect();
                g_err.push(errors(
                    &rec.solution,
                    &truth,
                    &rec.scaled_depths_initial,
                    &z,
                ));
            }
            Err(_) => failures[0] += 1,
        }
        match crate::twoview::reconstruct_planar(
            &k,
            &noisy(&mut rng, &q_i, sigma),
            &noisy(&mut rng, &q_f, sigma),
            &noisy(&mut rng, &q_a, sigma),
        ) {
            Ok(rec) => {
                let truth = plane_truth(&ci, &cf, Vector3::z(), Point3::origin());
                let d = -ci
                    .translation
                    .vector
                    .dot(&(ci.rotation * truth.normal_initial));
                let z: Vec<f64> = planar.iter().map(|x| (inv * x).z / d).collect();
                p_err.push(errors(
                    &rec.solution,
                    &truth,
                    &rec.scaled_depths_initial,
                    &z,
                ));
            }
            Err(_) => failures[1] += 1,
        }
    }
    let med = |e: &[[f64; 3]], k: usize| median(&mut e.iter().map(|x| x[k]).collect::<Vec<_>>());
    let g = [med(&g_err, 0), med(&g_err, 1), med(&g_err, 2)];
    let p = [med(&p_err, 0), med(&p_err, 1), med(&p_err, 2)];
    eprintln!(
        "0.5 px, 12 points, medians over {} / {} scenes: general rotation {:.3}°, translation direction {:.3}°, depths {:.2} % ({} failed); planar {:.3}°, {:.3}°, {:.2} % ({} failed)",
        g_err.len(), p_err.len(), g[0], g[1], g[2], failures[0], p[0], p[1], p[2], failures[1]
    );
    for (what, value, bound) in [
        ("general rotation (deg)", g[0], GENERAL_BOUNDS[0]),
        (
            "general translation direction (deg)",
            g[1],
            GENERAL_BOUNDS[1],
        ),
        ("general scaled depths (%)", g[2], GENERAL_BOUNDS[2]),
    ] {
        assert!(value <= bound, "{what}: median {value:.3} above {bound}");
    }
    assert!(
        failures[0] <= 20,
        "{} of 200 general reconstructions failed",
        failures[0]
    );
}

/// Bounds of the medians of [`with_half_a_pixel_of_noise_the_general_method_stays_within_its_measured_bounds`].
const GENERAL_BOUNDS: [f64; 3] = [10.6, 11.6, 10.8];
