//! The auxiliary view of a planar target (thesis §3.3.3, second bullet): the third view
//! that chooses between the two decompositions of the initial–goal homography. The true
//! candidate's normal `n_i` is shared by the (I_i, I_a) pair; the wrong one lies in the
//! plane of `n_i` and that pair's translation, so a view whose translation from the
//! initial camera lies in the plane of `n_i` and the goal's translation (the goal view
//! itself, or one on the line through both cameras) cannot separate them.
//!
//! - A given `poses.auxiliary` is reconstructed with the initial and goal views on exact
//!   projections ([`separation`]): a view that cannot separate the candidates is refused,
//!   with the margin and a view that does; one that separates them by less than
//!   [`WARN_MARGIN_DEG`] is a warning.
//! - Without one, [`choose`] turns the goal camera about an axis through the target's
//!   centroid, perpendicular to the goal's optical axis (eight directions in its image
//!   plane, every 45° from its x axis), by the smallest angle of [`TURNS_DEG`] whose view
//!   keeps every point [`EDGE_MARGIN_PX`] inside the image, in front of the camera, is
//!   reachable (the caller's test: on an arm, inverse kinematics within the limits), and
//!   separates the candidates by at least [`AUTO_MARGIN_DEG`] (or by half their own
//!   angle when they are closer: [`Separation::wanted_deg`]). The turn keeps the
//!   centroid at the goal's depth and pixel.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector2, Vector3};

use super::{fe, FieldError, RobotScenario};
use crate::geometry::Camera;
use crate::outcome::AuxiliaryView;
use crate::robot::{solve_ik, JointKind, JointVector, Kinematics};
use crate::sensing::ProjectedSensor;
use crate::twoview::{self, PlanarOptions, TwoViewError};

/// The separation (deg) an automatic auxiliary view must give the two candidates on
/// exact data: nine times the run's own tie margin
/// ([`twoview::MIN_NORMAL_MARGIN_RAD`], 0.57°). The shipped planar scenarios' views
/// give 5.6–63° (`reconstruction.disambiguation_margin_deg`).
pub const AUTO_MARGIN_DEG: f64 = 5.0;

/// A given auxiliary view separating the candidates by less than this (deg, exact data),
/// or less than a quarter of their own angle, is warned about: pixel noise of a few
/// tenths of a pixel can make it a tie.
pub const WARN_MARGIN_DEG: f64 = 2.0;

/// The turns (deg) tried, smallest first.
pub const TURNS_DEG: [f64; 14] = [
    2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0,
];

/// Directions of the turn's axis in the goal camera's image plane (deg from its x axis).
const AXIS_DIRECTIONS_DEG: [f64; 8] = [0.0, 90.0, 180.0, 270.0, 45.0, 135.0, 225.0, 315.0];

/// How far inside the image every point of an automatic auxiliary view stays (px).
pub const EDGE_MARGIN_PX: f64 = 10.0;

/// How the candidates fare with an auxiliary view, on exact data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Separation {
    /// How much worse the rejected candidate matches (deg); `None` when nothing had to
    /// be separated (one candidate left by the positive-depth test, or a pure rotation).
    pub margin_deg: Option<f64>,
    /// A pure rotation between the initial and goal views whose normal this view leaves
    /// ambiguous (the run then takes the more fronto-parallel one, see
    /// [`PlanarOptions::accept_ambiguous_pure_rotation_normal`]).
    pub normal_ambiguous: bool,
    /// The angle (deg) between the two candidates' normals themselves (`None`: a single
    /// candidate, or a pure rotation). No auxiliary view separates them by more: the
    /// rejected candidate's best match is at most this far from the true normal.
    pub candidates_deg: Option<f64>,
}

impl Separation {
    /// The separation an automatic choice must reach (deg): [`AUTO_MARGIN_DEG`], or half
    /// the candidates' own angle when that is smaller (a translation close to the
    /// normal makes the two nearly one).
    pub fn wanted_deg(&self) -> f64 {
        self.candidates_deg
            .map_or(AUTO_MARGIN_DEG, |c| AUTO_MARGIN_DEG.min(c / 2.0))
    }

    /// Whether the view serves as an automatic choice.
    fn suffices(&self) -> bool {
        !self.normal_ambiguous && self.margin_deg.is_none_or(|m| m >= self.wanted_deg())
    }
}

/// The reconstruction of §3.3 on the exact, undistorted projections of `points` in the
/// three views, with the run's options.
pub fn separation(
    camera: &Camera,
    points: &[Point3<f64>],
    initial: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    auxiliary: &Isometry3<f64>,
) -> Result<Separation, TwoViewError> {
    let k = &camera.intrinsics;
    let ideal = |pose: &Isometry3<f64>| -> Option<Vec<Vector2<f64>>> {
        let camera_from_target = pose.inverse();
        points
            .iter()
            .map(|p| {
                let pc = camera_from_target * p;
                (pc.z > 0.0).then(|| k.normalized_to_pixel(Vector2::new(pc.x, pc.y) / pc.z))
            })
            .collect()
    };
    let (Some(p_i), Some(p_f), Some(p_a)) = (ideal(initial), ideal(goal), ideal(auxiliary)) else {
        return Err(TwoViewError::NoPhysicalSolution { view: "auxiliary" });
    };
    let options = PlanarOptions {
        accept_ambiguous_pure_rotation_normal: true,
        ..Default::default()
    };
    let rec = twoview::reconstruct_planar_with(k, &p_i, &p_f, &p_a, &options)?;
    Ok(Separation {
        margin_deg: rec.normal_margin_rad.map(f64::to_degrees),
        normal_ambiguous: rec.normal_ambiguous,
        candidates_deg: candidates_deg(points, initial, goal),
    })
}

/// The angle (deg) between the normals of the two candidates the positive-depth test
/// leaves to the initial–goal homography of the true poses, `H = R_i^f + t_i^f n_iᵀ / d_i`
/// (3.21); `None` for one candidate or a pure rotation.
fn candidates_deg(
    points: &[Point3<f64>],
    initial: &Isometry3<f64>,
    goal: &Isometry3<f64>,
) -> Option<f64> {
    // The target's plane z = 0 of T in C_i: n_i away from the camera, d_i its distance.
    let initial_from_target = initial.inverse();
    let toward = initial_from_target.rotation * Vector3::z();
    let origin = initial_from_target.translation.vector;
    let side = toward.dot(&origin);
    let n_i = if side >= 0.0 { toward } else { -toward };
    let d_i = side.abs();
    if d_i < 1e-12 {
        return None;
    }
    let goal_from_initial = goal.inverse() * initial;
    let h = goal_from_initial.rotation.to_rotation_matrix().into_inner()
        + goal_from_initial.translation.vector * n_i.transpose() / d_i;
    let twoview::HomographyMotion::General(solutions) = twoview::decompose(&h).ok()? else {
        return None;
    };
    let m_i: Vec<Vector3<f64>> = points
        .iter()
        .map(|p| {
            let pc = initial_from_target * p;
            pc.coords / pc.z
        })
        .collect();
    let left = twoview::prune_positive_depth(&solutions, &m_i);
    match left.as_slice() {
        [a, b] => Some(twoview::normal_angle(&a.normal_initial, &b.normal_initial).to_degrees()),
        _ => None,
    }
}

/// An auxiliary view chosen by [`choose`].
#[derive(Debug, Clone, PartialEq)]
pub struct AuxiliaryChoice {
    /// The view's camera pose in T.
    pub target_from_camera: Isometry3<f64>,
    /// The goal camera turned by this angle (deg) ...
    pub turn_deg: f64,
    /// ... about this axis (unit, in the goal camera's frame) through `pivot_m` (the
    /// target's centroid, in T).
    pub axis_goal: [f64; 3],
    pub pivot_m: [f64; 3],
    /// The separation of the candidates it gives on exact data (deg; `None`: nothing
    /// to separate).
    pub margin_deg: Option<f64>,
    /// No turn separated a pure rotation's normal: the smallest usable one is taken,
    /// and the run picks the more fronto-parallel normal.
    pub normal_ambiguous: bool,
}

impl AuxiliaryChoice {
    /// For the summary's `auxiliary_view`.
    pub fn summary(&self) -> AuxiliaryView {
        AuxiliaryView {
            turn_deg: self.turn_deg,
            axis_goal: self.axis_goal,
            pivot_m: self.pivot_m,
            margin_deg: self.margin_deg,
            normal_ambiguous: self.normal_ambiguous,
            position_m: self.target_from_camera.translation.vector.into(),
        }
    }

    /// In words, for `validate --explain`.
    pub fn describe(&self) -> String {
        format!(
            "chosen automatically: the goal view turned {}° about [{:.3}, {:.3}, {:.3}] (goal camera frame) through the target's centroid, separating the two decompositions by {}",
            self.turn_deg,
            self.axis_goal[0],
            self.axis_goal[1],
            self.axis_goal[2],
            self.margin_deg
                .map_or("(a single candidate)".to_owned(), |m| format!("{m:.2}°"))
        )
    }
}

/// The goal camera turned by `turn_deg` about the axis at `direction_deg` in its image
/// plane, through `pivot` (T).
pub fn turned(
    goal: &Isometry3<f64>,
    pivot: &Point3<f64>,
    direction_deg: f64,
    turn_deg: f64,
) -> (Isometry3<f64>, Vector3<f64>) {
    let d = direction_deg.to_radians();
    let axis_goal = Vector3::new(d.cos(), d.sin(), 0.0);
    let axis = Unit::new_normalize(goal.rotation * axis_goal);
    let turn = UnitQuaternion::from_axis_angle(&axis, turn_deg.to_radians());
    let eye = pivot + turn * (Point3::from(goal.translation.vector) - pivot);
    (
        Isometry3::from_parts(Translation3::from(eye.coords), turn * goal.rotation),
        axis_goal,
    )
}

/// The smallest turn of the goal view that serves as the auxiliary view (module
/// documentation); `reachable` says why a pose cannot be taken (`Err`), e.g. on an arm.
/// `Err`: no turn served, with what stopped the last ones tried.
pub fn choose(
    camera: &Camera,
    points: &[Point3<f64>],
    initial: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    reachable: &mut dyn FnMut(&Isometry3<f64>) -> Result<(), String>,
) -> Result<AuxiliaryChoice, String> {
    let pivot = Point3::from(
        points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / points.len().max(1) as f64,
    );
    let sensor = ProjectedSensor::new(camera.clone(), points.to_vec(), 0.0, 0);
    let (w, h) = (camera.width as f64, camera.height as f64);
    let in_view = |pose: &Isometry3<f64>| -> Result<(), String> {
        let px = sensor
            .project_exact(pose)
            .map_err(|e| format!("a point is not seen ({e})"))?;
        let worst = px
            .iter()
            .map(|p| p.x.min(p.y).min(w - p.x).min(h - p.y))
            .fold(f64::INFINITY, f64::min);
        if worst < EDGE_MARGIN_PX {
            return Err(format!(
                "a point comes {worst:.1} px from the image border (at least {EDGE_MARGIN_PX} px wanted)"
            ));
        }
        Ok(())
    };
    let mut fallback: Option<AuxiliaryChoice> = None;
    let mut last_reasons: Vec<String> = Vec::new();
    for turn in TURNS_DEG {
        for direction in AXIS_DIRECTIONS_DEG {
            let (pose, axis_goal) = turned(goal, &pivot, direction, turn);
            let why = in_view(&pose)
                .and_then(|()| reachable(&pose))
                .and_then(|()| {
                    separation(camera, points, initial, goal, &pose).map_err(|e| e.to_string())
                });
            match why {
                Ok(sep) => {
                    let choice = AuxiliaryChoice {
                        target_from_camera: pose,
                        turn_deg: turn,
                        axis_goal: axis_goal.into(),
                        pivot_m: pivot.coords.into(),
                        margin_deg: sep.margin_deg,
                        normal_ambiguous: sep.normal_ambiguous,
                    };
                    if sep.suffices() {
                        return Ok(choice);
                    }
                    if sep.normal_ambiguous && fallback.is_none() {
                        fallback = Some(choice);
                    }
                    if let Some(m) = sep.margin_deg {
                        last_reasons.push(format!(
                            "{turn}° about {direction}°: separates by {m:.2}° only (wanted: {:.2}°)",
                            sep.wanted_deg()
                        ));
                    }
                }
                Err(reason) => last_reasons.push(format!("{turn}° about {direction}°: {reason}")),
            }
        }
    }
    fallback.ok_or_else(|| {
        let n = last_reasons.len();
        format!(
            "no turn of the goal view by {}–{}° about the target's centroid serves as the auxiliary view (last tried: {})",
            TURNS_DEG[0],
            TURNS_DEG[TURNS_DEG.len() - 1],
            last_reasons[n.saturating_sub(2)..].join("; ")
        )
    })
}

/// `poses.auxiliary` absent: [`choose`], on an arm among the views its inverse
/// kinematics reaches within the joint limits (less the run's limit tolerance), and the
/// arm's joints for it.
pub(super) fn choose_for(
    camera: &Camera,
    points: &[Point3<f64>],
    initial: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    robot: Option<&mut RobotScenario>,
) -> Result<AuxiliaryChoice, String> {
    let why_none = |e: String| {
        format!("missing, and none could be chosen: {e}; give one (a view of the target out of the plane through the initial and goal cameras that contains the target's normal)")
    };
    match robot {
        None => choose(camera, points, initial, goal, &mut |_| Ok(())).map_err(why_none),
        Some(r) => {
            let choice = choose(camera, points, initial, goal, &mut |pose| {
                joints_for(r, pose).map(|_| ())
            })
            .map_err(why_none)?;
            r.q_auxiliary = Some(joints_for(r, &choice.target_from_camera)?);
            Ok(choice)
        }
    }
}

/// The arm's joints that put the camera at `target_from_camera`, nearest the goal's,
/// clear of the joint limits by the run's tolerance.
fn joints_for(
    r: &RobotScenario,
    target_from_camera: &Isometry3<f64>,
) -> Result<JointVector, String> {
    let cfg = &r.config;
    let tip = cfg.world_from_target * target_from_camera * cfg.tip_from_camera.inverse();
    let kin = Kinematics::new(&cfg.model);
    let q = solve_ik(&cfg.model, &kin, &tip, &r.q_goal).map_err(|e| format!("the arm: {e}"))?;
    for (i, j) in cfg.model.joints.iter().enumerate() {
        let tol = match j.kind {
            JointKind::Revolute => cfg.limit_tolerance,
            JointKind::Prismatic => cfg.limit_tolerance_m,
        };
        if q[i] < j.lower + tol || q[i] > j.upper - tol {
            return Err(format!("the arm: joint `{}` at its limit", j.name));
        }
    }
    Ok(q)
}

/// A given `poses.auxiliary` (its camera `views.2`): refused when it cannot separate
/// the candidates on exact data, a warning when it separates them by less than
/// [`WARN_MARGIN_DEG`]; both say what to change.
pub(super) fn check_given(
    camera: &Camera,
    points: &[Point3<f64>],
    views: (&Isometry3<f64>, &Isometry3<f64>, &Isometry3<f64>),
    robot: Option<&RobotScenario>,
    errs: &mut Vec<FieldError>,
    warnings: &mut Vec<String>,
) {
    let (initial, goal, given) = views;
    let remedy = || -> String {
        let choice = match robot {
            None => choose(camera, points, initial, goal, &mut |_| Ok(())),
            Some(r) => choose(camera, points, initial, goal, &mut |pose| {
                joints_for(r, pose).map(|_| ())
            }),
        };
        match choice {
            Ok(c) => format!(
                "move it out of the plane through the initial and goal cameras that contains the target's normal, or remove `poses.auxiliary` and one is chosen: here the goal view turned {}° about an axis through the target's centroid, separating them by {} (`servocell validate --explain` prints it)",
                c.turn_deg,
                c.margin_deg
                    .map_or("a single candidate".to_owned(), |m| format!("{m:.1}°"))
            ),
            Err(_) => "move it out of the plane through the initial and goal cameras that contains the target's normal (the goal view itself cannot serve)".to_owned(),
        }
    };
    match separation(camera, points, initial, goal, given) {
        Err(e) => errs.push(fe(
            "poses.auxiliary",
            format!(
                "this view cannot choose between the two decompositions of the initial–goal homography, even on exact projections ({e}): {}",
                remedy()
            ),
        )),
        Ok(Separation {
            margin_deg: Some(m),
            candidates_deg,
            ..
        }) if m < WARN_MARGIN_DEG.min(candidates_deg.unwrap_or(f64::INFINITY) / 4.0) => warnings.push(format!(
            "poses.auxiliary separates the two decompositions of the homography by {m:.2}° on exact projections (the candidates are {:.2}° apart; at least {WARN_MARGIN_DEG}° or a quarter of that is advisable, the run refuses below {:.2}°): pixel noise can make them a tie; {}",
            candidates_deg.unwrap_or(f64::NAN),
            twoview::MIN_NORMAL_MARGIN_RAD.to_degrees(),
            remedy()
        )),
        Ok(_) => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Intrinsics;

    fn camera() -> Camera {
        Camera::vga(Intrinsics {
            fx: 800.0,
            fy: 800.0,
            skew: 0.0,
            cx: 320.0,
            cy: 240.0,
        })
    }

    fn square() -> Vec<Point3<f64>> {
        [
            (-0.1, -0.1),
            (0.1, -0.1),
            (0.1, 0.1),
            (-0.1, 0.1),
            (0.03, -0.05),
        ]
        .iter()
        .map(|&(x, y)| Point3::new(x, y, 0.0))
        .collect()
    }

    /// A camera at `eye` (T) looking at the origin, its x axis along T's x.
    fn looking_at_origin(eye: Vector3<f64>) -> Isometry3<f64> {
        let z = (-eye).normalize();
        let x = (Vector3::x() - z * z.x).normalize();
        let y = z.cross(&x);
        let r =
            nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
        Isometry3::from_parts(
            Translation3::from(eye),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }

    /// The goal view itself cannot separate the candidates; the chosen turn does, by at
    /// least the stated margin, with every point inside the image; it is the smallest.
    #[test]
    fn the_goal_view_is_refused_and_the_smallest_separating_turn_taken() {
        let (cam, pts) = (camera(), square());
        let goal = looking_at_origin(Vector3::new(0.02, -0.01, 0.6));
        let initial = looking_at_origin(Vector3::new(0.25, 0.15, 0.7));
        assert!(separation(&cam, &pts, &initial, &goal, &goal).is_err());
        let choice = choose(&cam, &pts, &initial, &goal, &mut |_| Ok(())).unwrap();
        let m = choice.margin_deg.expect("two candidates");
        assert!(m >= AUTO_MARGIN_DEG, "{choice:?}");
        let again = separation(&cam, &pts, &initial, &goal, &choice.target_from_camera).unwrap();
        assert_eq!(again.margin_deg, Some(m));
        // The centroid keeps its depth: the camera turned about it.
        let c = Point3::from(Vector3::from(choice.pivot_m));
        let d = |p: &Isometry3<f64>| (Point3::from(p.translation.vector) - c).norm();
        assert!((d(&goal) - d(&choice.target_from_camera)).abs() < 1e-12);
        // No smaller turn serves.
        for turn in TURNS_DEG.iter().filter(|t| **t < choice.turn_deg) {
            for dir in AXIS_DIRECTIONS_DEG {
                let (pose, _) = turned(&goal, &c, dir, *turn);
                let sep = separation(&cam, &pts, &initial, &goal, &pose);
                assert!(
                    sep.as_ref().map_or(true, |s| !s.suffices()),
                    "{turn}° about {dir}° serves: {sep:?}"
                );
            }
        }
    }

    /// An arm that cannot reach any turned view: no choice, and the reason says so.
    #[test]
    fn no_reachable_turn_is_an_error_with_the_reason() {
        let (cam, pts) = (camera(), square());
        let goal = looking_at_origin(Vector3::new(0.0, 0.0, 0.6));
        let initial = looking_at_origin(Vector3::new(0.25, 0.15, 0.7));
        let e = choose(&cam, &pts, &initial, &goal, &mut |_| {
            Err("out of the arm's reach".into())
        })
        .unwrap_err();
        assert!(e.contains("out of the arm's reach"), "{e}");
    }

    proptest::proptest! {
        /// For views about a planar target, an auxiliary view is found, and with it the
        /// reconstruction of the exact views recovers the target's true normal in the
        /// initial camera (the candidate the turn must single out).
        #[test]
        fn a_chosen_view_recovers_the_true_normal(
            gx in -0.1f64..0.1, gy in -0.1f64..0.1, gz in 0.4f64..0.9,
            ix in -0.4f64..0.4, iy in -0.4f64..0.4, iz in 0.4f64..1.0,
        ) {
            let (cam, pts) = (camera(), square());
            let goal = looking_at_origin(Vector3::new(gx, gy, gz));
            let initial = looking_at_origin(Vector3::new(ix, iy, iz));
            let choice = choose(&cam, &pts, &initial, &goal, &mut |_| Ok(()));
            proptest::prop_assert!(choice.is_ok(), "{choice:?}");
            let choice = choice.unwrap();
            let px = |pose: &Isometry3<f64>| -> Vec<Vector2<f64>> {
                pts.iter()
                    .map(|p| {
                        let pc = pose.inverse() * p;
                        cam.intrinsics.normalized_to_pixel(Vector2::new(pc.x, pc.y) / pc.z)
                    })
                    .collect()
            };
            let options = PlanarOptions { accept_ambiguous_pure_rotation_normal: true, ..Default::default() };
            let rec = twoview::reconstruct_planar_with(
                &cam.intrinsics, &px(&initial), &px(&goal), &px(&choice.target_from_camera), &options,
            ).unwrap();
            // The plane z = 0 of T seen from the initial camera (either orientation).
            let truth = initial.rotation.inverse() * Vector3::z();
            let n = rec.solution.normal_initial;
            let angle = n.angle(&truth).min(n.angle(&-truth));
            if !rec.normal_ambiguous {
                proptest::prop_assert!(angle < 1e-6, "{angle} rad off, {choice:?}");
            }
        }
    }
}
