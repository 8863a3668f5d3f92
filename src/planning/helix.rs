//! The reference scaled translation of §4.3.2.2: the helix (4.56)–(4.71), its degenerate
//! sub-cases (4.72)–(4.75) and the convexity flip (4.76)–(4.77).

use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use super::{HelixVariant, ReferenceRotation};

/// Relative tolerance deciding the sub-cases: a component `x` of `ts_f^i` counts as zero
/// when `|x| < SUBCASE_TOL · max(1, |ts_f^i|)` (`ts` is dimensionless, in units of
/// `d_i`). The sub-case only labels the path and picks a formula; both formulas agree
/// in the limit and keep `ts_d(1) = ts_f^i` exactly, so the choice near the threshold
/// is harmless. The rotation is "zero" when [`crate::geometry::axis_angle`] finds no
/// axis (θ < 1e-12).
pub const SUBCASE_TOL: f64 = 1e-12;

/// Which shape `ts_d(s)` takes (§4.3.2.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HelixCase {
    /// Sub-case 1: `ts_pu ≠ 0`, `ts_ou ≠ 0`, a helix (4.56)–(4.71).
    General,
    /// Sub-case 2: `ts_ou = 0`, the helix degenerates into the line (4.72).
    Line,
    /// Sub-case 3: `ts_pu = 0`, the helix degenerates into the arc (4.73).
    Arc,
    /// §4.3.2.2.1: `ts_f^i = 0`, rotation only (4.74).
    PureRotation,
    /// §4.3.2.2.2: θ = 0, translation along the line `s ts_f^i` (4.75).
    PureTranslation,
    /// `R_f^i = I` and `ts_f^i = 0`: initial and goal views coincide.
    NoMotion,
}

/// The helix parameters of a plan, for the plan report. Lengths are scaled (units of
/// `d_i`); multiply by `d_i` for metres (4.63).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HelixParameters {
    /// The variant the path was built with.
    pub variant: HelixVariant,
    /// Which sub-case of §4.3.2.2 applies.
    pub case: HelixCase,
    /// Unit axis `u` of the rotation and of the helix (after (4.78) for the long way),
    /// in `C_i`; `None` when there is no rotation.
    pub axis: Option<Vector3<f64>>,
    /// Total angle θ in radians (after (4.78) for the long way).
    pub angle_rad: f64,
    /// Eq. (4.62): `r = |ts_ou| / (2 sin(θ/2))`; 0 when the path is a line.
    pub radius: f64,
    /// Eq. (4.61): `p = 2π (ts_f^{iT} u) / θ`; `None` when θ = 0. Positive: right helix.
    pub pitch: Option<f64>,
    /// Origin of the canonical frame `E` in `C_i` (a point of the helix axis), from
    /// (4.69) or (4.77); `None` when the path is a line.
    pub axis_point: Option<Vector3<f64>>,
    /// `v_p` of (4.64) in `C_i`; `None` when `ts_ou = 0` or there is no rotation.
    pub v_p: Option<Vector3<f64>>,
    /// True when the convexity flip (4.76)–(4.77) was applied (false where it has no
    /// effect: lines and pure rotations).
    pub mirrored: bool,
}

/// What a helix needs beyond `ts_f^i`: the frame `G` of (4.64)–(4.65) and the sizes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct HelixGeometry {
    /// `R_G^{Ci} = [v_p, v_t⊥u, u]` (4.65): the axes of `G` in `C_i`.
    basis: Matrix3<f64>,
    /// `|ts_ou|` (4.59), the chord of the projected arc.
    chord: f64,
    /// `ts_f^{iT} u` (4.58), the rise along the axis (`p θ / 2π`).
    rise: f64,
    /// θ / 2.
    half_angle: f64,
    /// (4.76) applied: the x coordinate in `G` is negated.
    mirrored: bool,
}

/// `ts_d(s)`, the reference scaled translation (origin of the planned camera frame in
/// `C_i`, over `d_i`), `s ∈ [0, 1]`, with `ts_d(0) = 0` and `ts_d(1) = ts_f^i` (4.50).
///
/// Frames as in `THESIS-ERRATA.md` ("Reading that works for (4.64)–(4.71)"):
/// `G` has origin at `C_i` and axes `[v_p, v_t⊥u, u]` in `C_i` ((4.64), `M_G^{Ci}` maps
/// `G` to `C_i`); `E` has origin `ts_E^G = (−r cos(θ/2), r sin(θ/2), 0)` in `G` (4.66)
/// and axes `R_E^G = Rz(−θ/2)` in `G` ((4.67) as printed), so `M_E^G` maps `E` to `G`.
/// With `u` from the corrected (4.55) the original helix is the screw motion
/// `exp(s log T_f^i)`.
///
/// Evaluation: (4.70)–(4.71) give, in `G`,
/// `x = r(cos(θs − θ/2) − cos(θ/2))`, `y = r(sin(θs − θ/2) + sin(θ/2))`, `z = s ts_f^{iT}u`;
/// with `r = |ts_ou| / (2 sin(θ/2))` these are computed in the equivalent product form
/// `x = |ts_ou| sin(θs/2) sin(θ(1−s)/2) / sin(θ/2)`,
/// `y = |ts_ou| sin(θs/2) cos(θ(1−s)/2) / sin(θ/2)`, which does not lose precision to the
/// cancellation of two terms of size `r` when θ is small (`r → ∞`). [`Self::helix_frame`]
/// gives the literal `M_E^{Ci}` of (4.69)/(4.77); a test checks that both agree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceTranslation {
    case: HelixCase,
    ts: Vector3<f64>,
    helix: Option<HelixGeometry>,
}

impl ReferenceTranslation {
    /// The path for `ts_f^i`, turning with `rotation` (whose axis and angle already
    /// include (4.78) when the long way applies). `convexity_flip` requests (4.76)–(4.77);
    /// it has no effect, and the path equals the original, when the path is a line
    /// ([`HelixCase::Line`], [`HelixCase::PureTranslation`], [`HelixCase::PureRotation`],
    /// [`HelixCase::NoMotion`]).
    pub fn new(rotation: &ReferenceRotation, ts_f_i: &Vector3<f64>, convexity_flip: bool) -> Self {
        let ts = *ts_f_i;
        let tol = SUBCASE_TOL * ts.norm().max(1.0);
        let Some(u) = rotation.axis() else {
            let case = if ts.norm() < tol {
                HelixCase::NoMotion
            } else {
                HelixCase::PureTranslation
            };
            return Self {
                case,
                ts,
                helix: None,
            };
        };
        if ts.norm() < tol {
            return Self {
                case: HelixCase::PureRotation,
                ts,
                helix: None,
            };
        }
        // (4.58)–(4.59); the split does not depend on the sign of u.
        let rise = ts.dot(&u);
        let ts_ou = ts - u * rise;
        let chord = ts_ou.norm();
        if chord < tol {
            return Self {
                case: HelixCase::Line,
                ts,
                helix: None,
            };
        }
        let case = if rise.abs() < tol {
            HelixCase::Arc
        } else {
            HelixCase::General
        };
        // (4.64): v_t⊥u = ts_ou/|ts_ou|, v_p = v_t⊥u ∧ u.
        let v_t = ts_ou / chord;
        let v_p = v_t.cross(&u);
        let basis = Matrix3::from_columns(&[v_p, v_t, u]);
        let helix = HelixGeometry {
            basis,
            chord,
            rise,
            half_angle: 0.5 * rotation.angle(),
            mirrored: convexity_flip,
        };
        Self {
            case,
            ts,
            helix: Some(helix),
        }
    }

    /// The sub-case of §4.3.2.2.
    pub fn case(&self) -> HelixCase {
        self.case
    }

    /// `ts_d(s)`. Lines ((4.72), (4.75), and the pure rotation (4.74), where `ts_f^i`
    /// is below [`SUBCASE_TOL`]) give `s ts_f^i`. The arc (4.73) is (4.70) with `p = 0`;
    /// the sub-tolerance rise is kept so that `ts_d(1) = ts_f^i` stays exact.
    pub fn at(&self, s: f64) -> Vector3<f64> {
        match &self.helix {
            None => self.ts * s,
            Some(h) => {
                let a = h.half_angle;
                let k = h.chord / a.sin();
                let x = k * (a * s).sin() * (a * (1.0 - s)).sin();
                let y = k * (a * s).sin() * (a * (1.0 - s)).cos();
                let x = if h.mirrored { -x } else { x };
                h.basis * Vector3::new(x, y, h.rise * s)
            }
        }
    }

    /// `dts_d/ds` in closed form: in `G`, `(±rθ sin(θ(1−2s)/2), rθ cos(θ(1−2s)/2),
    /// ts_f^{iT}u)` for the helix (the derivative of (4.70) rotated by (4.67)), `ts_f^i`
    /// for lines. Its norm is constant in `s`.
    pub fn derivative(&self, s: f64) -> Vector3<f64> {
        match &self.helix {
            None => self.ts,
            Some(h) => {
                let a = h.half_angle;
                let speed = h.chord * a / a.sin(); // r θ
                let c = a * (1.0 - 2.0 * s);
                let dx = speed * c.sin();
                let dx = if h.mirrored { -dx } else { dx };
                h.basis * Vector3::new(dx, speed * c.cos(), h.rise)
            }
        }
    }

    /// Length of the scaled path over `s ∈ [0, 1]`: `sqrt((rθ)² + (ts_f^{iT}u)²)` for a
    /// helix (constant speed in `s`), `|ts_f^i|` for a line.
    pub fn length(&self) -> f64 {
        self.derivative(0.0).norm()
    }

    /// Eq. (4.62): `r`; 0 for lines.
    pub fn radius(&self) -> f64 {
        self.helix
            .map_or(0.0, |h| h.chord / (2.0 * h.half_angle.sin()))
    }

    /// `v_p` of (4.64) in `C_i`, when there is a helix.
    pub fn v_p(&self) -> Option<Vector3<f64>> {
        self.helix.map(|h| h.basis.column(0).into_owned())
    }

    /// True when the convexity flip is in effect.
    pub fn mirrored(&self) -> bool {
        self.helix.is_some_and(|h| h.mirrored)
    }

    /// `M_E^{Ci} = M_G^{Ci} M_E^G` (4.65)–(4.69), or `M_G^{Ci} S M_E^G` (4.76)–(4.77)
    /// when mirrored: maps homogeneous coordinates in `E` to `C_i`. `None` for lines.
    pub fn helix_frame(&self) -> Option<Matrix4<f64>> {
        let h = self.helix?;
        let a = h.half_angle;
        let r = self.radius();
        let mut m_g = Matrix4::identity();
        m_g.fixed_view_mut::<3, 3>(0, 0).copy_from(&h.basis);
        let mut m_e = Matrix4::identity();
        // (4.67) as printed: Rz(−θ/2).
        #[rustfmt::skip]
        let r_e = Matrix3::new(
            a.cos(), a.sin(), 0.0,
            -a.sin(), a.cos(), 0.0,
            0.0, 0.0, 1.0,
        );
        m_e.fixed_view_mut::<3, 3>(0, 0).copy_from(&r_e);
        // (4.66)
        m_e.fixed_view_mut::<3, 1>(0, 3)
            .copy_from(&Vector3::new(-r * a.cos(), r * a.sin(), 0.0));
        let s = if h.mirrored {
            Matrix4::from_diagonal(&Vector4::new(-1.0, 1.0, 1.0, 1.0))
        } else {
            Matrix4::identity()
        };
        Some(m_g * s * m_e)
    }

    /// Origin of `E` in `C_i` (a point of the helix axis), when there is a helix.
    pub fn axis_point(&self) -> Option<Vector3<f64>> {
        self.helix_frame()
            .map(|m| m.fixed_view::<3, 1>(0, 3).into_owned())
    }

    /// Eq. (4.70): the point of the helix at `s` in the canonical frame `E`
    /// (`(r cos θs, r sin θs, p θ s / 2π)`), when there is a helix.
    pub fn canonical_point(&self, s: f64) -> Option<Vector3<f64>> {
        let h = self.helix?;
        let r = self.radius();
        let g = 2.0 * h.half_angle * s;
        Some(Vector3::new(r * g.cos(), r * g.sin(), h.rise * s))
    }
}
