//! Maximum-likelihood refinement of the off-line stage (an addition to thesis
//! §5.1.2.2–5.1.2.3, see `docs/thesis-errata.md`).
//!
//! The linear constructions of the thesis — the pencil of `C₁`, `C₂` for `l_∞`,
//! `v_∞`, `l_s`, `i`, `j` ([CDBP05]); `ω` from (5.3)–(5.5); the quadrangle from (5.1)–(5.2);
//! the homography (5.6) and its decomposition (5.7) — weight every view alike. When a
//! view is close to the plane of a rim (a singular plane of Fig. 5.5) that rim images
//! as a thin ellipse, the degenerate member of the pencil and the intersection
//! `v_r = (o₁ ∧ p_r) ∧ l_∞` of two almost parallel lines amplify the pixel noise, and
//! the whole chain inherits it (with the linear chain alone: `l_∞` 4–10° off at
//! σ = 0.2 px, the goal reconstructed on the wrong side of `π₁`).
//!
//! The two views have, together, 19 unknowns: `K` (5 parameters of (2.26)), the shape
//! of the target up to scale (`r₁/r₂` and the height `h₁/r₂` of `C₁` above `C₂`; `P_r`
//! at azimuth 0 fixes the rotation about the axis) and the two camera poses (6 each).
//! Starting from the linear solution, Levenberg–Marquardt minimises the sum of the
//! squared first-order geometric (Sampson) distances of every measured rim point to the
//! projected circle (`C = G⁻ᵀ diag(1, 1, −r²) G⁻¹`, `G = K [r₁ r₂ h r₃ + t]`) plus the
//! reprojection error of `P_r`: the maximum-likelihood estimate under the isotropic
//! Gaussian pixel noise of the sensor. Each measurement then weighs by what it says:
//! a thin ellipse fixes its plane's elevation poorly and the pose follows from the
//! well-conditioned rim and the shape seen in the other view.

use nalgebra::{
    Isometry3, Matrix3, Point3, SMatrix, SVector, Translation3, UnitQuaternion, Vector2, Vector3,
};

use super::calibration::{intrinsics_from_iac, SelfCalibration};
use super::imaged::{AxisGeometry, ImagedTarget};
use super::reconstruction::{reconstruct_quadrangles, CoaxialReconstruction};
use crate::geometry::conic::{
    circle_image, fit_conic_direct, sampson, sampson_gradient, ComplexPoint, Conic,
};
use crate::geometry::Intrinsics;
use crate::twoview::PlanarOptions;

/// Number of unknowns.
const NP: usize = 19;
type Params = SVector<f64, NP>;

/// Iteration cap of each stage of Levenberg–Marquardt. Two views leave the likelihood
/// flat along the focal length and the principal point, and a noisy refinement can creep
/// along that valley for long: at 60 (the first cap) the Fig. 6.18 sweep lost 273 of
/// the 1000 trials at σ = 1 px, at 200 it loses 229 (8 instead of 25 with the prior on
/// the principal point), for 12 % more time (docs/sweeps.md).
pub const MAX_ITERATIONS: usize = 200;

/// Levenberg–Marquardt stops when a step lowers the cost by less than this fraction of
/// it (1e-10 takes the Fig. 6.18 sweep 30 % longer with the cap of 200, with no
/// difference in its figures).
pub const MIN_RELATIVE_GAIN: f64 = 1e-8;

/// The measurements of one view: the rim points of `C₁`, `C₂` and `p_r` (pixels).
#[derive(Debug, Clone, Copy)]
pub struct ViewData<'a> {
    pub rims: [&'a [Vector2<f64>]; 2],
    pub reference: Vector2<f64>,
}

/// A Gaussian prior on the principal point `(c_x, c_y)` of `K̂` (an addition to the
/// thesis, whose (5.3)–(5.5) take all five parameters from the two views alone). Two
/// views of a solid of revolution fix the principal point poorly along the image
/// direction of the axis: near a singular plane (the shipped goal view is 5.4° above
/// `π₁`), at σ = 1 px, 83 of the 84 of 300 Fig. 6.18 trials that lost the features or
/// diverged had `ĉ_y` more than 20 % off, half of them more than 53 % (`docs/sweeps.md`,
/// "A prior on the principal point"). The prior says what is known of any camera
/// before calibration: its principal point lies near the image centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrincipalPointPrior {
    /// The prior mean (px): the image centre.
    pub centre: Vector2<f64>,
    /// Its standard deviation (px).
    pub sigma_px: f64,
}

impl PrincipalPointPrior {
    /// The prior centred on the centre of a `width × height` image (pixel centres at
    /// integer coordinates, ARCHITECTURE.md).
    pub fn image_centre(width: u32, height: u32, sigma_px: f64) -> Self {
        Self {
            centre: Vector2::new(0.5 * (width as f64 - 1.0), 0.5 * (height as f64 - 1.0)),
            sigma_px,
        }
    }
}

/// What the refinement fits: the two views' measurements and, optionally, the prior on
/// the principal point.
#[derive(Debug, Clone, Copy)]
pub struct Observations<'a> {
    pub views: [ViewData<'a>; 2],
    /// The prior's centre and the weight `σ̂ / σ_pp` of its two residuals, `σ̂` the
    /// pixel noise as the rims' own ellipse fits show it ([`noise_estimate`]): the
    /// residuals are unweighted pixels, so the maximum a posteriori cost
    /// `Σ rᵢ² / σ² + ‖c − c₀‖² / σ_pp²` is `σ²` times `Σ rᵢ² + (σ / σ_pp)² ‖c − c₀‖²`.
    /// Noise-free views give a zero weight: the prior cannot bias an exact `K̂`.
    prior: Option<(Vector2<f64>, f64)>,
}

impl<'a> Observations<'a> {
    pub fn new(views: [ViewData<'a>; 2], prior: Option<PrincipalPointPrior>) -> Self {
        let prior = prior.and_then(|p| {
            let weight = noise_estimate(&views)? / p.sigma_px;
            weight.is_finite().then_some((p.centre, weight))
        });
        Self { views, prior }
    }

    /// Number of residuals.
    fn len(&self) -> usize {
        let rims: usize = self
            .views
            .iter()
            .map(|d| d.rims[0].len() + d.rims[1].len() + 2)
            .sum();
        rims + if self.prior.is_some() { 2 } else { 0 }
    }
}

/// The two-view model of the target: `K`, the shape in the frame `T'` (axis `z`, `O₂`
/// at the origin, `P_r` on the `x` axis) up to scale, and the camera poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoaxialModel {
    pub intrinsics: Intrinsics,
    /// `[r₁, r₂]`.
    pub radii: [f64; 2],
    /// Height of `O₁` above `O₂` along `z`.
    pub height: f64,
    /// `camera_from_target` of the initial and goal views.
    pub camera_from_target: [Isometry3<f64>; 2],
}

/// The result of [`refine`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refinement {
    pub model: CoaxialModel,
    /// RMS of the residuals (px; with the prior's two when there is one) before and after.
    pub rms_initial_px: f64,
    pub rms_px: f64,
    pub iterations: usize,
}

impl CoaxialModel {
    /// `P_r, O₁, O₂, Q_r` (and, for `azimuth = π`, the synthetic `P_v, O₁, O₂, Q_v`) in `T'`.
    pub fn quadrangle(&self, azimuth: f64) -> [Point3<f64>; 4] {
        let (c, s) = (azimuth.cos(), azimuth.sin());
        let [r1, r2] = self.radii;
        [
            Point3::new(r1 * c, r1 * s, self.height),
            Point3::new(0.0, 0.0, self.height),
            Point3::origin(),
            Point3::new(r2 * c, r2 * s, 0.0),
        ]
    }

    fn project(&self, view: usize, x: &Point3<f64>) -> Vector3<f64> {
        let p = self.intrinsics.matrix() * (self.camera_from_target[view] * x).coords;
        p / p.z
    }

    /// The imaged target of view `view` as predicted by the model: the quadrangle and
    /// the synthetic one projected; `l_∞ = K⁻ᵀ r₃`, `i = K (r₁ + i r₂)`, `l_s = o₁ ∧ o₂`,
    /// `v_∞ = K R (z ∧ c)` (`c` the camera centre in `T'`), `v_r = K r₁`.
    pub fn imaged(&self, view: usize) -> ImagedTarget {
        let k = self.intrinsics.matrix();
        let cft = self.camera_from_target[view];
        let r = cft.rotation.to_rotation_matrix().into_inner();
        let q = self.quadrangle(0.0).map(|x| self.project(view, &x));
        let s = self
            .quadrangle(std::f64::consts::PI)
            .map(|x| self.project(view, &x));
        let c = cft.inverse().translation.vector;
        let unit = |v: Vector3<f64>| v / v.norm().max(f64::MIN_POSITIVE);
        let k_inv_t = self.intrinsics.inverse().transpose();
        let re = k * r.column(0);
        let scale = re.norm().max(f64::MIN_POSITIVE);
        ImagedTarget {
            axis: AxisGeometry {
                vanishing_line: unit(k_inv_t * r.column(2)),
                vanishing_point: unit(k * r * Vector3::z().cross(&c)),
                symmetry_axis: unit(q[1].cross(&q[2])),
                circular_point: ComplexPoint {
                    re: re / scale,
                    im: k * r.column(1) / scale,
                },
                lambda: 0.0,
            },
            quadrangle: q,
            reference_vanishing_point: unit(re),
            synthetic: s,
        }
    }

    /// `x` applied to the model: `K += x[0..5]`, `r₁ += x[5]`, `h += x[6]`, and for
    /// each view `R ← exp([x_ω]×) R`, `t += x_t`.
    fn apply(&self, x: &Params) -> Self {
        let k = self.intrinsics;
        let mut out = *self;
        out.intrinsics = Intrinsics {
            fx: k.fx + x[0],
            fy: k.fy + x[1],
            skew: k.skew + x[2],
            cx: k.cx + x[3],
            cy: k.cy + x[4],
        };
        out.radii[0] += x[5];
        out.height += x[6];
        for v in 0..2 {
            let o = 7 + 6 * v;
            let w = Vector3::new(x[o], x[o + 1], x[o + 2]);
            let t = Vector3::new(x[o + 3], x[o + 4], x[o + 5]);
            let p = self.camera_from_target[v];
            out.camera_from_target[v] = Isometry3::from_parts(
                Translation3::from(p.translation.vector + t),
                UnitQuaternion::from_scaled_axis(w) * p.rotation,
            );
        }
        out
    }

    /// The image of rim `rim` in view `view` ([`circle_image`]: `C = G⁻ᵀ diag(1, 1, −r²) G⁻¹`,
    /// `G = K [r₁ r₂ (h r₃ + t)]`, unit Frobenius norm); `None` when `G` is singular (a
    /// camera in the rim's plane).
    fn rim_conic(&self, k: &Matrix3<f64>, view: usize, rim: usize) -> Option<Matrix3<f64>> {
        let h = if rim == 0 { self.height } else { 0.0 };
        circle_image(
            k,
            &self.camera_from_target[view],
            &Vector3::new(0.0, 0.0, h),
            self.radii[rim],
        )
    }

    /// The images `C₁`, `C₂` of the two circles in view `view` and the image of `P_r`
    /// (pixels), as the model predicts them: the view de-noised by everything both views
    /// say. `None` when a camera lies in a rim's plane.
    pub fn view_image(&self, view: usize) -> Option<([Matrix3<f64>; 2], Vector2<f64>)> {
        let k = self.intrinsics.matrix();
        let conics = [self.rim_conic(&k, view, 0)?, self.rim_conic(&k, view, 1)?];
        let p = self.project(view, &self.quadrangle(0.0)[0]);
        p.iter()
            .all(|x| x.is_finite())
            .then(|| (conics, Vector2::new(p.x, p.y)))
    }

    /// The residuals (px): Sampson distances of the rim points, then the two
    /// coordinates of the reprojection error of `p_r`, view after view, then the two of
    /// the prior on the principal point when there is one. `false` when a circle's
    /// homography is singular (a camera in a rim plane).
    fn residuals(&self, data: &Observations, out: &mut Vec<f64>) -> bool {
        out.clear();
        let k = self.intrinsics.matrix();
        let pr = self.quadrangle(0.0)[0];
        for (v, d) in data.views.iter().enumerate() {
            for (rim, pts) in d.rims.iter().enumerate() {
                let Some(c) = self.rim_conic(&k, v, rim) else {
                    return false;
                };
                out.extend(pts.iter().map(|p| sampson(&c, p)));
            }
            let p = self.project(v, &pr);
            out.push(p.x - d.reference.x);
            out.push(p.y - d.reference.y);
        }
        if let Some((c0, w)) = data.prior {
            out.push(w * (self.intrinsics.cx - c0.x));
            out.push(w * (self.intrinsics.cy - c0.y));
        }
        out.iter().all(|x| x.is_finite())
    }

    /// The derivatives of the residuals with respect to the unknowns `free..19` (the
    /// others are zero). A Sampson distance depends on the unknowns only through its
    /// rim's conic, so the unknowns are differenced (forward, steps `h`) on the four
    /// conics and on `p_r` alone — one model update and four 3×3 inversions per unknown
    /// instead of a full residual evaluation — and a rim point's Jacobian row is
    /// `D w` ([`sampson_gradient`]). `None` when a conic cannot be evaluated or a
    /// derivative is not finite.
    fn derivatives(&self, h: &Params, free: usize) -> Option<Derivatives> {
        let k = self.intrinsics.matrix();
        let mut base = [[Matrix3::zeros(); 2]; 2];
        for (v, b) in base.iter_mut().enumerate() {
            for (rim, c) in b.iter_mut().enumerate() {
                *c = self.rim_conic(&k, v, rim)?;
            }
        }
        let pr = self.quadrangle(0.0)[0];
        let p0 = [0, 1].map(|v| self.project(v, &pr));
        let mut conic = [[SMatrix::<f64, NP, 6>::zeros(); 2]; 2];
        let mut reference = [[Params::zeros(); 2]; 2];
        for j in free..NP {
            let mut e = Params::zeros();
            e[j] = h[j];
            let m = self.apply(&e);
            let kj = m.intrinsics.matrix();
            let prj = m.quadrangle(0.0)[0];
            for v in 0..2 {
                for rim in 0..2 {
                    let d = (m.rim_conic(&kj, v, rim)? - base[v][rim]) / h[j];
                    let sym = [
                        d[(0, 0)],
                        d[(1, 1)],
                        d[(2, 2)],
                        0.5 * (d[(0, 1)] + d[(1, 0)]),
                        0.5 * (d[(0, 2)] + d[(2, 0)]),
                        0.5 * (d[(1, 2)] + d[(2, 1)]),
                    ];
                    for (col, x) in sym.into_iter().enumerate() {
                        conic[v][rim][(j, col)] = x;
                    }
                }
                let p = (m.project(v, &prj) - p0[v]) / h[j];
                reference[v][0][j] = p.x;
                reference[v][1][j] = p.y;
            }
        }
        let finite = conic
            .iter()
            .flatten()
            .all(|d| d.iter().all(|x| x.is_finite()))
            && reference
                .iter()
                .flatten()
                .all(|d| d.iter().all(|x| x.is_finite()));
        finite.then_some(Derivatives {
            base,
            conic,
            reference,
        })
    }

    /// `JᵀJ` and `Jᵀr` of the residuals `r` (as [`Self::residuals`] returns them at
    /// this model) over the unknowns `free..19`, without forming `J`: a rim contributes
    /// `D (Σ w wᵀ) Dᵀ` and `D Σ rᵢ w` (`D` its conic's 19 × 6 derivatives).
    fn normal_equations(
        &self,
        data: &Observations,
        r: &[f64],
        h: &Params,
        free: usize,
    ) -> Option<(SMatrix<f64, NP, NP>, Params)> {
        let d = self.derivatives(h, free)?;
        let mut jtj = SMatrix::<f64, NP, NP>::zeros();
        let mut jtr = Params::zeros();
        let mut ri = r.iter();
        for (v, view) in data.views.iter().enumerate() {
            for (rim, pts) in view.rims.iter().enumerate() {
                let mut s = SMatrix::<f64, 6, 6>::zeros();
                let mut b = SVector::<f64, 6>::zeros();
                for p in pts.iter() {
                    let w = sampson_gradient(&d.base[v][rim], p);
                    // `Σ w wᵀ`, its upper triangle (the same products as a full outer
                    // product, in the same order; half the work of the 400-point loop).
                    for j in 0..6 {
                        for i in 0..=j {
                            s[(i, j)] += w[j] * w[i];
                        }
                    }
                    b.axpy(*ri.next()?, &w, 1.0);
                }
                for j in 0..6 {
                    for i in 0..j {
                        s[(j, i)] = s[(i, j)];
                    }
                }
                let dc = &d.conic[v][rim];
                jtj += dc * s * dc.transpose();
                jtr += dc * b;
            }
            for g in &d.reference[v] {
                jtj.ger(1.0, g, g, 1.0);
                jtr.axpy(*ri.next()?, g, 1.0);
            }
        }
        // The prior's residuals `w (c − c₀)`: derivative `w` in `c_x`, `c_y` (unknowns 3, 4).
        if let Some((_, w)) = data.prior {
            for i in [3, 4] {
                let ri = *ri.next()?;
                if i >= free {
                    jtj[(i, i)] += w * w;
                    jtr[i] += w * ri;
                }
            }
        }
        let ok = jtj.iter().chain(jtr.iter()).all(|x| x.is_finite());
        ok.then_some((jtj, jtr))
    }
}

/// The derivatives of [`CoaxialModel::derivatives`]: the conics at the model
/// (`[view][rim]`), their symmetric entries `[c₀₀, c₁₁, c₂₂, c₀₁, c₀₂, c₁₂]` differenced
/// by the unknowns (19 × 6), and the gradients of the two coordinates of `p_r`.
struct Derivatives {
    base: [[Matrix3<f64>; 2]; 2],
    conic: [[SMatrix<f64, NP, 6>; 2]; 2],
    reference: [[Params; 2]; 2],
}

fn sum_sq(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum()
}

/// Finite-difference steps of the 19 unknowns (pixels for `K`, the model's length unit
/// for shape and translations, radians for rotations).
fn steps(m: &CoaxialModel) -> Params {
    let mut h = Params::zeros();
    let len = m.radii[1].abs().max(1e-9);
    for i in 0..5 {
        h[i] = 1e-6 * m.intrinsics.fx.abs().max(1.0);
    }
    for i in 5..7 {
        h[i] = 1e-7 * len;
    }
    for v in 0..2 {
        let o = 7 + 6 * v;
        let dist = m.camera_from_target[v].translation.vector.norm().max(len);
        for i in 0..3 {
            h[o + i] = 1e-7;
            h[o + 3 + i] = 1e-7 * dist;
        }
    }
    h
}

/// Levenberg–Marquardt (Marquardt's diagonal scaling) from `start`, in two stages: `K`
/// held at its start value while the shape and poses fit the rims (the linear
/// reconstruction can be far from consistent with its own `K̂`: its goal pose comes
/// from the noisy quadrangle), then all 19 unknowns. `None` when the residuals cannot
/// be evaluated at `start`.
pub fn refine(start: &CoaxialModel, data: &Observations) -> Option<Refinement> {
    let first = lm(start, data, 5)?;
    let second = lm(&first.model, data, 0)?;
    Some(Refinement {
        rms_initial_px: first.rms_initial_px,
        iterations: first.iterations + second.iterations,
        ..second
    })
}

/// Levenberg–Marquardt on the unknowns `free..19`.
fn lm(start: &CoaxialModel, data: &Observations, free: usize) -> Option<Refinement> {
    let n = data.len();
    let mut r = Vec::with_capacity(n);
    let mut r_try = Vec::with_capacity(n);
    if !start.residuals(data, &mut r) {
        return None;
    }
    let mut model = *start;
    let mut cost = sum_sq(&r);
    let rms_initial_px = (cost / n as f64).sqrt();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for _ in 0..MAX_ITERATIONS {
        iterations += 1;
        let (jtj, jtr) = model.normal_equations(data, &r, &steps(&model), free)?;
        let mut improved = false;
        while lambda < 1e12 {
            let mut a = jtj;
            for i in 0..NP {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
                if i < free {
                    a[(i, i)] = 1.0;
                }
            }
            let Some(ch) = a.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let dx = -ch.solve(&jtr);
            let cand = model.apply(&dx);
            if cand.residuals(data, &mut r_try) {
                let c = sum_sq(&r_try);
                if c < cost {
                    let gain = (cost - c) / cost.max(f64::MIN_POSITIVE);
                    model = cand;
                    std::mem::swap(&mut r, &mut r_try);
                    cost = c;
                    lambda = (lambda * 0.1).max(1e-12);
                    improved = gain > MIN_RELATIVE_GAIN;
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    Some(Refinement {
        model,
        rms_initial_px,
        rms_px: (cost / n as f64).sqrt(),
        iterations,
    })
}

/// The model behind a linear reconstruction: in `C_i`, the scaled centres `O₁`, `O₂`,
/// and `P_r`, `Q_r` back-projected onto `π_r` (`X = m / n_iᵀm`, units of `d_i`); the
/// frame `T'` has its origin at `O₂`, `z` along `O₂O₁`, `x` towards `P_r`; the goal
/// pose follows from `{R_i^f, ts_i^f}` (5.7).
pub fn model_from_linear(
    intrinsics: &Intrinsics,
    initial_quadrangle: &[Vector3<f64>; 4],
    normal_initial: &Vector3<f64>,
    goal_from_initial: &Isometry3<f64>,
) -> Option<CoaxialModel> {
    let k_inv = intrinsics.inverse();
    let back = |x: &Vector3<f64>| {
        let m = k_inv * x;
        m / normal_initial.dot(&m)
    };
    let [p, o1, o2, q] = initial_quadrangle.map(|x| back(&x));
    let axis = o1 - o2;
    let height = axis.norm();
    if !(height > 0.0 && height.is_finite()) {
        return None;
    }
    let z = axis / height;
    let xr = (p - o1) - z * z.dot(&(p - o1));
    let r1 = xr.norm();
    let r2 = ((q - o2) - z * z.dot(&(q - o2))).norm();
    if !(r1 > 0.0 && r2 > 0.0 && r1.is_finite() && r2.is_finite()) {
        return None;
    }
    let x = xr / r1;
    let y = z.cross(&x);
    let rot = nalgebra::Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let cft_i = Isometry3::from_parts(
        Translation3::from(o2),
        UnitQuaternion::from_rotation_matrix(&rot),
    );
    Some(CoaxialModel {
        intrinsics: *intrinsics,
        radii: [r1, r2],
        height,
        camera_from_target: [cft_i, goal_from_initial * cft_i],
    })
}

/// The model seen from one view with a known `K`: `n_r ∝ Kᵀl_∞ ∧ K⁻¹v_r` is the
/// normal of `π_r` (the plane through the axis direction `ω⁻¹l_∞ = K r₃` and the
/// direction `v_r` of `O₁P_r`, (5.2)), oriented away from the camera; the quadrangle
/// back-projected onto it in units of the camera's distance from `π_r`
/// ([`model_from_linear`] with the identity motion). Only the pose of this view is
/// meaningful.
pub fn model_from_view(intrinsics: &Intrinsics, view: &ImagedTarget) -> Option<CoaxialModel> {
    let k = intrinsics.matrix();
    let n = (k.transpose() * view.axis.vanishing_line)
        .cross(&(intrinsics.inverse() * view.reference_vanishing_point));
    let n = n / n.norm();
    let m = intrinsics.inverse() * view.quadrangle[1];
    let n = if n.dot(&m) < 0.0 { -n } else { n };
    if !n.iter().all(|x| x.is_finite()) {
        return None;
    }
    model_from_linear(intrinsics, &view.quadrangle, &n, &Isometry3::identity())
}

/// A start for [`refine`] built view by view ([`model_from_view`]): the shape and pose
/// of the initial view, the pose of the goal view scaled to the same `r₂`. Needs no
/// two-view homography, so a goal view near a singular plane spoils only its own pose.
pub fn model_from_views(
    intrinsics: &Intrinsics,
    initial: &ImagedTarget,
    goal: &ImagedTarget,
) -> Option<CoaxialModel> {
    let a = model_from_view(intrinsics, initial)?;
    let b = model_from_view(intrinsics, goal)?;
    let s = a.radii[1] / b.radii[1];
    let mut g = b.camera_from_target[0];
    g.translation.vector *= s;
    Some(CoaxialModel {
        camera_from_target: [a.camera_from_target[0], g],
        ..a
    })
}

/// Focal-length scales of the extra starts of [`focal_restarts`].
pub const RESTART_FOCAL_SCALES: [f64; 5] = [0.5, 2.0, 4.0, 8.0, 16.0];

/// A refined model whose residual exceeds this many times the rims' own ellipse fits'
/// is tried again from other focal lengths.
pub const RESTART_RESIDUAL_RATIO: f64 = 1.2;

/// Per rim (`C₁`, `C₂` of the initial view, then of the goal view): the sum of the
/// squared Sampson distances of its points to its own direct ellipse fit, and their
/// number. `None` when a rim cannot be fitted.
fn own_fits(data: &[ViewData; 2]) -> Option<[(f64, usize); 4]> {
    let mut out = [(0.0, 0); 4];
    for (slot, rim) in out.iter_mut().zip(data.iter().flat_map(|v| v.rims)) {
        let c = fit_conic_direct(rim, None).ok()?;
        *slot = (rim.iter().map(|p| sampson(&c, p).powi(2)).sum(), rim.len());
    }
    Some(out)
}

/// RMS Sampson distance (px) of every rim point to its own rim's direct ellipse fit:
/// the residual a model that explains the data can reach.
fn own_fit_rms(data: &[ViewData; 2]) -> Option<f64> {
    let fits = own_fits(data)?;
    let (ss, n) = fits.iter().fold((0.0, 0), |(s, n), f| (s + f.0, n + f.1));
    (n > 0).then(|| (ss / n as f64).sqrt())
}

/// The pixel noise σ̂ of the views: the median of the four rims' RMS Sampson distances
/// to their own direct ellipse fits (the mean of the middle two). Not their pooled RMS
/// ([`own_fit_rms`]): the direct fit of a rim seen a few degrees from its plane is
/// biased at σ = 1 px, and its RMS reached 1.4–2.9 px where the other three read
/// 0.9–1.3 px (the shipped goal view, 5.4° above `π₁`).
fn noise_estimate(views: &[ViewData; 2]) -> Option<f64> {
    let mut rms = own_fits(views)?.map(|(ss, n)| (ss / n.max(1) as f64).sqrt());
    rms.sort_by(f64::total_cmp);
    Some(0.5 * (rms[1] + rms[2]))
}

/// When the refined model fits the rims clearly worse than their own ellipse fits do
/// ([`RESTART_RESIDUAL_RATIO`]), the refinement is started again from the linear `K̂`
/// with its focal lengths (and skew) scaled by [`RESTART_FOCAL_SCALES`], the models
/// built from each view's quadrangle with that `K` ([`model_from_views`]); the lowest
/// residual wins. Two views of a small solid leave the likelihood flat along the focal
/// length (`docs/sweeps.md`): on rendered views from 40–57° above the lid the linear
/// `K̂` came out 83–90 % short in focal length with a refined residual 3–190 times the
/// edges' own, and the restart from 4–8 times that focal length reached the edges' own
/// residual with `K̂` within 1–3 % (`tests/coaxial_rendered.rs`).
///
/// A model that contradicts what the views see ([`consistent_with_views`])
/// is not kept while another start gives one that does not: at σ = 0.3 px, goal views
/// 5° above `π₁` were refined to a camera 4.5° below it with a focal length 42–46 %
/// short and a residual 1.5 times the edges' own, and the plan then crossed `π₁`.
fn focal_restarts(
    best: Option<Refinement>,
    k_lin: &Intrinsics,
    data: &Observations,
) -> Option<Refinement> {
    let own = own_fit_rms(&data.views)?;
    let whole = whole_rims(&data.views);
    let consistent = best
        .as_ref()
        .is_some_and(|r| consistent_with_views(&r.model, &whole));
    if consistent
        && best
            .as_ref()
            .is_some_and(|r| r.rms_px <= RESTART_RESIDUAL_RATIO * own)
    {
        return best;
    }
    let all: Vec<Refinement> = best.into_iter().chain(restarts(k_lin, data)).collect();
    choose(&all, &whole)
}

/// The lowest residual among the refinements consistent with what the views see
/// ([`consistent_with_views`]), else the lowest of all.
fn choose(all: &[Refinement], whole: &WholeRims) -> Option<Refinement> {
    let lowest = |it: &mut dyn Iterator<Item = &Refinement>| {
        it.min_by(|a, b| a.rms_px.total_cmp(&b.rms_px)).copied()
    };
    lowest(
        &mut all
            .iter()
            .filter(|r| consistent_with_views(&r.model, whole)),
    )
    .or_else(|| lowest(&mut all.iter()))
}

/// Largest gap (radians) between the rim points of a view, about their moment ellipse,
/// for the whole rim to count as seen.
pub const WHOLE_RIM_MAX_GAP_RAD: f64 = std::f64::consts::FRAC_PI_2;

/// Whether `rim`'s points go all around their ellipse: no gap wider than
/// [`WHOLE_RIM_MAX_GAP_RAD`] in their parametric angles on the rim's direct ellipse fit
/// (the affine frame in which the ellipse is a circle, so that a thin ellipse's ends do
/// not read as gaps). The solid hides about half of a rim seen from the solid's side of
/// its plane.
pub fn sees_whole_rim(rim: &[Vector2<f64>]) -> bool {
    if rim.len() < 8 {
        return false;
    }
    let Some(e) = fit_conic_direct(rim, None)
        .ok()
        .and_then(|c| Conic::from_matrix(c).ellipse())
    else {
        return false;
    };
    if e.semi_minor.is_nan() || e.semi_minor <= 0.0 {
        return false;
    }
    let (sn, cs) = e.angle.sin_cos();
    let mut angles: Vec<f64> = rim
        .iter()
        .map(|p| {
            let d = p - e.centre;
            let (u, v) = (cs * d.x + sn * d.y, -sn * d.x + cs * d.y);
            (v / e.semi_minor).atan2(u / e.semi_major)
        })
        .collect();
    angles.sort_by(f64::total_cmp);
    let wrap = std::f64::consts::TAU - (angles[angles.len() - 1] - angles[0]);
    let gap = angles.windows(2).map(|w| w[1] - w[0]).fold(wrap, f64::max);
    gap < WHOLE_RIM_MAX_GAP_RAD
}

/// Whether the model puts each camera on the side of a rim's plane from which it can see
/// the whole rim, where the view does ([`sees_whole_rim`]): the solid lies between
/// `z = 0` (`C₂`) and `z = h` (`C₁`) of `T'` and hides the far half of a rim from a
/// camera on its side of the rim's plane, so a view of the whole of `C₁` is from
/// `z > h`, of the whole of `C₂` from `z < 0`.
pub fn consistent_with_views(model: &CoaxialModel, whole: &WholeRims) -> bool {
    whole.iter().enumerate().all(|(v, [c1, c2])| {
        let z = model.camera_from_target[v].inverse().translation.vector.z;
        (!c1 || z > model.height) && (!c2 || z < 0.0)
    })
}

/// Per view, whether it sees `C₁` and `C₂` whole ([`sees_whole_rim`]).
pub type WholeRims = [[bool; 2]; 2];

/// [`WholeRims`] of the two views' data.
pub fn whole_rims(data: &[ViewData; 2]) -> WholeRims {
    data.map(|view| view.rims.map(sees_whole_rim))
}

/// The refinements started from the linear `K̂` with its focal lengths (and skew) scaled
/// by [`RESTART_FOCAL_SCALES`] (see [`focal_restarts`]).
fn restarts(k_lin: &Intrinsics, data: &Observations) -> Vec<Refinement> {
    let conics: Option<Vec<[Matrix3<f64>; 2]>> = data
        .views
        .iter()
        .map(|v| {
            Some([
                fit_conic_direct(v.rims[0], None).ok()?,
                fit_conic_direct(v.rims[1], None).ok()?,
            ])
        })
        .collect();
    let Some(conics) = conics else {
        return Vec::new();
    };
    RESTART_FOCAL_SCALES
        .iter()
        .filter_map(|&scale| {
            let mut k = *k_lin;
            k.fx *= scale;
            k.fy *= scale;
            k.skew *= scale;
            let km = k.matrix();
            let omega = (km * km.transpose()).try_inverse()?;
            let view = |i: usize| {
                super::imaged::imaged_target_with_iac(
                    &conics[i][0],
                    &conics[i][1],
                    &omega,
                    data.views[i].reference,
                )
                .ok()
            };
            let start = model_from_views(&k, &view(0)?, &view(1)?)?;
            refine(&start, data)
        })
        .collect()
}

/// The off-line reconstruction of [`super::reconstruct`] refined by [`refine`]: `K̂`,
/// `ω̂ = (K̂K̂ᵀ)⁻¹` (5.4) and the quadrangles of both views from the refined model, then
/// (5.6)–(5.7) and the synthetic-view disambiguation on those quadrangles (which the
/// model makes exactly consistent, so the homography transfers the initial quadrangle
/// onto the goal one and the planned path ends where the loop converges), with the
/// refinement it comes from. Returns the linear reconstruction unchanged, and no
/// refinement, when the refinement does not lower the residual or its result cannot be
/// decomposed.
pub fn refined_reconstruction(
    linear: &CoaxialReconstruction,
    per_view: [Option<&ImagedTarget>; 2],
    data: &Observations,
    options: &PlanarOptions,
) -> (CoaxialReconstruction, Option<Refinement>) {
    let sol = linear.planar.solution;
    let k_lin = linear.calibration.intrinsics;
    let starts = [
        model_from_linear(
            &k_lin,
            &linear.initial.quadrangle,
            &sol.normal_initial,
            &sol.goal_from_initial(1.0),
        ),
        match per_view {
            [Some(a), Some(b)] => model_from_views(&k_lin, a, b),
            _ => None,
        },
    ];
    // Both starts are refined; the lower maximum-likelihood cost wins (among the models
    // consistent with the views, when there is one).
    let refined: Vec<Refinement> = starts
        .iter()
        .flatten()
        .filter_map(|m| refine(m, data))
        .collect();
    let best = choose(&refined, &whole_rims(&data.views));
    let Some(r) = focal_restarts(best, &k_lin, data) else {
        return (linear.clone(), None);
    };
    if r.rms_px.partial_cmp(&r.rms_initial_px) != Some(std::cmp::Ordering::Less) {
        return (linear.clone(), None);
    }
    match from_refined(&linear.calibration, &r, options) {
        Some(rec) => (rec, Some(r)),
        None => (linear.clone(), None),
    }
}

/// The reconstruction of a refined model: its `K̂` and `ω̂`, the quadrangles it images
/// in both views, and (5.6)–(5.7) with the synthetic-view disambiguation on them.
/// `None` when its `ω̂` is no IAC or the quadrangles cannot be decomposed.
fn from_refined(
    linear: &SelfCalibration,
    r: &Refinement,
    options: &PlanarOptions,
) -> Option<CoaxialReconstruction> {
    let k = r.model.intrinsics;
    let omega = (k.matrix() * k.matrix().transpose()).try_inverse()?;
    intrinsics_from_iac(&omega)?;
    let mut calibration = *linear;
    calibration.intrinsics = k;
    calibration.omega = omega;
    let (initial, goal) = (r.model.imaged(0), r.model.imaged(1));
    let planar = reconstruct_quadrangles(&calibration, &initial, &goal, options).ok()?;
    let k_inv = k.inverse();
    let n = planar.solution.normal_initial;
    let scaled = |x: &Vector3<f64>| {
        let m = k_inv * x;
        m / n.dot(&m)
    };
    Some(CoaxialReconstruction {
        centres_scaled: [
            scaled(&initial.quadrangle[1]),
            scaled(&initial.quadrangle[2]),
        ],
        calibration,
        initial,
        goal,
        planar,
    })
}

/// When the linear reconstruction (5.6)–(5.7) of the quadrangles finds no physical
/// decomposition but the self-calibration stands: the model seen from each view with
/// the linear `K̂` ([`model_from_views`]), refined (with [`focal_restarts`]), and the
/// reconstruction of the refined model ([`from_refined`]). On rendered views one pair of
/// 30 (`tests/coaxial_rendered.rs`) failed that way, its noise-bent quadrangles putting
/// a point behind the synthetic camera of Fig. 5.3. Returns the refinement with it.
pub fn reconstruction_from_views(
    calibration: &SelfCalibration,
    per_view: [Option<&ImagedTarget>; 2],
    data: &Observations,
    options: &PlanarOptions,
) -> Option<(CoaxialReconstruction, Refinement)> {
    let k_lin = calibration.intrinsics;
    let start = model_from_views(&k_lin, per_view[0]?, per_view[1]?)?;
    let r = focal_restarts(refine(&start, data), &k_lin, data)?;
    Some((from_refined(calibration, &r, options)?, r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coaxial::imaged::tests::{k62, look_at, vase};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    /// Synthetic data of the vase from two views, the model in `T'` units of `r₂`.
    fn truth() -> (CoaxialModel, [Isometry3<f64>; 2]) {
        let t = vase();
        let views = [
            look_at(
                Vector3::new(0.8, -0.3, 0.7),
                Vector3::new(0.0, 0.0, 0.12),
                0.2,
            ),
            // 3° above the plane of the top rim: the singular plane π₁ of Fig. 5.5.
            look_at(
                Vector3::new(-0.2, 0.9, 0.25 + 0.92 * 3f64.to_radians().tan()),
                Vector3::new(0.0, 0.0, 0.12),
                -0.4,
            ),
        ];
        // T' = T turned by the reference azimuth.
        let t_prime = Isometry3::rotation(Vector3::z() * t.reference_azimuth);
        let m = CoaxialModel {
            intrinsics: Intrinsics::from_matrix(&k62()),
            radii: [t.circles[0].radius, t.circles[1].radius],
            height: t.circles[0].height,
            camera_from_target: views.map(|v| v.inverse() * t_prime),
        };
        (m, views)
    }

    type Data = (
        [Vec<Vector2<f64>>; 2],
        [Vec<Vector2<f64>>; 2],
        [Vector2<f64>; 2],
    );

    /// The two views of [`data`]'s rims and reference points.
    fn views<'a>(
        a: &'a [Vec<Vector2<f64>>; 2],
        b: &'a [Vec<Vector2<f64>>; 2],
        refs: &[Vector2<f64>; 2],
    ) -> Observations<'a> {
        Observations::new(
            [
                ViewData {
                    rims: [&a[0], &a[1]],
                    reference: refs[0],
                },
                ViewData {
                    rims: [&b[0], &b[1]],
                    reference: refs[1],
                },
            ],
            None,
        )
    }

    fn data(m: &CoaxialModel, sigma: f64, seed: u64) -> Data {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, sigma.max(1e-300)).unwrap();
        let pts = |v: usize, rim: usize, rng: &mut ChaCha8Rng| -> Vec<Vector2<f64>> {
            (0..100)
                .map(|j| {
                    let phi = std::f64::consts::TAU * j as f64 / 100.0;
                    let r = m.radii[rim];
                    let h = if rim == 0 { m.height } else { 0.0 };
                    let x = m.project(v, &Point3::new(r * phi.cos(), r * phi.sin(), h));
                    Vector2::new(x.x + noise.sample(rng), x.y + noise.sample(rng))
                })
                .collect()
        };
        let a = [pts(0, 0, &mut rng), pts(0, 1, &mut rng)];
        let b = [pts(1, 0, &mut rng), pts(1, 1, &mut rng)];
        let pr = m.quadrangle(0.0)[0];
        let refs = [0, 1].map(|v| {
            let x = m.project(v, &pr);
            Vector2::new(x.x + noise.sample(&mut rng), x.y + noise.sample(&mut rng))
        });
        (a, b, refs)
    }

    /// The semi-analytic Jacobian agrees with central differences (steps 10 h) of the
    /// full residual vector, column by column relative to the column's largest entry,
    /// at least as well as forward differences of the residuals (the first version).
    #[test]
    fn jacobian_matches_differences_of_the_residuals() {
        let (m, _) = truth();
        let (a, b, refs) = data(&m, 0.5, 3);
        let d = views(&a, &b, &refs);
        let mut start = m;
        start.intrinsics.fx *= 1.02;
        start.radii[0] *= 0.97;
        let h = steps(&start);
        let mut r = Vec::new();
        assert!(start.residuals(&d, &mut r));
        let der = start.derivatives(&h, 0).unwrap();
        let mut jac = Vec::new();
        for (v, view) in d.views.iter().enumerate() {
            for (rim, pts) in view.rims.iter().enumerate() {
                for p in pts.iter() {
                    jac.push(der.conic[v][rim] * sampson_gradient(&der.base[v][rim], p));
                }
            }
            jac.extend(der.reference[v]);
        }
        assert_eq!(jac.len(), r.len());
        // The normal equations without J agree with those of the explicit rows.
        let (jtj, jtr) = start.normal_equations(&d, &r, &h, 0).unwrap();
        let mut jtj_rows = SMatrix::<f64, NP, NP>::zeros();
        let mut jtr_rows = Params::zeros();
        for (row, ri) in jac.iter().zip(&r) {
            jtj_rows.ger(1.0, row, row, 1.0);
            jtr_rows.axpy(*ri, row, 1.0);
        }
        assert!((jtj - jtj_rows).norm() <= 1e-9 * jtj_rows.norm());
        assert!((jtr - jtr_rows).norm() <= 1e-9 * jtr_rows.norm());
        let (mut rf, mut rp, mut rm) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..NP {
            let mut e = Params::zeros();
            e[j] = h[j];
            assert!(start.apply(&e).residuals(&d, &mut rf));
            assert!(start.apply(&(e * 10.0)).residuals(&d, &mut rp));
            assert!(start.apply(&(e * -10.0)).residuals(&d, &mut rm));
            let central: Vec<f64> = rp
                .iter()
                .zip(&rm)
                .map(|(a, b)| (a - b) / (20.0 * h[j]))
                .collect();
            let scale = central.iter().map(|x| x.abs()).fold(0.0, f64::max);
            let (mut new, mut old) = (0.0f64, 0.0f64);
            for (i, row) in jac.iter().enumerate() {
                new = new.max((row[j] - central[i]).abs() / scale);
                old = old.max(((rf[i] - r[i]) / h[j] - central[i]).abs() / scale);
            }
            assert!(
                new < 5e-3 && new <= old * 1.2 + 1e-6,
                "column {j}: {new:e} (forward differences: {old:e})"
            );
        }
    }

    /// `m` with `f_x` 2 % long, `c_y` 5 px short, `r₁` and `h` 3 % off and the goal
    /// camera moved 1 cm.
    fn perturbed(m: &CoaxialModel) -> CoaxialModel {
        let mut start = *m;
        start.intrinsics.fx *= 1.02;
        start.intrinsics.cy -= 5.0;
        start.radii[0] *= 0.97;
        start.height *= 1.03;
        start.camera_from_target[1].translation.vector.y += 0.01;
        start
    }

    #[test]
    fn exact_data_is_a_fixed_point_and_a_perturbed_start_returns_to_it() {
        let (m, _) = truth();
        let (a, b, refs) = data(&m, 0.0, 1);
        let d = views(&a, &b, &refs);
        let r = refine(&perturbed(&m), &d).unwrap();
        assert!(r.rms_initial_px > 1.0, "{}", r.rms_initial_px);
        assert!(r.rms_px < 1e-6, "{r:?}");
        let k = r.model.intrinsics;
        assert!(
            (k.fx - 468.2).abs() < 1e-4 && (k.cy - 230.0).abs() < 1e-4,
            "{k:?}"
        );
        assert!((r.model.height - m.height).abs() < 1e-8);
    }

    /// At σ = 0.2 px, with the goal view 3° above `π₁`: refined from the truth, the
    /// residual stays at the noise level and `f̂_x` within 5 %.
    #[test]
    fn noisy_refinement_stays_near_the_truth() {
        let (m, _) = truth();
        let mut worst: f64 = 0.0;
        for seed in 0..10 {
            let (a, b, refs) = data(&m, 0.2, seed);
            let d = views(&a, &b, &refs);
            let r = refine(&m, &d).unwrap();
            assert!((r.rms_px - 0.2).abs() < 0.05, "{}", r.rms_px);
            let k = r.model.intrinsics;
            worst = worst.max(((k.fx - 468.2) / 468.2).abs());
        }
        assert!(worst < 0.05, "{worst}");
    }

    /// The view image of the true model passes through the exact rim points and `p_r`.
    /// From noisy views, the goal quadrangle built (with the refined `ω̂`) from the
    /// refined model's view image is nearer the one built from the exact goal view than
    /// the one built from the noisy goal view itself (the goal is 3° above `π₁`, where
    /// `C₁` is thin; σ = 0.5 px, 20 draws: 0.78 px against 1.54 px): the loop converges
    /// where its sensor sees its reference.
    #[test]
    fn the_model_view_image_denoises_the_goal_view() {
        use crate::coaxial::imaged::imaged_target_with_iac;
        let (m, _) = truth();
        let (_, b, refs) = data(&m, 0.0, 1);
        let (conics, p) = m.view_image(1).unwrap();
        for (rim, pts) in b.iter().enumerate() {
            for x in pts {
                assert!(sampson(&conics[rim], x).abs() < 1e-9);
            }
        }
        assert!((p - refs[1]).norm() < 1e-9);
        let (mut model_err, mut view_err) = (0.0, 0.0);
        for seed in 0..20 {
            let (na, nb, nrefs) = data(&m, 0.5, 100 + seed);
            let r = refine(&m, &views(&na, &nb, &nrefs)).unwrap();
            let k = r.model.intrinsics.matrix();
            let omega = (k * k.transpose()).try_inverse().unwrap();
            let quad = |c: &[Matrix3<f64>; 2], p: Vector2<f64>| {
                imaged_target_with_iac(&c[0], &c[1], &omega, p)
                    .unwrap()
                    .quadrangle
                    .map(|x| Vector2::new(x.x / x.z, x.y / x.z))
            };
            let truth = quad(&conics, refs[1]);
            let (c, pm) = r.model.view_image(1).unwrap();
            let fits = [0, 1].map(|rim| fit_conic_direct(&nb[rim], None).unwrap());
            let dist = |q: [Vector2<f64>; 4]| {
                q.iter()
                    .zip(&truth)
                    .map(|(x, y)| (x - y).norm())
                    .sum::<f64>()
                    / 4.0
            };
            model_err += dist(quad(&c, pm));
            view_err += dist(quad(&fits, nrefs[1]));
        }
        let (model_err, view_err) = (model_err / 20.0, view_err / 20.0);
        eprintln!("goal quadrangle: model {model_err:.3} px, measured view {view_err:.3} px");
        assert!(
            model_err < 0.65 * view_err,
            "model {model_err} px against the measured view's {view_err} px"
        );
    }

    /// The prior on the principal point weighs by the noise the rims show: exact views
    /// keep `K̂` exact although the prior's centre (319.5, 239.5) is 10 px from the true
    /// (310, 230) in both coordinates; at σ = 1 px, with the goal 3° above `π₁`, it holds
    /// `ĉ_y` nearer the truth.
    #[test]
    fn the_principal_point_prior_weighs_by_the_noise() {
        let (m, _) = truth();
        let prior = Some(PrincipalPointPrior::image_centre(640, 480, 20.0));
        let (a, b, refs) = data(&m, 0.0, 1);
        let exact = Observations::new(views(&a, &b, &refs).views, prior);
        let k = refine(&perturbed(&m), &exact).unwrap().model.intrinsics;
        assert!(
            (k.cx - 310.0).abs() < 1e-4 && (k.cy - 230.0).abs() < 1e-4,
            "{k:?}"
        );
        let (mut with, mut without) = (0.0, 0.0);
        for seed in 0..20 {
            let (a, b, refs) = data(&m, 1.0, 200 + seed);
            let plain = views(&a, &b, &refs);
            let held = Observations::new(plain.views, prior);
            let cy_err =
                |d: &Observations| (refine(&m, d).unwrap().model.intrinsics.cy - 230.0).powi(2);
            with += cy_err(&held);
            without += cy_err(&plain);
        }
        let (with, without) = ((with / 20.0).sqrt(), (without / 20.0).sqrt());
        eprintln!(
            "ĉ_y RMS error at σ = 1 px: {with:.2} px with the prior, {without:.2} px without"
        );
        assert!(with < 0.5 * without, "{with} px against {without} px");
    }

    /// A whole ellipse, thin or not, is seen whole; the front half of one is not. A model
    /// with the goal camera below `π₁` contradicts a goal view of the whole of `C₁`.
    #[test]
    fn a_view_of_a_whole_rim_puts_the_camera_on_its_open_side() {
        let ellipse = |a: f64, b: f64, from: f64, to: f64| -> Vec<Vector2<f64>> {
            (0..100)
                .map(|j| {
                    let t = from + (to - from) * j as f64 / 100.0;
                    Vector2::new(300.0 + a * t.cos(), 200.0 + b * t.sin())
                })
                .collect()
        };
        let tau = std::f64::consts::TAU;
        assert!(sees_whole_rim(&ellipse(60.0, 40.0, 0.0, tau)));
        assert!(sees_whole_rim(&ellipse(60.0, 3.0, 0.0, tau)));
        assert!(!sees_whole_rim(&ellipse(60.0, 40.0, 0.0, 0.5 * tau)));
        assert!(!sees_whole_rim(&ellipse(60.0, 3.0, 0.2, 0.6 * tau)));
        let (m, _) = truth();
        let (a, b, refs) = data(&m, 0.0, 1);
        // The base rim of each view seen on its front half only, as the solid leaves it.
        let half = |pts: &[Vector2<f64>]| pts[..50].to_vec();
        let (a1, b1) = (half(&a[1]), half(&b[1]));
        let d = [
            ViewData {
                rims: [&a[0], &a1],
                reference: refs[0],
            },
            ViewData {
                rims: [&b[0], &b1],
                reference: refs[1],
            },
        ];
        assert!(consistent_with_views(&m, &whole_rims(&d)));
        // The goal camera reflected through π₁ (3° above it in the truth).
        let mut below = m;
        let tfc = m.camera_from_target[1].inverse();
        let mut c = tfc.translation.vector;
        c.z = 2.0 * m.height - c.z;
        below.camera_from_target[1] =
            Isometry3::from_parts(Translation3::from(c), tfc.rotation).inverse();
        assert!(!consistent_with_views(&below, &whole_rims(&d)));
    }
}
