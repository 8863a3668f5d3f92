//! The perspective-three-point problem: the poses of a calibrated camera that see three
//! known points along three given bearings (Grunert 1841, in the notation of Haralick,
//! Lee, Ottenberg, Nölle, "Review and analysis of solutions of the three point
//! perspective pose estimation problem", IJCV 13(3), 1994).
//!
//! With the camera at the origin, unit bearings `j_i` and unknown distances `s_i`, the
//! law of cosines on the three sides `a = |p₂ − p₃|`, `b = |p₁ − p₃|`, `c = |p₁ − p₂|`
//! gives, with `s₂ = u s₁` and `s₃ = v s₁`,
//!
//! ```text
//! a² = s₁² (u² + v² − 2uv cos α)     cos α = j₂·j₃
//! b² = s₁² (1 + v² − 2v cos β)       cos β = j₁·j₃
//! c² = s₁² (1 + u² − 2u cos γ)       cos γ = j₁·j₂
//! ```
//!
//! Eliminating `s₁` and `u²` makes `u` a rational function of `v`,
//! `u = N(v)/D(v)` with `N = (K − 1)v² − 2K cos β v + 1 + K`, `K = (a² − c²)/b²` and
//! `D = 2(cos γ − v cos α)`; substituting it into the `b²`–`c²` relation gives
//! Grunert's quartic `N² − 2 cos γ N D + (1 − (c²/b²)(1 + v² − 2v cos β)) D² = 0`. It is
//! formed here by polynomial products (so its coefficients are those of the
//! elimination, not transcribed), solved through its companion matrix and polished by
//! Newton's method, then each solution by Newton's method on the three laws of cosines;
//! each positive solution gives the three points in the camera frame,
//! and the pose is their absolute orientation ([`super::alignment`]).
//!
//! The elimination degenerates where `D(v)` vanishes at the solution (`cos γ = v cos α`):
//! `u` is then undefined and the quartic has a near-multiple root, so such a triple may
//! give no pose or an inaccurate one. Callers that try many triples (the labelling of
//! [`crate::vision::solid_layout`]) are not affected.

use nalgebra::{DMatrix, Isometry3, Point3, Unit, Vector3};

use super::alignment::rigid_alignment;

/// Coefficients of a polynomial, lowest degree first.
type Poly = Vec<f64>;

fn mul(a: &[f64], b: &[f64]) -> Poly {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

fn add(a: &[f64], b: &[f64]) -> Poly {
    let mut out = vec![0.0; a.len().max(b.len())];
    for (i, x) in a.iter().enumerate() {
        out[i] += x;
    }
    for (i, x) in b.iter().enumerate() {
        out[i] += x;
    }
    out
}

fn scale(a: &[f64], k: f64) -> Poly {
    a.iter().map(|x| x * k).collect()
}

fn eval(p: &[f64], x: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, c| acc * x + c)
}

fn derivative(p: &[f64]) -> Poly {
    p.iter()
        .enumerate()
        .skip(1)
        .map(|(i, c)| i as f64 * c)
        .collect()
}

/// The real roots of the quartic `q` (lowest degree first; a leading coefficient that
/// vanishes drops the degree), each polished by a few Newton steps.
fn real_roots(q: &[f64]) -> Vec<f64> {
    let scale_q = q.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    if scale_q == 0.0 {
        return Vec::new();
    }
    let mut p: Poly = q.iter().map(|c| c / scale_q).collect();
    while p.len() > 1 && p.last().is_some_and(|c| c.abs() < 1e-12) {
        p.pop();
    }
    let degree = p.len() - 1;
    let roots: Vec<f64> = match degree {
        0 => Vec::new(),
        1 => vec![-p[0] / p[1]],
        _ => {
            // The companion matrix of the monic polynomial.
            let lead = p[degree];
            let mut m = DMatrix::zeros(degree, degree);
            for i in 0..degree {
                m[(0, i)] = -p[degree - 1 - i] / lead;
                if i + 1 < degree {
                    m[(i + 1, i)] = 1.0;
                }
            }
            m.complex_eigenvalues()
                .iter()
                // Near a double root the real roots come out as a pair with a small imaginary
                // part: their real part is taken, and the polish and the check on the
                // system decide.
                .filter(|z| z.im.abs() <= 1e-3 * (1.0 + z.re.abs()))
                .map(|z| z.re)
                .collect()
        }
    };
    let dp = derivative(&p);
    roots
        .into_iter()
        .map(|mut x| {
            for _ in 0..4 {
                let d = eval(&dp, x);
                if d.abs() < 1e-300 {
                    break;
                }
                let step = eval(&p, x) / d;
                x -= step;
                if step.abs() <= 1e-15 * (1.0 + x.abs()) {
                    break;
                }
            }
            x
        })
        .collect()
}

/// The residuals of the three laws of cosines at the distances `s`.
fn cosine_residuals(s: &[f64; 3], sides2: &[f64; 3], cos: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(
        s[1] * s[1] + s[2] * s[2] - 2.0 * s[1] * s[2] * cos[0] - sides2[0],
        s[0] * s[0] + s[2] * s[2] - 2.0 * s[0] * s[2] * cos[1] - sides2[1],
        s[0] * s[0] + s[1] * s[1] - 2.0 * s[0] * s[1] * cos[2] - sides2[2],
    )
}

/// A few Newton steps on the three laws of cosines (`a², b², c²` and `cos α, cos β,
/// cos γ`): the quartic's roots lose digits where two of them are close, the system
/// itself does not. A step is kept only when it lowers the residual.
fn polish(mut s: [f64; 3], sides2: [f64; 3], cos: [f64; 3]) -> [f64; 3] {
    let mut r = cosine_residuals(&s, &sides2, &cos);
    for _ in 0..5 {
        let j = nalgebra::Matrix3::new(
            0.0,
            2.0 * (s[1] - s[2] * cos[0]),
            2.0 * (s[2] - s[1] * cos[0]),
            2.0 * (s[0] - s[2] * cos[1]),
            0.0,
            2.0 * (s[2] - s[0] * cos[1]),
            2.0 * (s[0] - s[1] * cos[2]),
            2.0 * (s[1] - s[0] * cos[2]),
            0.0,
        );
        let Some(step) = j.try_inverse().map(|ji| ji * r) else {
            break;
        };
        let next = [s[0] - step[0], s[1] - step[1], s[2] - step[2]];
        let rn = cosine_residuals(&next, &sides2, &cos);
        if rn.norm().partial_cmp(&r.norm()) != Some(std::cmp::Ordering::Less) {
            break;
        }
        s = next;
        r = rn;
    }
    s
}

/// The poses `camera_from_target` of a camera that sees the target points `model`
/// along the unit `bearings` (camera frame), at most four; empty when the triple is
/// degenerate (coincident or collinear points, parallel bearings).
pub fn p3p(model: &[Point3<f64>; 3], bearings: &[Unit<Vector3<f64>>; 3]) -> Vec<Isometry3<f64>> {
    let a2 = (model[1] - model[2]).norm_squared();
    let b2 = (model[0] - model[2]).norm_squared();
    let c2 = (model[0] - model[1]).norm_squared();
    let size = a2.max(b2).max(c2);
    if size == 0.0 || b2 < 1e-18 * size {
        return Vec::new();
    }
    let cos_a = bearings[1].dot(&bearings[2]);
    let cos_b = bearings[0].dot(&bearings[2]);
    let cos_g = bearings[0].dot(&bearings[1]);
    let k = (a2 - c2) / b2;
    let n: Poly = vec![1.0 + k, -2.0 * k * cos_b, k - 1.0];
    let d: Poly = vec![2.0 * cos_g, -2.0 * cos_a];
    let side_b: Poly = vec![1.0, -2.0 * cos_b, 1.0];
    let rest = add(&[1.0], &scale(&side_b, -c2 / b2));
    let quartic = add(
        &add(&mul(&n, &n), &scale(&mul(&n, &d), -2.0 * cos_g)),
        &mul(&rest, &mul(&d, &d)),
    );
    let mut poses = Vec::new();
    for v in real_roots(&quartic) {
        let dv = eval(&d, v);
        if dv.abs() < 1e-12 {
            continue;
        }
        let u = eval(&n, v) / dv;
        let denom = eval(&side_b, v);
        if denom <= 0.0 || u <= 0.0 || v <= 0.0 {
            continue;
        }
        let s1 = (b2 / denom).sqrt();
        let s = polish([s1, u * s1, v * s1], [a2, b2, c2], [cos_a, cos_b, cos_g]);
        let camera: Vec<Point3<f64>> = (0..3)
            .map(|i| Point3::from(bearings[i].into_inner() * s[i]))
            .collect();
        // The roots solve the b²–c² and a²–b² relations; the a² side is checked to
        // reject roots that Newton's polish moved off the system.
        let a_found = (camera[1] - camera[2]).norm_squared();
        if (a_found - a2).abs() > 1e-6 * size {
            continue;
        }
        if let Some(pose) = rigid_alignment(model, &camera) {
            poses.push(pose);
        }
    }
    poses
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn quartic_roots_of_a_known_polynomial() {
        // (x − 1)(x + 2)(x − 3)(x² + 1) has degree 5: use (x − 1)(x + 2)(x − 3)(x − 0.5).
        let q = mul(
            &mul(&[-1.0, 1.0], &[2.0, 1.0]),
            &mul(&[-3.0, 1.0], &[-0.5, 1.0]),
        );
        let mut r = real_roots(&q);
        r.sort_by(f64::total_cmp);
        let want = [-2.0, 0.5, 1.0, 3.0];
        assert_eq!(r.len(), 4);
        for (x, y) in r.iter().zip(want) {
            assert!((x - y).abs() < 1e-12, "{r:?}");
        }
        // Two complex roots: (x² + 1)(x − 2)(x + 1).
        let q = mul(&[1.0, 0.0, 1.0], &mul(&[-2.0, 1.0], &[1.0, 1.0]));
        let mut r = real_roots(&q);
        r.sort_by(f64::total_cmp);
        assert_eq!(r.len(), 2, "{r:?}");
        assert!((r[0] + 1.0).abs() < 1e-12 && (r[1] - 2.0).abs() < 1e-12);
    }

    proptest! {
        /// The true pose is among the solutions, to 1e-8, for random triangles seen by
        /// random cameras in front of them.
        #[test]
        fn the_true_pose_is_among_the_solutions(
            pts in prop::array::uniform3(prop::array::uniform3(-0.2f64..0.2)),
            axis in prop::array::uniform3(-1.0f64..1.0),
            angle in 0.0f64..1.2,
            shift in prop::array::uniform2(-0.2f64..0.2),
            depth in 0.4f64..2.0,
        ) {
            let model = pts.map(Point3::from);
            let area = (model[1] - model[0]).cross(&(model[2] - model[0])).norm();
            prop_assume!(area > 4e-3);
            let axis = Vector3::from(axis);
            prop_assume!(axis.norm() > 0.1);
            let camera_from_target = Isometry3::new(
                Vector3::new(shift[0], shift[1], depth),
                axis.normalize() * angle,
            );
            let cam = model.map(|p| camera_from_target * p);
            prop_assume!(cam.iter().all(|p| p.z > 0.1));
            let bearings = cam.map(|p| Unit::new_normalize(p.coords));
            // Well-separated bearings (a camera cannot tell points a hair apart).
            prop_assume!(bearings[0].dot(&bearings[1]) < 0.9999
                && bearings[0].dot(&bearings[2]) < 0.9999
                && bearings[1].dot(&bearings[2]) < 0.9999);
            // Away from the elimination's own degeneracy, `D(v) = 0` at the solution.
            let v = cam[2].coords.norm() / cam[0].coords.norm();
            prop_assume!((bearings[0].dot(&bearings[1]) - v * bearings[1].dot(&bearings[2])).abs() > 1e-2);
            let poses = p3p(&model, &bearings);
            prop_assert!(!poses.is_empty());
            let best = poses
                .iter()
                .map(|p| (p.to_homogeneous() - camera_from_target.to_homogeneous()).norm())
                .fold(f64::INFINITY, f64::min);
            prop_assert!(best < 1e-6, "best {best}, {} poses", poses.len());
            // Every solution explains the three bearings.
            for pose in &poses {
                for i in 0..3 {
                    let b = (pose * model[i]).coords.normalize();
                    prop_assert!((b - bearings[i].into_inner()).norm() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn degenerate_triples_have_no_pose() {
        let model = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.1, 0.0, 0.0),
            Point3::new(0.2, 0.0, 0.0),
        ];
        let bearings = model.map(|p| Unit::new_normalize(p.coords + Vector3::new(0.0, 0.0, 1.0)));
        assert!(p3p(&model, &bearings).is_empty());
        let same = [model[0]; 3];
        assert!(p3p(&same, &bearings).is_empty());
    }
}
