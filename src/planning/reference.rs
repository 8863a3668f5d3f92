//! The time-varying reference Euclidean homography of §4.3.2, (4.46)–(4.50).

use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::{HelixParameters, HelixVariant, ReferenceRotation, ReferenceTranslation};

/// The planned scaled camera motion from `C_i` to `C_f` and the reference homography it
/// induces, `H_d(s) = R_d(s)ᵀ (I − ts_d(s) n_iᵀ)` (4.49), for `s ∈ [0, 1]`.
///
/// Boundary conditions (4.46), (4.50): `R_d(0) = I`, `ts_d(0) = 0`, `H_d(0) = I`;
/// `R_d(1) = R_f^i`, `ts_d(1) = ts_f^i`, `H_d(1) = H_i^f = R_f^{iT}(I − ts_f^i n_iᵀ)`
/// (4.47), for every variant.
///
/// This uses the reading of `THESIS-ERRATA.md` with (4.55) sign-corrected and the
/// transpose of (4.49) kept (not the alternative that keeps (4.55) as printed and drops
/// the transpose, which mirrors the helix and swaps the variant labels). Evaluating
/// outside `[0, 1]` extrapolates the formulas.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferencePath {
    variant: HelixVariant,
    rotation: ReferenceRotation,
    translation: ReferenceTranslation,
    ts_f_i: Vector3<f64>,
    n_i: Vector3<f64>,
}

impl ReferencePath {
    /// The path for `R_f^i` (rotation of `C_f` w.r.t. `C_i`), `ts_f^i = t_f^i / d_i`,
    /// the unit plane normal `n_i` in `C_i`, and a §4.3.3 variant. The inputs are used as
    /// given (see [`super::choose_plan`] for validation); `R_f^i` should be a rotation
    /// and `n_i` a unit vector.
    pub fn new(
        r_f_i: &Matrix3<f64>,
        ts_f_i: &Vector3<f64>,
        n_i: &Vector3<f64>,
        variant: HelixVariant,
    ) -> Self {
        let rotation = ReferenceRotation::new(r_f_i, variant.long_way());
        let translation = ReferenceTranslation::new(&rotation, ts_f_i, variant.convexity_flip());
        Self {
            variant,
            rotation,
            translation,
            ts_f_i: *ts_f_i,
            n_i: *n_i,
        }
    }

    /// The variant requested at construction (a variant without effect on this motion,
    /// e.g. the convexity flip of a line, gives the same path as the original).
    pub fn variant(&self) -> HelixVariant {
        self.variant
    }

    /// The scaled goal translation `ts_f^i` the path ends at.
    pub fn goal_translation(&self) -> Vector3<f64> {
        self.ts_f_i
    }

    /// The plane normal `n_i` in `C_i`.
    pub fn normal(&self) -> Vector3<f64> {
        self.n_i
    }

    /// The reference rotation (4.53).
    pub fn reference_rotation(&self) -> &ReferenceRotation {
        &self.rotation
    }

    /// The reference scaled translation (4.56)–(4.77).
    pub fn reference_translation(&self) -> &ReferenceTranslation {
        &self.translation
    }

    /// Eq. (4.53): `R_d(s)`, the planned camera orientation w.r.t. `C_i`.
    pub fn rotation(&self, s: f64) -> Matrix3<f64> {
        self.rotation.at(s)
    }

    /// `dR_d/ds`.
    pub fn rotation_derivative(&self, s: f64) -> Matrix3<f64> {
        self.rotation.derivative(s)
    }

    /// `ts_d(s)`: the planned camera origin in `C_i`, over `d_i`.
    pub fn translation(&self, s: f64) -> Vector3<f64> {
        self.translation.at(s)
    }

    /// `dts_d/ds`.
    pub fn translation_derivative(&self, s: f64) -> Vector3<f64> {
        self.translation.derivative(s)
    }

    /// Eq. (4.49): `H_d(s) = R_d(s)ᵀ (I − ts_d(s) n_iᵀ)`, mapping `m̃_i` to the planned
    /// `m̃_d(s)` up to scale (4.43).
    pub fn homography(&self, s: f64) -> Matrix3<f64> {
        let r = self.rotation(s);
        r.transpose() * (Matrix3::identity() - self.translation(s) * self.n_i.transpose())
    }

    /// `dH_d/ds = Ṙ_dᵀ (I − ts_d n_iᵀ) − R_dᵀ ṫs_d n_iᵀ` (derivative of (4.49)).
    pub fn homography_derivative(&self, s: f64) -> Matrix3<f64> {
        let r = self.rotation(s);
        let dr = self.rotation_derivative(s);
        dr.transpose() * (Matrix3::identity() - self.translation(s) * self.n_i.transpose())
            - r.transpose() * self.translation_derivative(s) * self.n_i.transpose()
    }

    /// The planned camera pose at `s` as `initial_from_planned`, with the translation in
    /// units of `d_i` (multiply by `d_i` for metres, as in the thesis' Fig. 6.2).
    pub fn scaled_pose(&self, s: f64) -> Isometry3<f64> {
        let rot = Rotation3::from_matrix_unchecked(self.rotation(s));
        Isometry3::from_parts(
            Translation3::from(self.translation(s)),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    /// Length of the scaled translation path over `s ∈ [0, 1]` (units of `d_i`).
    pub fn path_length_scaled(&self) -> f64 {
        self.translation.length()
    }

    /// `M_E^{Ci}` of (4.69) (or (4.77) when mirrored); `None` when the path is a line.
    pub fn helix_frame(&self) -> Option<Matrix4<f64>> {
        self.translation.helix_frame()
    }

    /// The helix parameters for the plan report.
    pub fn parameters(&self) -> HelixParameters {
        let theta = self.rotation.angle();
        let axis = self.rotation.axis();
        let rise = axis.map(|u| self.ts_f_i.dot(&u));
        HelixParameters {
            variant: self.variant,
            case: self.translation.case(),
            axis,
            angle_rad: theta,
            radius: self.translation.radius(),
            pitch: rise.map(|h| 2.0 * std::f64::consts::PI * h / theta),
            axis_point: self.translation.axis_point(),
            v_p: self.translation.v_p(),
            mirrored: self.translation.mirrored(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{rodrigues, rotation_angle, twist_exp, twist_log};
    use crate::planning::fixtures::{configuration, simulation_i, simulation_ii};
    use crate::planning::HelixCase;
    use nalgebra::Vector4;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    /// Eq. (4.47).
    fn h_if(r: &Matrix3<f64>, ts: &Vector3<f64>, n: &Vector3<f64>) -> Matrix3<f64> {
        r.transpose() * (Matrix3::identity() - ts * n.transpose())
    }

    /// `‖a − b‖ ≤ tol · max(1, ‖b‖)`.
    fn close_m(a: &Matrix3<f64>, b: &Matrix3<f64>, tol: f64) -> bool {
        (a - b).norm() <= tol * b.norm().max(1.0)
    }
    fn close_v(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) -> bool {
        (a - b).norm() <= tol * b.norm().max(1.0)
    }

    struct Config {
        name: &'static str,
        r: Matrix3<f64>,
        ts: Vector3<f64>,
        n: Vector3<f64>,
        case: HelixCase,
    }

    fn configs() -> Vec<Config> {
        let u = Vector3::new(0.3, -0.5, 0.8).normalize();
        let r = rodrigues(&u, 1.2);
        let r_pi = rodrigues(&u, PI);
        let r_small = rodrigues(&u, 1e-7);
        let n = Vector3::new(0.1, -0.2, 1.0).normalize();
        let ts = Vector3::new(0.4, -0.2, 0.3);
        let perp = u.cross(&Vector3::x()) * 0.5;
        let s1 = simulation_i();
        let s2 = simulation_ii();
        let c = |name, r, ts, case| Config {
            name,
            r,
            ts,
            n,
            case,
        };
        vec![
            c("general", r, ts, HelixCase::General),
            c("line", r, u * 0.7, HelixCase::Line),
            c("arc", r, perp, HelixCase::Arc),
            c(
                "pure rotation",
                r,
                Vector3::zeros(),
                HelixCase::PureRotation,
            ),
            c(
                "pure translation",
                Matrix3::identity(),
                ts,
                HelixCase::PureTranslation,
            ),
            c(
                "no motion",
                Matrix3::identity(),
                Vector3::zeros(),
                HelixCase::NoMotion,
            ),
            c("general at θ = π", r_pi, ts, HelixCase::General),
            c("arc at θ = π", r_pi, perp, HelixCase::Arc),
            c("line at θ = π", r_pi, u * -0.4, HelixCase::Line),
            c("general, θ = 1e-7", r_small, ts, HelixCase::General),
            Config {
                name: "simulation I",
                r: s1.r_f_i,
                ts: s1.ts_f_i,
                n: s1.n_i,
                case: HelixCase::General,
            },
            Config {
                name: "simulation II",
                r: s2.r_f_i,
                ts: s2.ts_f_i,
                n: s2.n_i,
                case: HelixCase::General,
            },
        ]
    }

    #[test]
    fn boundary_conditions_hold_for_every_variant_and_sub_case() {
        for c in configs() {
            let h = h_if(&c.r, &c.ts, &c.n);
            for v in HelixVariant::ALL {
                let p = ReferencePath::new(&c.r, &c.ts, &c.n, v);
                let what = format!("{} / {v}", c.name);
                assert_eq!(p.parameters().case, c.case, "{what}");
                assert_eq!(p.rotation(0.0), Matrix3::identity(), "{what}");
                assert_eq!(p.translation(0.0), Vector3::zeros(), "{what}");
                assert!(
                    close_m(&p.homography(0.0), &Matrix3::identity(), 1e-15),
                    "{what}"
                );
                assert!(
                    close_m(&p.rotation(1.0), &c.r, 1e-12),
                    "{what}: R_d(1) {}",
                    p.rotation(1.0)
                );
                assert!(
                    close_v(&p.translation(1.0), &c.ts, 1e-12),
                    "{what}: ts_d(1) {}",
                    p.translation(1.0)
                );
                assert!(close_m(&p.homography(1.0), &h, 1e-12), "{what}: H_d(1)");
            }
        }
    }

    #[test]
    fn printed_4_55_gives_the_inverse_rotation() {
        // THESIS-ERRATA: (4.55) as printed, [u]× = (Rᵀ − R)/(2 sin θ), yields −u.
        let r = rodrigues(&Vector3::new(0.2, 0.9, -0.4).normalize(), 2.0);
        let theta = rotation_angle(&r);
        let k = (r.transpose() - r) / (2.0 * theta.sin());
        let u_printed = Vector3::new(k[(2, 1)], k[(0, 2)], k[(1, 0)]);
        assert!((rodrigues(&u_printed, theta) - r.transpose()).norm() < 1e-12);
        assert!((rodrigues(&u_printed, theta) - r).norm() > 0.5);
        let p = ReferencePath::new(
            &r,
            &Vector3::new(0.1, 0.2, 0.3),
            &Vector3::z(),
            HelixVariant::Original,
        );
        assert!((p.parameters().axis.unwrap() + u_printed).norm() < 1e-12);
    }

    #[test]
    fn variants_without_effect_equal_the_original() {
        for c in configs() {
            let orig = ReferencePath::new(&c.r, &c.ts, &c.n, HelixVariant::Original);
            let flip = ReferencePath::new(&c.r, &c.ts, &c.n, HelixVariant::ConvexityFlip);
            let lw = ReferencePath::new(&c.r, &c.ts, &c.n, HelixVariant::LongWay);
            let lwf = ReferencePath::new(&c.r, &c.ts, &c.n, HelixVariant::LongWayConvexityFlip);
            let lines = matches!(
                c.case,
                HelixCase::Line
                    | HelixCase::PureRotation
                    | HelixCase::PureTranslation
                    | HelixCase::NoMotion
            );
            let no_rotation = matches!(c.case, HelixCase::PureTranslation | HelixCase::NoMotion);
            for k in 0..=10 {
                let s = k as f64 / 10.0;
                if lines {
                    assert_eq!(flip.homography(s), orig.homography(s), "{}", c.name);
                    assert_eq!(lwf.homography(s), lw.homography(s), "{}", c.name);
                }
                if no_rotation {
                    assert_eq!(lw.homography(s), orig.homography(s), "{}", c.name);
                }
            }
            assert_eq!(flip.parameters().mirrored, !lines, "{}", c.name);
        }
    }

    #[test]
    fn original_is_the_screw_motion_deterministic_cases() {
        for c in configs() {
            screw_identity(&c.r, &c.ts, &c.n, 1.7).unwrap_or_else(|e| panic!("{}: {e}", c.name));
        }
    }

    /// `d_i ts_d(s)`, `R_d(s)` of the original variant against `exp(s log T_f^i)`.
    fn screw_identity(
        r: &Matrix3<f64>,
        ts: &Vector3<f64>,
        n: &Vector3<f64>,
        d_i: f64,
    ) -> Result<(), String> {
        let p = ReferencePath::new(r, ts, n, HelixVariant::Original);
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
        let t = Isometry3::from_parts(Translation3::from(ts * d_i), rot);
        let tw = twist_log(&t);
        for k in 0..=20 {
            let s = k as f64 / 20.0;
            let e = twist_exp(&tw, s);
            let er = e.rotation.to_rotation_matrix().into_inner();
            let et = e.translation.vector;
            if !close_m(&p.rotation(s), &er, 1e-9) {
                return Err(format!("R_d({s}) = {} vs exp {}", p.rotation(s), er));
            }
            if !close_v(&(p.translation(s) * d_i), &et, 1e-9) {
                return Err(format!(
                    "d_i ts_d({s}) = {} vs exp {}",
                    p.translation(s) * d_i,
                    et
                ));
            }
        }
        Ok(())
    }

    /// The central difference of `f` at `s`.
    fn fd<T>(f: impl Fn(f64) -> T, s: f64) -> T
    where
        T: std::ops::Sub<Output = T> + std::ops::Div<f64, Output = T>,
    {
        let h = 1e-6;
        (f(s + h) - f(s - h)) / (2.0 * h)
    }

    proptest! {
        #[test]
        fn original_is_the_screw_motion((r, ts, n, _) in configuration(0.01..PI - 0.01), d_i in 0.2..3.0f64) {
            prop_assert!(screw_identity(&r, &ts, &n, d_i).is_ok(), "{:?}", screw_identity(&r, &ts, &n, d_i));
        }

        #[test]
        fn derivatives_match_finite_differences((r, ts, n, v) in configuration(0.05..PI), s in 0.0..1.0f64) {
            let p = ReferencePath::new(&r, &ts, &n, v);
            let tol = 1e-6;
            let dr = p.rotation_derivative(s);
            prop_assert!(close_m(&fd(|x| p.rotation(x), s), &dr, tol), "dR {dr}");
            let dt = p.translation_derivative(s);
            prop_assert!(close_v(&fd(|x| p.translation(x), s), &dt, tol), "dts {dt}");
            let dh = p.homography_derivative(s);
            prop_assert!(close_m(&fd(|x| p.homography(x), s), &dh, tol), "dH {dh}");
        }

        #[test]
        fn boundary_conditions_random((r, ts, n, v) in configuration(0.0..PI)) {
            let p = ReferencePath::new(&r, &ts, &n, v);
            prop_assert!(close_m(&p.homography(0.0), &Matrix3::identity(), 1e-15));
            prop_assert!(close_m(&p.homography(1.0), &h_if(&r, &ts, &n), 1e-12));
            prop_assert!(close_m(&p.rotation(1.0), &r, 1e-12));
            prop_assert!(close_v(&p.translation(1.0), &ts, 1e-12));
        }

        #[test]
        fn literal_4_71_matches_the_evaluated_helix((r, ts, n, v) in configuration(0.05..PI), s in 0.0..1.0f64) {
            let p = ReferencePath::new(&r, &ts, &n, v);
            let m = p.helix_frame().unwrap();
            let e = p.reference_translation().canonical_point(s).unwrap();
            let lit = m * Vector4::new(e.x, e.y, e.z, 1.0);
            prop_assert!(close_v(&lit.xyz(), &p.translation(s), 1e-10), "{} vs {}", lit.xyz(), p.translation(s));
        }

        /// Both unmirrored helices turn the camera origin about one and the same screw
        /// axis (through the origin of E) as the rotation turns: the long way goes round
        /// that axis the other way.
        #[test]
        fn unmirrored_helices_are_screws_about_one_axis((r, ts, n, _) in configuration(0.05..PI), s in 0.0..1.0f64) {
            let orig = ReferencePath::new(&r, &ts, &n, HelixVariant::Original);
            let lw = ReferencePath::new(&r, &ts, &n, HelixVariant::LongWay);
            let c = orig.parameters().axis_point.unwrap();
            prop_assert!(close_v(&lw.parameters().axis_point.unwrap(), &c, 1e-10));
            let u = orig.parameters().axis.unwrap();
            let ts_pu = u * ts.dot(&u);
            for p in [orig, lw] {
                let screw = c - p.rotation(s) * c + ts_pu * s;
                prop_assert!(close_v(&p.translation(s), &screw, 1e-10));
            }
        }

        /// (4.76)–(4.77): the flipped helix is the mirror image in the plane through C_i
        /// with normal v_p.
        #[test]
        fn convexity_flip_is_the_mirror_in_v_p((r, ts, n, v) in configuration(0.05..PI), s in 0.0..1.0f64) {
            let base = HelixVariant::from_flags(v.long_way(), false);
            let flipped = HelixVariant::from_flags(v.long_way(), true);
            let b = ReferencePath::new(&r, &ts, &n, base);
            let f = ReferencePath::new(&r, &ts, &n, flipped);
            let vp = b.parameters().v_p.unwrap();
            let mirror = Matrix3::identity() - vp * vp.transpose() * 2.0;
            prop_assert!(close_v(&f.translation(s), &(mirror * b.translation(s)), 1e-12));
            prop_assert_eq!(f.rotation(s), b.rotation(s));
            // Every unmirrored helix lies in the half space v_pᵀx ≥ 0 (§4.3.3).
            prop_assert!(vp.dot(&b.translation(s)) >= -1e-12);
        }
    }

    #[test]
    fn helix_parameters_follow_4_61_and_4_62() {
        let s = simulation_i();
        for v in HelixVariant::ALL {
            let p = ReferencePath::new(&s.r_f_i, &s.ts_f_i, &s.n_i, v);
            let hp = p.parameters();
            let u = hp.axis.unwrap();
            let ts_ou = s.ts_f_i - u * s.ts_f_i.dot(&u);
            let r = ts_ou.norm() / (2.0 * (hp.angle_rad / 2.0).sin());
            assert!((hp.radius - r).abs() < 1e-12);
            assert!(
                (hp.pitch.unwrap() * hp.angle_rad / (2.0 * PI) - s.ts_f_i.dot(&u)).abs() < 1e-12
            );
            // The start point (r, 0, 0) of E is C_i's origin: E's origin is r away.
            assert!((hp.axis_point.unwrap().norm() - r).abs() < 1e-12);
            assert_eq!(hp.variant, v);
            if v.long_way() {
                let o = ReferencePath::new(&s.r_f_i, &s.ts_f_i, &s.n_i, HelixVariant::Original)
                    .parameters();
                assert!((hp.angle_rad - (2.0 * PI - o.angle_rad)).abs() < 1e-12);
                assert!((hp.axis.unwrap() + o.axis.unwrap()).norm() < 1e-15);
            }
        }
    }

    #[test]
    fn path_length_matches_the_polyline() {
        for c in configs() {
            for v in HelixVariant::ALL {
                let p = ReferencePath::new(&c.r, &c.ts, &c.n, v);
                let n = 4000;
                let poly: f64 = (0..n)
                    .map(|k| {
                        (p.translation((k + 1) as f64 / n as f64)
                            - p.translation(k as f64 / n as f64))
                        .norm()
                    })
                    .sum();
                let len = p.path_length_scaled();
                assert!(
                    (poly - len).abs() <= 1e-6 * len.max(1e-9),
                    "{} / {v}: {poly} vs {len}",
                    c.name
                );
            }
        }
    }

    #[test]
    fn scaled_pose_matches_rotation_and_translation() {
        let s = simulation_ii();
        let p = ReferencePath::new(&s.r_f_i, &s.ts_f_i, &s.n_i, HelixVariant::LongWay);
        let pose = p.scaled_pose(0.37);
        assert!(close_m(
            &pose.rotation.to_rotation_matrix().into_inner(),
            &p.rotation(0.37),
            1e-14
        ));
        assert_eq!(pose.translation.vector, p.translation(0.37));
    }
}
