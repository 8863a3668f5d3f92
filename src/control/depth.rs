//! Adaptive estimation of the point depths that the interaction matrix (4.21) needs
//! (thesis §4.2.1.1, the adaptive law of [CA01]; §6.1.2.1 for the initialisation).
//!
//! Each point keeps a small extended Kalman filter on its state in the current camera
//! frame: the normalized image position and the inverse depth, `(x, y, ρ = 1/Z)`.
//! One control period does three things:
//!
//! 1. **Prediction** along the camera's own motion. The point `P = (x, y, 1)/ρ` is
//!    carried exactly into the camera frame of the next step by the known displacement
//!    `prev_from_now` (the free camera integrates its commanded twist exactly; a robot
//!    would use its joint encoders): with `q = R (x, y, 1) + ρ t`,
//!    `x' = q_x/q_z`, `y' = q_y/q_z`, `ρ' = ρ/q_z`. This is the integral over one period
//!    of the point kinematics (4.19) and of `Ż = −v_z − Z (ω_x y − ω_y x)`.
//! 2. **Model check.** The prediction is exact only for the true normalized points. With
//!    a coarse K (§6.2.4) the controller's points are `m̂ = K̂⁻¹ K m̃`, inverting (2.27)
//!    with the wrong (6.8): an affine distortion of the true ones, whose image motion
//!    the model mispredicts by an amount proportional to the motion (with 40 % off, by
//!    more than the translational flow that carries the depth). The depth moves the
//!    predicted point only along `h = ∂(x', y')/∂ρ`, the direction of the translational
//!    flow (the first three columns of (4.21) times `v`, per unit `ρ`); across `h` the
//!    innovation does not depend on the depth error, and with a valid model it is white
//!    measurement noise. A systematic model error makes it correlated in time: the
//!    estimator tests the lag-1 autocovariance of that component (the whiteness test of
//!    Kalman innovations, Mehra 1970) and measures the model error with it
//!    ([`ModelErrorStats`]).
//! 3. **Adaptation** from the measured feature position. The predicted image position
//!    depends on `ρ` exactly when the camera translates, so the measured feature motion
//!    corrects the depth — the role of the gradient law of [CA01] — with the gain of
//!    the Kalman filter, which sets the step by the relative uncertainty of the estimate
//!    and of the measurement (σ = the pixel noise in normalized units). The correction
//!    vanishes when the camera does not translate (depth is not observable then) and
//!    stays small when the feature motion is buried in noise. Filtering the image
//!    position too keeps a noisy measurement, to which the controller has just reacted,
//!    from being the starting point of the next prediction (which would bias the depth).
//!    When the model check finds a model error large enough to bias the depths by more
//!    than `max_depth_bias`, the depth correction is withheld and the depths follow the
//!    prediction (the image position is still corrected, with the model error as its
//!    process noise). Along a planned path the camera twist keeps its direction in the
//!    camera frame (a screw, §4.3), so a motion-proportional model error and a depth
//!    error give innovations of the same time profile: no amount of data separates them,
//!    and adapting would make `ρ` explain the calibration error instead (the divergence
//!    of `docs/results.md`, "Coarse calibration").
//!
//! Initialisation (§6.1.2.1 and §4.3): the scaled reconstruction gives
//! `Z_j / d_i = 1 / (n_iᵀ m̃_j)`; the unknown `d_i` is set to 1 (`initial_scale`), so the
//! estimates start at the scaled depths and the adaptation recovers the scale. Once the
//! estimates settle, `Ẑ_j / ζ_j` estimates `d_i` and with it the target's real size.

use nalgebra::{Isometry3, Matrix2, Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Settings of the estimator (scenario `[depth]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthSettings {
    /// Adapt the depths on-line (false: keep the predicted depths only).
    pub adaptive: bool,
    /// The value assumed for the unknown distance `d_i` (metres) at initialisation.
    pub initial_scale: f64,
    /// Standard deviation of the initial inverse depths, relative to their value (1:
    /// the scale may be off by a factor of about 2).
    pub initial_uncertainty: f64,
    /// Relative random walk of the inverse depths per √second (keeps the filter
    /// responsive when the prediction is imperfect, e.g. on a robot).
    pub process_noise: f64,
    /// Pixel noise assumed by the adaptation (px); `None`: the sensing noise of the
    /// scenario, with a floor of 0.01 px.
    pub measurement_noise_px: Option<f64>,
    /// Smallest depth (metres) an estimate may take.
    pub min_depth: f64,
    /// Largest depth (metres) an estimate may take.
    pub max_depth: f64,
    /// Check the motion model on the innovations and withhold the depth correction when
    /// a model error (e.g. an uncalibrated K) would bias the depths (false: the filter
    /// trusts its model, as before the check existed).
    pub model_check: bool,
    /// Memory (s) of the model check's statistics.
    pub model_check_memory_s: f64,
    /// Largest relative depth bias `β` a detected model error may cause for the depths
    /// still to be corrected.
    pub max_depth_bias: f64,
}

impl Default for DepthSettings {
    fn default() -> Self {
        Self {
            adaptive: true,
            initial_scale: 1.0,
            initial_uncertainty: 1.0,
            process_noise: 0.01,
            measurement_noise_px: None,
            min_depth: 1e-3,
            max_depth: 1e3,
            model_check: true,
            model_check_memory_s: 2.0,
            max_depth_bias: 0.05,
        }
    }
}

/// Floor of the assumed pixel noise (px).
pub const MIN_MEASUREMENT_NOISE_PX: f64 = 0.01;

/// Standard deviations (of its spread under white innovations) by which the lag-1
/// autocovariance must exceed 0 for the model check to report a model error.
pub const MODEL_CHECK_SIGMAS: f64 = 3.0;

/// Per-point filters on `(x, y, ρ)`.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthEstimator {
    settings: DepthSettings,
    points: Vec<PointFilter>,
    /// Variance of one measured normalized coordinate.
    measurement_variance: f64,
    /// The measured points of the previous period.
    measured: Vec<Vector2<f64>>,
    /// Statistics of the model check.
    check: ModelErrorStats,
    /// Periods in which the depth correction was withheld.
    withheld: u64,
}

/// State `(x, y, ρ)` of one point and its covariance.
#[derive(Debug, Clone, PartialEq)]
struct PointFilter {
    state: Vector3<f64>,
    cov: Matrix3<f64>,
}

impl DepthEstimator {
    /// Start from the initial normalized points and their scaled depths
    /// `ζ_j = Z_j/d_i`, multiplied by `settings.initial_scale`. `sensing_noise_px` is the
    /// pixel noise of the sensor (used unless `settings.measurement_noise_px` overrides
    /// it), `focal_px` converts pixels to normalized units.
    pub fn new(
        initial: &[Vector2<f64>],
        scaled_depths: &[f64],
        settings: DepthSettings,
        sensing_noise_px: f64,
        focal_px: f64,
    ) -> Self {
        let sigma_px = settings
            .measurement_noise_px
            .unwrap_or(sensing_noise_px)
            .max(MIN_MEASUREMENT_NOISE_PX);
        let var = (sigma_px / focal_px).powi(2);
        let points = initial
            .iter()
            .zip(scaled_depths)
            .map(|(m, z)| {
                let rho = 1.0 / (z * settings.initial_scale);
                PointFilter {
                    state: Vector3::new(m.x, m.y, rho),
                    cov: Matrix3::from_diagonal(&Vector3::new(
                        var,
                        var,
                        (rho * settings.initial_uncertainty).powi(2),
                    )),
                }
            })
            .collect();
        Self {
            settings,
            points,
            measurement_variance: var,
            measured: initial.to_vec(),
            check: ModelErrorStats::default(),
            withheld: 0,
        }
    }

    /// The current depth estimates `Ẑ_j` (metres).
    pub fn depths(&self) -> Vec<f64> {
        self.points.iter().map(|p| 1.0 / p.state.z).collect()
    }

    /// The model check's current estimate of the relative error `ε` of the predicted
    /// image motion (0 while the innovations pass as white).
    pub fn relative_model_error(&self) -> f64 {
        self.check.eps2().sqrt()
    }

    /// The number of periods in which the model check withheld the depth correction.
    pub fn withheld_updates(&self) -> u64 {
        self.withheld
    }

    /// Advance one period of `dt` seconds: the camera moved by `prev_from_now` (pose of
    /// the new camera frame in the previous one), then measured `current` (normalized,
    /// undistorted points, in the order of construction).
    pub fn update(&mut self, current: &[Vector2<f64>], prev_from_now: &Isometry3<f64>, dt: f64) {
        let now_from_prev = prev_from_now.inverse();
        let r = now_from_prev.rotation.to_rotation_matrix().into_inner();
        let t = now_from_prev.translation.vector;
        let (lo, hi) = (1.0 / self.settings.max_depth, 1.0 / self.settings.min_depth);
        // The model check carries the previous *measurements* (not the filtered
        // positions, whose smoothing would itself correlate the sequence).
        let transfers: Vec<Option<Transfer>> = self
            .points
            .iter()
            .zip(&self.measured)
            .zip(current)
            .map(|((p, prev), meas)| transfer(*prev, p.state.z, &r, &t, *meas))
            .collect();
        self.measured = current.to_vec();
        let walk_rate = self.settings.process_noise;
        let preds: Vec<Option<Prediction>> = self
            .points
            .iter_mut()
            .zip(current)
            .map(|(p, meas)| {
                let pred = predict(p, &r, &t, walk_rate, dt, *meas);
                if pred.is_none() {
                    // The point would pass behind the camera: restart it from the measurement.
                    p.state = Vector3::new(meas.x, meas.y, p.state.z);
                }
                pred
            })
            .collect();
        if !self.settings.adaptive {
            // Depth by prediction only; the image position follows the measurement.
            for (p, (pred, meas)) in self.points.iter_mut().zip(preds.iter().zip(current)) {
                if let Some(pred) = pred {
                    p.state = Vector3::new(meas.x, meas.y, pred.state.z.clamp(lo, hi));
                    p.cov = pred.cov;
                }
            }
            return;
        }
        let (eps2, correct_depth) = if self.settings.model_check {
            let memory = (-dt / self.settings.model_check_memory_s).exp();
            self.check.observe(&transfers, memory);
            (
                self.check.eps2(),
                self.check.depth_identifiable(self.settings.max_depth_bias),
            )
        } else {
            (0.0, true)
        };
        if !correct_depth {
            self.withheld += 1;
        }
        let var = self.measurement_variance;
        for (p, pred) in self.points.iter_mut().zip(&preds) {
            let Some(pred) = pred else { continue };
            let mut cov = pred.cov;
            // The model error of the predicted position, ε |Δm| per axis, is a process
            // noise of the position: the filtered position then follows the measurement
            // as far as the model cannot.
            let q = eps2 * pred.displacement.norm_squared();
            cov[(0, 0)] += q;
            cov[(1, 1)] += q;
            // Measurement of (x, y): H = [I₂ 0].
            let s = cov.fixed_view::<2, 2>(0, 0).into_owned() + Matrix2::identity() * var;
            let Some(s_inv) = s.try_inverse() else {
                p.state = pred.state;
                p.cov = cov;
                continue;
            };
            let mut gain = cov.fixed_view::<3, 2>(0, 0) * s_inv;
            if !correct_depth {
                // Depth not identifiable: ρ and its variance are kept (a Schmidt
                // "consider" update), the position is corrected.
                gain.row_mut(2).fill(0.0);
            }
            let mut state = pred.state + gain * pred.innovation;
            let mut kh = Matrix3::zeros();
            kh.fixed_view_mut::<3, 2>(0, 0).copy_from(&gain);
            let ikh = Matrix3::identity() - kh;
            cov = if correct_depth {
                ikh * cov
            } else {
                // Joseph form, valid for the sub-optimal gain.
                ikh * cov * ikh.transpose() + gain * gain.transpose() * var
            };
            cov = (cov + cov.transpose()) * 0.5;
            state.z = state.z.clamp(lo, hi);
            p.state = state;
            p.cov = cov;
        }
    }
}

/// One point's prediction over a period.
#[derive(Debug, Clone, Copy)]
struct Prediction {
    /// Predicted `(x', y', ρ')`.
    state: Vector3<f64>,
    /// Predicted covariance `F P Fᵀ + Q_ρ` (no model error yet).
    cov: Matrix3<f64>,
    /// Predicted image displacement `(x', y') − (x, y)`.
    displacement: Vector2<f64>,
    /// Measured minus predicted image position.
    innovation: Vector2<f64>,
}

/// Prediction of one point along the camera's motion (`None` when the point would pass
/// behind the camera).
fn predict(
    p: &PointFilter,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    walk_rate: f64,
    dt: f64,
    meas: Vector2<f64>,
) -> Option<Prediction> {
    let (x, y, rho) = (p.state.x, p.state.y, p.state.z);
    let q = r * Vector3::new(x, y, 1.0) + t * rho;
    if q.z <= 1e-9 {
        return None;
    }
    let iz = 1.0 / q.z;
    let pred = Vector3::new(q.x * iz, q.y * iz, rho * iz);
    // F = ∂(x', y', ρ')/∂(x, y, ρ), with ∂q/∂x = R e₁, ∂q/∂y = R e₂, ∂q/∂ρ = t.
    let dq = [r.column(0).into_owned(), r.column(1).into_owned(), *t];
    let mut f = Matrix3::zeros();
    for (c, d) in dq.iter().enumerate() {
        f[(0, c)] = (d.x - pred.x * d.z) * iz;
        f[(1, c)] = (d.y - pred.y * d.z) * iz;
        f[(2, c)] = -pred.z * d.z * iz;
    }
    f[(2, 2)] += iz;
    let walk = walk_rate * pred.z;
    let q_noise = Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, walk * walk * dt));
    Some(Prediction {
        state: pred,
        cov: f * p.cov * f.transpose() + q_noise,
        displacement: Vector2::new(pred.x - x, pred.y - y),
        innovation: meas - Vector2::new(pred.x, pred.y),
    })
}

/// A measured point carried over one period by the motion model.
#[derive(Debug, Clone, Copy)]
struct Transfer {
    /// Eq. (4.21): the translational columns `ρ [−1 0 x; 0 −1 y]` times `v`, integrated
    /// over the period per unit inverse depth, `h = ∂(x', y')/∂ρ = (t_xy − m' t_z)/q_z`:
    /// the only image direction in which the depth moves the point.
    depth_direction: Vector2<f64>,
    /// Predicted image displacement `Δm = m' − m`.
    displacement: Vector2<f64>,
    /// The inverse depth used.
    rho: f64,
    /// The new measurement minus the carried point.
    innovation: Vector2<f64>,
}

/// Carry the measured point `m` at inverse depth `rho` along the motion `(r, t)` (the
/// projection of `q = R (x, y, 1) + ρ t`, as in the prediction) and compare it with
/// the new measurement.
fn transfer(
    m: Vector2<f64>,
    rho: f64,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    meas: Vector2<f64>,
) -> Option<Transfer> {
    let q = r * Vector3::new(m.x, m.y, 1.0) + t * rho;
    if q.z <= 1e-9 {
        return None;
    }
    let moved = Vector2::new(q.x / q.z, q.y / q.z);
    Some(Transfer {
        depth_direction: (Vector2::new(t.x, t.y) - moved * t.z) / q.z,
        displacement: moved - m,
        rho,
        innovation: meas - moved,
    })
}

/// The model check: whiteness test and size of the depth-unobservable innovations,
/// pooled over the points, with exponential memory `λ = exp(−dt/memory)`.
///
/// Eq. (2.27) inverted with the controller's K̂ of (6.8) gives `m̂ = K̂⁻¹K m̃`; the
/// prediction (4.19) is exact for `m̃` only, so with `K̂ ≠ K` its error is systematic and
/// grows with the motion, while measurement noise is white.
///
/// With `Π_k = I − ĥĥᵀ` the projector across the depth direction `h` of period `k` (all
/// of the plane when `h = 0`, counted per image axis), `r_k = Π_k i_k` the innovation
/// part no depth error can cause, and `c_k = r_kᵀ r_{k−1}`:
///
/// - `C = Σ λ^{n−k} c_k`, `V = Σ λ^{2(n−k)} c_k²`: white noise gives `E[c_k] = 0` with
///   spread `√V` (noise is, if anything, anti-correlated between periods here, since
///   `r_k` differences two measurements); a systematic model error `b` gives
///   `c_k ≈ |Π b|² > 0`, so `C > 3 √V` reports it.
/// - `ε² = C / Σ λ^{n−k} |Δm_k|²`: the model error's variance per image axis relative
///   to the predicted image motion.
/// - `β² = C / Σ λ^{n−k} |ρ h_k|²`: the same power over the image motion a 100 % depth
///   error adds. An isotropic model error of that size has a component of the same size
///   along `h`, which the adaptation would read as a relative depth error `β`.
#[derive(Debug, Clone, PartialEq, Default)]
struct ModelErrorStats {
    /// Each point's `r` of the previous period.
    previous: Vec<Option<Vector2<f64>>>,
    /// `C`.
    lag1: f64,
    /// `V`.
    lag1_sq: f64,
    /// `Σ λ^{n−k} |c_k|`.
    lag1_abs: f64,
    /// `Σ λ^{n−k} |Δm_k|²`.
    flow: f64,
    /// `Σ λ^{n−k} |ρ h_k|²`.
    depth_flow: f64,
}

impl ModelErrorStats {
    fn observe(&mut self, transfers: &[Option<Transfer>], memory: f64) {
        self.previous.resize(transfers.len(), None);
        let (mut lag1, mut lag1_sq, mut lag1_abs, mut flow, mut depth_flow) =
            (0.0, 0.0, 0.0, 0.0, 0.0);
        for (prev, tr) in self.previous.iter_mut().zip(transfers) {
            let Some(tr) = tr else {
                *prev = None;
                continue;
            };
            let h = tr.depth_direction;
            let hn = h.norm();
            let (proj, axes) = if hn > 0.0 {
                let u = h / hn;
                (Matrix2::identity() - u * u.transpose(), 1.0)
            } else {
                (Matrix2::identity(), 2.0)
            };
            let r = proj * tr.innovation;
            if let Some(p) = prev {
                let c = r.dot(p) / axes;
                lag1 += c;
                lag1_sq += c * c;
                lag1_abs += c.abs();
                flow += tr.displacement.norm_squared();
                depth_flow += (h * tr.rho).norm_squared();
            }
            *prev = Some(r);
        }
        self.lag1 = memory * self.lag1 + lag1;
        self.lag1_sq = memory * memory * self.lag1_sq + lag1_sq;
        self.lag1_abs = memory * self.lag1_abs + lag1_abs;
        self.flow = memory * self.flow + flow;
        self.depth_flow = memory * self.depth_flow + depth_flow;
    }

    /// `C > 3 √V`: the depth-unobservable innovations are not white.
    fn significant(&self) -> bool {
        self.lag1 > MODEL_CHECK_SIGMAS * self.lag1_sq.sqrt()
    }

    /// `ε²` (0 while the innovations pass as white).
    fn eps2(&self) -> f64 {
        if self.significant() && self.flow > 0.0 {
            self.lag1 / self.flow
        } else {
            0.0
        }
    }

    /// Whether the depths may be corrected: either the model is shown to be good enough
    /// (the upper bound `max(C, 0) + 3 √V` of the systematic power gives `β ≤ bias_max`),
    /// or the test has the power to see a model error and does not. The power: a model
    /// error that makes up a fraction `f` of the power of `r` gives `C/√V ≈ f √n_eff`,
    /// with `n_eff = (Σ|c_k|)²/V` the effective number of products; `n_eff ≥ (2·3)²`
    /// detects one that makes up half. Before that (the first periods of a run, when a
    /// large model error has not been seen yet, and always in the first period, which
    /// has no lag-1 product yet) the correction waits.
    fn depth_identifiable(&self, bias_max: f64) -> bool {
        let z = MODEL_CHECK_SIGMAS;
        let bound = self.lag1.max(0.0) + z * self.lag1_sq.sqrt();
        let verified = self.depth_flow > 0.0 && bound <= bias_max * bias_max * self.depth_flow;
        let powered =
            self.lag1_sq > 0.0 && self.lag1_abs * self.lag1_abs >= 4.0 * z * z * self.lag1_sq;
        verified || (powered && !self.significant())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{twist_exp, Twist};
    use nalgebra::Point3;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn project(p: &Point3<f64>) -> Vector2<f64> {
        Vector2::new(p.x / p.z, p.y / p.z)
    }

    const PTS: [[f64; 3]; 4] = [
        [-0.2, -0.2, 1.5],
        [0.2, -0.2, 1.6],
        [0.2, 0.2, 1.7],
        [-0.2, 0.2, 1.6],
    ];

    /// A camera moving with a constant twist (a screw, as along a planned path).
    struct Track {
        steps: usize,
        /// Pixel noise (f = 460 px).
        sigma_px: f64,
        /// The controller's K relative to the true one: the measured points are
        /// `m̂ = K̂⁻¹ K m̃ = m / (1 − e) + e/(1 − e) c/f` for an error `e` on every entry
        /// of K (§6.2.4's table) with principal point `c`.
        k_error: f64,
        twist: Twist,
        settings: DepthSettings,
    }

    struct Tracked {
        est: DepthEstimator,
        truth: Vec<f64>,
        /// Largest `|Ẑ/Z − 1|` seen during the run.
        worst: f64,
    }

    impl Track {
        fn new(steps: usize, sigma_px: f64) -> Self {
            Self {
                steps,
                sigma_px,
                k_error: 0.0,
                twist: Twist::new(0.05, 0.02, -0.03, 0.01, -0.02, 0.05),
                settings: DepthSettings::default(),
            }
        }

        /// Run it, seeing `PTS`; estimates start at half the true depths.
        fn run(&self) -> Tracked {
            let pts: Vec<Point3<f64>> = PTS.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
            let f = 460.0;
            let (a, b) = (
                1.0 / (1.0 - self.k_error),
                self.k_error / (1.0 - self.k_error) * Vector2::new(320.0, 240.0) / f,
            );
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let noise = Normal::new(0.0, self.sigma_px / f + 1e-300).unwrap();
            let sigma = self.sigma_px;
            let mut see = |cam: &Isometry3<f64>| -> Vec<Vector2<f64>> {
                pts.iter()
                    .map(|p| {
                        let mut m = project(&(cam * p));
                        if sigma > 0.0 {
                            m += Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
                        }
                        m * a + b
                    })
                    .collect()
            };
            let depths =
                |cam: &Isometry3<f64>| -> Vec<f64> { pts.iter().map(|p| (cam * p).z).collect() };
            let scaled: Vec<f64> = pts.iter().map(|p| p.z / 2.0).collect();
            let mut cam_from_world = Isometry3::identity();
            let mut est =
                DepthEstimator::new(&see(&cam_from_world), &scaled, self.settings, sigma, f);
            let dt = 1.0 / 60.0;
            let step = twist_exp(&self.twist, dt);
            let mut worst: f64 = 0.0;
            for _ in 0..self.steps {
                cam_from_world = step.inverse() * cam_from_world;
                est.update(&see(&cam_from_world), &step, dt);
                for (z, t) in est.depths().iter().zip(depths(&cam_from_world)) {
                    worst = worst.max((z / t - 1.0).abs());
                }
            }
            Tracked {
                truth: depths(&cam_from_world),
                est,
                worst,
            }
        }
    }

    /// Depth estimates and ground truth at the end of a calibrated run.
    fn track(steps: usize, sigma_px: f64) -> (Vec<f64>, Vec<f64>) {
        let t = Track::new(steps, sigma_px).run();
        (t.est.depths(), t.truth)
    }

    #[test]
    fn converges_to_true_depth() {
        let (est, truth) = track(300, 0.0);
        for (z, t) in est.iter().zip(&truth) {
            assert!((z - t).abs() < 1e-6 * t, "estimate {z} vs {t}");
        }
    }

    /// With 0.5 px of noise the estimates still approach the truth and do not drift.
    #[test]
    fn noisy_measurements_give_unbiased_depths() {
        let (est, truth) = track(600, 0.5);
        for (z, t) in est.iter().zip(&truth) {
            assert!((z - t).abs() < 0.05 * t, "estimate {z} vs {t}");
        }
    }

    /// Without translation the depth is not observable: the estimate follows the
    /// rotation's prediction only and does not drift.
    #[test]
    fn pure_rotation_keeps_estimate() {
        let p = Point3::new(0.1, 0.0, 2.0);
        let mut est =
            DepthEstimator::new(&[project(&p)], &[1.0], DepthSettings::default(), 0.0, 460.0);
        let step = twist_exp(&Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.3), 1.0 / 60.0);
        for _ in 0..60 {
            est.update(&[project(&(step.inverse() * p))], &step, 1.0 / 60.0);
        }
        // rotation about the optical axis keeps Z: estimate stays at 1.
        assert!((est.depths()[0] - 1.0).abs() < 1e-9, "{}", est.depths()[0]);
    }

    /// With the calibrated K the model check passes at once: only the first period,
    /// which has nothing to test yet, goes without correction, and no model error is
    /// reported.
    #[test]
    fn calibrated_model_passes_the_check() {
        let run = Track::new(300, 0.0).run();
        assert_eq!(run.est.withheld_updates(), 1);
        assert_eq!(run.est.relative_model_error(), 0.0);
    }

    /// Pixel noise alone (0.5 px, white) is not taken for a model error: the depths are
    /// corrected in (nearly) every period.
    #[test]
    fn noise_is_not_a_model_error() {
        let run = Track::new(600, 0.5).run();
        let withheld = run.est.withheld_updates();
        assert!(withheld < 60, "{withheld} of 600 periods withheld");
    }

    /// A calibration-like screw (mostly rotation) seen through a K 40 % off (§6.2.4):
    /// `m̂` is an affine distortion of `m`, and the model mispredicts the image motion by
    /// more than the translational flow that carries the depth.
    fn distorted(settings: DepthSettings) -> Tracked {
        Track {
            steps: 600,
            sigma_px: 0.0,
            k_error: 0.4,
            twist: Twist::new(0.02, -0.01, 0.01, 0.03, -0.06, 0.04),
            settings,
        }
        .run()
    }

    /// Without the model check the filter explains the calibration error by the depths:
    /// an estimate runs to `max_depth` (the divergence of §6.2.4 at 20–40 %).
    #[test]
    fn uncalibrated_k_drives_the_unchecked_filter_away() {
        let run = distorted(DepthSettings {
            model_check: false,
            ..DepthSettings::default()
        });
        assert!(run.worst > 10.0, "worst relative depth error {}", run.worst);
    }

    /// With the check the model error is detected (ε of tens of percent), the correction
    /// is withheld for the rest of the run, and the depths stay what the prediction
    /// alone gives (`adaptive = false`): bounded, and never further from the truth than
    /// the prediction alone.
    #[test]
    fn uncalibrated_k_is_detected_and_keeps_the_predicted_depths() {
        let run = distorted(DepthSettings::default());
        let eps = run.est.relative_model_error();
        assert!(eps > 0.1, "relative model error {eps}");
        let withheld = run.est.withheld_updates();
        assert!(withheld > 580, "only {withheld} of 600 periods withheld");
        let predicted = distorted(DepthSettings {
            adaptive: false,
            ..DepthSettings::default()
        });
        for (z, p) in run.est.depths().iter().zip(predicted.est.depths()) {
            assert!((z / p - 1.0).abs() < 0.05, "estimate {z} vs predicted {p}");
        }
        assert!(
            run.worst < predicted.worst + 0.05,
            "worst relative depth error {} (prediction only: {})",
            run.worst,
            predicted.worst
        );
    }

    /// A small calibration error (2 %) biases the depths by little: the check lets the
    /// correction run and the depths converge near the truth.
    #[test]
    fn small_calibration_error_still_adapts() {
        let run = Track {
            k_error: 0.02,
            ..Track::new(600, 0.0)
        }
        .run();
        for (z, t) in run.est.depths().iter().zip(&run.truth) {
            assert!((z / t - 1.0).abs() < 0.05, "estimate {z} vs {t}");
        }
    }
}
