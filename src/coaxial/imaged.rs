//! The imaged geometry of two coaxial circles (thesis §5.1.2.1, Fig. 5.2, after
//! [CDBP05]): from the ellipses `C₁`, `C₂` the vanishing line `l_∞` of the planes
//! orthogonal to the axis, the imaged circular points `i`, `j`, the vanishing point
//! `v_∞`, the imaged symmetry axis `l_s`, and, with the imaged reference point `p_r`,
//! the imaged reference quadrangle `p_r, o₁, o₂, q_r` of (5.1)–(5.2).
//!
//! How `l_∞` is found (the thesis leaves it to "conditions of visibility"; see
//! `THESIS-ERRATA.md`): both circles pass through the circular points, so `i`, `j` are
//! two of the four intersections of `C₁` and `C₂`; the other two, `k`, `l`, are
//! exchanged by the harmonic homology of the configuration, so the line `k ∧ l` passes
//! through `v_∞`. The degenerate member `D = C₁ − λC₂ = l_∞ mᵀ + m l_∞ᵀ` of the pencil
//! made of two *real* lines therefore gives `l_∞` (one of its lines), `v_∞` (its vertex)
//! and `l_s = C₁ v_∞ = λ C₂ v_∞` (the polar of `v_∞`, the same for both conics because
//! `D v_∞ = 0`): all three from one member, so they stay exactly consistent under
//! noise. `l_∞` is the line of the pair that meets the ellipses in complex points; when
//! the ellipses do not intersect both lines do, and [`ImagedCandidates`] keeps both for
//! the caller to decide (by two-view calibration consistency, or with a known `ω`).

use nalgebra::{Matrix3, Vector2, Vector3};

use crate::geometry::conic::{
    centre, intersect_line, polar, real_line_pairs, ComplexPoint, LineConicIntersection,
};

/// The imaged target entities that do not depend on the reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisGeometry {
    /// `l_∞`, the vanishing line of the planes orthogonal to the axis (unit norm).
    pub vanishing_line: Vector3<f64>,
    /// `v_∞`, the vanishing point of the normal to the plane through the axis and the
    /// camera centre (unit norm).
    pub vanishing_point: Vector3<f64>,
    /// `l_s`, the imaged symmetry axis (unit norm).
    pub symmetry_axis: Vector3<f64>,
    /// `i`; `j` is its complex conjugate.
    pub circular_point: ComplexPoint,
    /// The pencil parameter of the degenerate member used.
    pub lambda: f64,
}

/// One or two candidate [`AxisGeometry`] of a pair of ellipses.
///
/// Conics in pixels are badly conditioned (entries from ~1e-6 to 1), so the pencil, the
/// intersections and the quadrangle are computed in conditioned coordinates
/// `x' = T x` (`T` a similarity centring the ellipses and scaling by their distance from
/// the image origin); the entities of [`AxisGeometry`] are mapped back to pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct ImagedCandidates {
    /// The ellipses `C₁`, `C₂` in pixels (unit Frobenius norm).
    pub conics: [Matrix3<f64>; 2],
    /// `T`, the conditioning similarity.
    pub conditioning: Matrix3<f64>,
    /// `T⁻ᵀ C_k T⁻¹` (unit Frobenius norm).
    pub conditioned: [Matrix3<f64>; 2],
    /// One candidate when the ellipses meet in two real points; two when they do not.
    pub candidates: Vec<AxisGeometry>,
}

/// The conditioning similarity of a set of ellipses (see [`ImagedCandidates`]): their
/// mean centre to the origin, scaled by its distance from the image origin (≈ the image
/// size).
pub fn conditioning_of(conics: &[Matrix3<f64>]) -> Matrix3<f64> {
    let (mut sum, mut count) = (Vector2::zeros(), 0usize);
    for x in conics.iter().filter_map(centre) {
        sum += x;
        count += 1;
    }
    if count == 0 {
        return Matrix3::identity();
    }
    let mean = sum / count as f64;
    let s = mean.norm().max(1.0);
    Matrix3::new(
        1.0 / s,
        0.0,
        -mean.x / s,
        0.0,
        1.0 / s,
        -mean.y / s,
        0.0,
        0.0,
        1.0,
    )
}

/// Why the imaged geometry could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImagedError {
    #[error("the pencil of the two ellipses has no degenerate member made of two real lines with a complex intersection (not the images of two coaxial circles)")]
    NoPencilMember,
    #[error("the imaged reference quadrangle is degenerate: {0}")]
    Degenerate(&'static str),
}

fn unit(v: Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n > 0.0 {
        v / n
    } else {
        v
    }
}

/// The candidates for `l_∞, v_∞, l_s, i` of the ellipses `c1`, `c2` (module doc).
pub fn axis_candidates(
    c1: &Matrix3<f64>,
    c2: &Matrix3<f64>,
) -> Result<ImagedCandidates, ImagedError> {
    let t = conditioning_of(&[*c1, *c2]);
    let t_inv = t.try_inverse().unwrap_or_else(Matrix3::identity);
    let cond = |c: &Matrix3<f64>| {
        let m = t_inv.transpose() * c * t_inv;
        let m = (m + m.transpose()) * 0.5;
        m / m.norm()
    };
    let (c1c, c2c) = (cond(c1), cond(c2));
    let mut candidates = Vec::new();
    for pair in real_line_pairs(&c1c, &c2c) {
        for line in pair.lines {
            if let LineConicIntersection::Complex(i) = intersect_line(&c1c, &line) {
                // Back to pixels: points x = T⁻¹x', lines l = Tᵀl'.
                let scale = (t_inv * i.re).norm().max(f64::MIN_POSITIVE);
                candidates.push(AxisGeometry {
                    vanishing_line: unit(t.transpose() * line),
                    vanishing_point: unit(t_inv * pair.vertex),
                    symmetry_axis: unit(t.transpose() * polar(&c1c, &pair.vertex)),
                    circular_point: ComplexPoint {
                        re: t_inv * i.re / scale,
                        im: t_inv * i.im / scale,
                    },
                    lambda: pair.lambda,
                });
            }
        }
    }
    if candidates.is_empty() {
        return Err(ImagedError::NoPencilMember);
    }
    // Noise can split a near-tangency into two members; keep the two best-separated.
    candidates.truncate(2);
    Ok(ImagedCandidates {
        conics: [c1 / c1.norm(), c2 / c2.norm()],
        conditioning: t,
        conditioned: [c1c, c2c],
        candidates,
    })
}

impl ImagedCandidates {
    /// The candidate whose circular point lies closest to the image of the absolute
    /// conic `omega` (`iᵀ ω i = 0`, (5.5)).
    pub fn select_with_iac(&self, omega: &Matrix3<f64>) -> &AxisGeometry {
        // ω in conditioned coordinates, where the residual is well scaled.
        let t_inv = self
            .conditioning
            .try_inverse()
            .unwrap_or_else(Matrix3::identity);
        let omega = t_inv.transpose() * omega * t_inv;
        let t = self.conditioning;
        let cond = |a: &AxisGeometry| ComplexPoint {
            re: t * a.circular_point.re,
            im: t * a.circular_point.im,
        };
        self.candidates
            .iter()
            .min_by(|a, b| {
                cond(a)
                    .relative_residual(&omega)
                    .total_cmp(&cond(b).relative_residual(&omega))
            })
            .expect("at least one candidate")
    }
}

/// The imaged reference quadrangle `[p_r, o₁, o₂, q_r]` of (5.6), homogeneous with the
/// third coordinate 1 (pixels).
pub type Quadrangle2 = [Vector3<f64>; 4];

/// Inhomogeneous pixels of a quadrangle.
pub fn quadrangle_pixels(q: &Quadrangle2) -> [Vector2<f64>; 4] {
    q.map(|x| Vector2::new(x.x / x.z, x.y / x.z))
}

fn dehomogenize(x: Vector3<f64>) -> Option<Vector3<f64>> {
    (x.z.abs() > f64::EPSILON * x.norm()).then(|| x / x.z)
}

/// Coefficients `(a, b)` of `x = a o + b v` in the least-squares sense: the position of
/// `x` on the line through `o` (third coordinate 1) and the vanishing point `v`. For a
/// point at `O + r d` in front of the camera, `b` has the sign of `r` times that of the
/// scale of `v` relative to `K R d` (the orientation test of `THESIS-ERRATA.md`).
fn line_coordinates(x: &Vector3<f64>, o: &Vector3<f64>, v: &Vector3<f64>) -> (f64, f64) {
    let a11 = o.dot(o);
    let a12 = o.dot(v);
    let a22 = v.dot(v);
    let (b1, b2) = (o.dot(x), v.dot(x));
    let det = a11 * a22 - a12 * a12;
    ((a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det)
}

/// The two points of the conic `c` on the line through `o` and `v`, in front of the
/// camera: the one on the same side as `sign_b` (see [`line_coordinates`]) first.
fn oriented_intersections(
    c: &Matrix3<f64>,
    o: &Vector3<f64>,
    v: &Vector3<f64>,
    sign_b: f64,
) -> Result<[Vector3<f64>; 2], ImagedError> {
    let line = o.cross(v);
    let LineConicIntersection::Real(pts) = intersect_line(c, &line) else {
        return Err(ImagedError::Degenerate(
            "the line through the centre misses the ellipse",
        ));
    };
    let p: Vec<Vector3<f64>> = pts.iter().filter_map(|x| dehomogenize(*x)).collect();
    if p.len() != 2 {
        return Err(ImagedError::Degenerate("a rim point is at infinity"));
    }
    let b0 = line_coordinates(&p[0], o, v).1;
    Ok(if b0 * sign_b > 0.0 {
        [p[0], p[1]]
    } else {
        [p[1], p[0]]
    })
}

/// The imaged target in one view: axis geometry and reference quadrangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImagedTarget {
    pub axis: AxisGeometry,
    /// `[p_r, o₁, o₂, q_r]`.
    pub quadrangle: Quadrangle2,
    /// `v_r` of (5.2) (unit norm; may be at infinity).
    pub reference_vanishing_point: Vector3<f64>,
    /// The quadrangle of the synthetic view (Fig. 5.3): `[p_v, o₁, o₂, q_v]` with `p_v`
    /// the antipode of `p_r` on `C₁` (`THESIS-ERRATA.md`).
    pub synthetic: Quadrangle2,
}

/// (5.1)–(5.2) and the fourth vertex: `o_k = C_k⁻¹ l_∞`; `v_r = (o₁ ∧ p_r) ∧ l_∞`;
/// `q_r` on `C₂ ∩ (o₂ ∧ v_r)`, chosen by orientation (the 3D directions `O₁→P_r` and
/// `O₂→Q_r` agree) rather than the printed "farthest from `v_r`", which returns the
/// antipode when `P_r` is on the far half of the circle (`THESIS-ERRATA.md`).
/// `p_r` is in pixels (it needs not lie exactly on `C₁`).
pub fn imaged_target(
    imaged: &ImagedCandidates,
    axis: &AxisGeometry,
    p_r: Vector2<f64>,
) -> Result<ImagedTarget, ImagedError> {
    let t = imaged.conditioning;
    let t_inv = t
        .try_inverse()
        .ok_or(ImagedError::Degenerate("singular conditioning"))?;
    let l = unit(t_inv.transpose() * axis.vanishing_line);
    quadrangle_in(&t, &t_inv, &imaged.conditioned, axis, &l, p_r)
}

/// (5.1)–(5.2) and `q_r` in the conditioned coordinates `x' = T x` of the conics
/// `conics` (conditioned), for the line `l` (conditioned) of `axis`.
fn quadrangle_in(
    t: &Matrix3<f64>,
    t_inv: &Matrix3<f64>,
    conics: &[Matrix3<f64>; 2],
    axis: &AxisGeometry,
    l: &Vector3<f64>,
    p_r: Vector2<f64>,
) -> Result<ImagedTarget, ImagedError> {
    let (t, t_inv, l) = (*t, *t_inv, *l);
    let centre = |c: &Matrix3<f64>| -> Result<Vector3<f64>, ImagedError> {
        let inv = c
            .try_inverse()
            .ok_or(ImagedError::Degenerate("an ellipse is singular"))?;
        dehomogenize(inv * l).ok_or(ImagedError::Degenerate(
            "an imaged circle centre is at infinity",
        ))
    };
    let o1 = centre(&conics[0])?;
    let o2 = centre(&conics[1])?;
    let p = t * Vector3::new(p_r.x, p_r.y, 1.0);
    let v_r = unit(o1.cross(&p).cross(&l));
    if v_r.norm() == 0.0 {
        return Err(ImagedError::Degenerate(
            "the reference point coincides with the imaged centre",
        ));
    }
    let b_r = line_coordinates(&p, &o1, &v_r).1;
    let [q_r, q_v] = oriented_intersections(&conics[1], &o2, &v_r, b_r)?;
    let [_, p_v] = oriented_intersections(&conics[0], &o1, &v_r, b_r)?;
    let px = |x: Vector3<f64>| {
        let y = t_inv * x;
        y / y.z
    };
    Ok(ImagedTarget {
        axis: *axis,
        quadrangle: [px(p), px(o1), px(o2), px(q_r)],
        reference_vanishing_point: unit(t_inv * v_r),
        synthetic: [px(p_v), px(o1), px(o2), px(q_v)],
    })
}

/// `√(λ_min/λ_max)` of the quadratic part of an ellipse: its ratio of semi-axes, 1 for
/// a circle, 0 for a segment (the image of a circle from its own plane, a singular
/// plane of Fig. 5.5). 0 for a conic that is not an ellipse.
pub fn roundness(c: &Matrix3<f64>) -> f64 {
    let (a, b, d) = (c[(0, 0)], c[(0, 1)], c[(1, 1)]);
    let m = 0.5 * (a + d);
    let r = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    let (l1, l2) = (m - r, m + r);
    if l1 * l2 > 0.0 {
        (l1 / l2).abs().min((l2 / l1).abs()).sqrt()
    } else {
        0.0
    }
}

/// The imaged target with a known image of the absolute conic `omega` (on-line, `ω̂`
/// of the off-line stage), `l_∞` taken from one ellipse instead of the pencil of both.
///
/// The circular points `i`, `j` of the planes orthogonal to the axis lie on `ω` (5.5)
/// and on both imaged circles, so they are two of the four (complex) intersections of
/// `C_k` and `ω`. Those four form two conjugate pairs; the lines through them are the
/// pair of real lines of a degenerate member of the pencil `C_k − λω`, each meeting
/// `C_k` in complex points: the two candidates for `l_∞` (the two-fold ambiguity of
/// the pose of a circle seen by a calibrated camera). `C_k` is the rounder ellipse
/// ([`roundness`]): near the plane of a rim (Fig. 5.5) that rim's ellipse is thin and
/// its pencil with the other is nearly degenerate, while the other rim's plane is seen
/// well. The candidate is chosen by the other ellipse: its intersections with the
/// right `l_∞` lie on `ω` as well. Then `o_k = C_k⁻¹ l_∞` (5.1), `l_s = o₁ ∧ o₂`,
/// `v_∞ = ω⁻¹ l_s` (5.3) and the quadrangle as in [`imaged_target`].
pub fn imaged_target_with_iac(
    c1: &Matrix3<f64>,
    c2: &Matrix3<f64>,
    omega: &Matrix3<f64>,
    p_r: Vector2<f64>,
) -> Result<ImagedTarget, ImagedError> {
    let t = conditioning_of(&[*c1, *c2]);
    let t_inv = t
        .try_inverse()
        .ok_or(ImagedError::Degenerate("singular conditioning"))?;
    let cond = |c: &Matrix3<f64>| {
        let m = t_inv.transpose() * c * t_inv;
        let m = (m + m.transpose()) * 0.5;
        m / m.norm()
    };
    let conics = [cond(c1), cond(c2)];
    let w = cond(omega);
    let base = if roundness(&conics[0]) > roundness(&conics[1]) {
        0
    } else {
        1
    };
    let (cb, co) = (&conics[base], &conics[1 - base]);
    let mut best: Option<(f64, Vector3<f64>, ComplexPoint)> = None;
    for pair in real_line_pairs(cb, &w) {
        for line in pair.lines {
            let LineConicIntersection::Complex(i) = intersect_line(cb, &line) else {
                continue;
            };
            let score = match intersect_line(co, &line) {
                LineConicIntersection::Complex(k) => k.relative_residual(&w),
                LineConicIntersection::Real(_) => f64::INFINITY,
            };
            if best.is_none_or(|(s, _, _)| score < s) {
                best = Some((score, line, i));
            }
        }
    }
    let (_, l, i) = best.ok_or(ImagedError::NoPencilMember)?;
    let centre = |c: &Matrix3<f64>| c.try_inverse().map(|inv| inv * l);
    let (Some(o1), Some(o2)) = (centre(&conics[0]), centre(&conics[1])) else {
        return Err(ImagedError::Degenerate("an ellipse is singular"));
    };
    let l_s = o1.cross(&o2);
    let v = w
        .try_inverse()
        .ok_or(ImagedError::Degenerate("singular ω"))?
        * l_s;
    let scale = (t_inv * i.re).norm().max(f64::MIN_POSITIVE);
    let axis = AxisGeometry {
        vanishing_line: unit(t.transpose() * l),
        vanishing_point: unit(t_inv * v),
        symmetry_axis: unit(t.transpose() * l_s),
        circular_point: ComplexPoint {
            re: t_inv * i.re / scale,
            im: t_inv * i.im / scale,
        },
        lambda: 0.0,
    };
    quadrangle_in(&t, &t_inv, &conics, &axis, &unit(l), p_r)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::coaxial::target::{Circle, CoaxialTarget};
    use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    pub fn k62() -> Matrix3<f64> {
        Matrix3::new(468.2, 1.0, 310.0, 0.0, 427.2, 230.0, 0.0, 0.0, 1.0)
    }

    pub fn vase() -> CoaxialTarget {
        CoaxialTarget {
            circles: [
                Circle {
                    radius: 0.06,
                    height: 0.25,
                },
                Circle {
                    radius: 0.09,
                    height: 0.0,
                },
            ],
            reference_azimuth: 0.4,
        }
    }

    /// A camera at `eye` (in T) looking at `at`, rolled by `roll` about its optical axis.
    pub fn look_at(eye: Vector3<f64>, at: Vector3<f64>, roll: f64) -> Isometry3<f64> {
        let z = (at - eye).normalize();
        let up = if z.z.abs() < 0.95 {
            Vector3::z()
        } else {
            Vector3::x()
        };
        let x = up.cross(&z).normalize();
        let y = z.cross(&x);
        let r = nalgebra::Matrix3::from_columns(&[x, y, z]);
        let rot =
            UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r))
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
        Isometry3::from_parts(Translation3::from(eye), rot)
    }

    /// A random view of the vase from distance 0.6–1.5 m, elevation −40…70°, looking
    /// near the middle of the axis.
    pub fn random_view(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
        let d = rng.random_range(0.6..1.5);
        let az = rng.random_range(0.0..std::f64::consts::TAU);
        let el = rng.random_range(-40f64..70.0).to_radians();
        let eye = Vector3::new(
            d * el.cos() * az.cos(),
            d * el.cos() * az.sin(),
            0.12 + d * el.sin(),
        );
        let at = Vector3::new(
            rng.random_range(-0.03..0.03),
            rng.random_range(-0.03..0.03),
            rng.random_range(0.05..0.2),
        );
        look_at(eye, at, rng.random_range(-0.5..0.5))
    }

    pub fn project(k: &Matrix3<f64>, tfc: &Isometry3<f64>, p: &Point3<f64>) -> Vector3<f64> {
        let q = k * (tfc.inverse() * p).coords;
        q / q.z
    }

    fn same_line(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        a.normalize().cross(&b.normalize()).norm()
    }

    /// Every construction against the analytic projection of the 3D entities.
    #[test]
    fn constructions_match_the_analytic_projections() {
        let k = k62();
        let t = vase();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut two = 0;
        for _ in 0..300 {
            let tfc = random_view(&mut rng);
            let c1 = t.circles[0].image(&k, &tfc).unwrap();
            let c2 = t.circles[1].image(&k, &tfc).unwrap();
            let cand = axis_candidates(&c1, &c2).unwrap();
            two += (cand.candidates.len() == 2) as usize;
            let cft = tfc.inverse();
            let r = cft.rotation.to_rotation_matrix().into_inner();
            // True l_∞ = K⁻ᵀ r₃; true i = K (r₁ + i r₂).
            let l_true = k.try_inverse().unwrap().transpose() * r.column(2);
            let omega = (k * k.transpose()).try_inverse().unwrap();
            let a = cand.select_with_iac(&omega);
            assert!(same_line(&a.vanishing_line, &l_true) < 1e-9);
            // iᵀωi = 0 checked in normalized coordinates (K⁻¹i on the unit conic).
            let k_inv = k.try_inverse().unwrap();
            let i_n = ComplexPoint {
                re: k_inv * a.circular_point.re,
                im: k_inv * a.circular_point.im,
            };
            assert!(i_n.relative_residual(&Matrix3::identity()) < 1e-9);
            let i_true = ComplexPoint {
                re: k * r.column(0),
                im: k * r.column(1),
            };
            assert!(i_true.relative_residual(&c1) < 1e-9 && i_true.relative_residual(&c2) < 1e-9);
            // l_s: the image of the axis; v_∞: vanishing point of the normal of the
            // plane through the axis and the camera centre.
            let a0 = project(&k, &tfc, &Point3::new(0.0, 0.0, 0.0));
            let a1 = project(&k, &tfc, &Point3::new(0.0, 0.0, 1.0));
            assert!(same_line(&a.symmetry_axis, &a0.cross(&a1)) < 1e-8);
            let c = tfc.translation.vector;
            let n = Vector3::z().cross(&c);
            let v_true = k * r * n;
            assert!(same_line(&a.vanishing_point, &v_true) < 1e-8);
            // (5.3) with the true ω.
            assert!(same_line(&a.symmetry_axis, &(omega * a.vanishing_point)) < 1e-8);
            // The quadrangle.
            let p_r = project(&k, &tfc, &t.reference_point());
            let img = imaged_target(&cand, a, Vector2::new(p_r.x, p_r.y)).unwrap();
            let truth = t.quadrangle().map(|p| project(&k, &tfc, &p));
            for (x, y) in img.quadrangle.iter().zip(&truth) {
                assert!((x - y).norm() < 1e-7, "{x} vs {y}");
            }
            let syn = t
                .quadrangle_at(t.reference_azimuth + std::f64::consts::PI)
                .map(|p| project(&k, &tfc, &p));
            for (x, y) in img.synthetic.iter().zip(&syn) {
                assert!((x - y).norm() < 1e-7, "{x} vs {y}");
            }
            let dir = t.quadrangle()[0] - t.quadrangle()[1];
            assert!(same_line(&img.reference_vanishing_point, &(k * r * dir)) < 1e-8);
            // l_∞ from the rounder ellipse and the true ω: the same entities.
            let w = imaged_target_with_iac(&c1, &c2, &omega, Vector2::new(p_r.x, p_r.y)).unwrap();
            assert!(same_line(&w.axis.vanishing_line, &l_true) < 1e-8);
            assert!(same_line(&w.axis.symmetry_axis, &a0.cross(&a1)) < 1e-7);
            assert!(same_line(&w.axis.vanishing_point, &v_true) < 1e-7);
            for (x, y) in w.quadrangle.iter().zip(&truth) {
                assert!((x - y).norm() < 1e-6, "{x} vs {y}");
            }
        }
        // Both cases of the pencil occur in this sample.
        assert!(two > 10 && two < 290, "{two}");
    }

    /// The printed rule for q_r ("the intersection farthest from v_r") fails when P_r is
    /// on the far half of the circle; the orientation test does not.
    #[test]
    fn farthest_from_v_r_rule_fails_on_the_far_side() {
        let k = k62();
        let mut t = vase();
        let tfc = look_at(
            Vector3::new(1.0, 0.0, 0.6),
            Vector3::new(0.0, 0.0, 0.12),
            0.0,
        );
        let mut failures = 0;
        for a in 0..36 {
            t.reference_azimuth = a as f64 * 10f64.to_radians() + 0.05;
            let c1 = t.circles[0].image(&k, &tfc).unwrap();
            let c2 = t.circles[1].image(&k, &tfc).unwrap();
            let cand = axis_candidates(&c1, &c2).unwrap();
            let omega = (k * k.transpose()).try_inverse().unwrap();
            let p_r = project(&k, &tfc, &t.reference_point());
            let img = imaged_target(
                &cand,
                cand.select_with_iac(&omega),
                Vector2::new(p_r.x, p_r.y),
            )
            .unwrap();
            let q_true = project(&k, &tfc, &t.quadrangle()[3]);
            assert!((img.quadrangle[3] - q_true).norm() < 1e-7);
            // Printed rule.
            let v = img.reference_vanishing_point;
            let d = |x: &Vector3<f64>| {
                if v.z.abs() < 1e-12 {
                    // v at infinity: "farthest" along the direction.
                    -x.dot(&Vector3::new(v.x, v.y, 0.0))
                } else {
                    (x - v / v.z).norm()
                }
            };
            let printed = if d(&img.quadrangle[3]) > d(&img.synthetic[3]) {
                img.quadrangle[3]
            } else {
                img.synthetic[3]
            };
            failures += ((printed - q_true).norm() > 1e-3) as usize;
        }
        assert!(
            failures > 5,
            "the printed rule failed {failures} times of 36"
        );
    }
}
