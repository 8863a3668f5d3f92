//! `servocell validate --explain`: every camera pose of a scenario written both ways, by
//! position and Euler angles (`zyz` and `rpy`) and as a look-at, so that a pose written in
//! one form can be read, or written again, in the other.

use nalgebra::{Isometry3, Point3, Vector3};

use super::file::LookAtSpec;
use super::Scenario;
use crate::geometry::EulerConvention;

/// The look-at of the camera pose `target_from_camera`: its optical centre, the point of
/// its optical axis nearest `centre` (1 m ahead when `centre` is not in front), and its
/// image's up (−y) as `up`. [`super::look_at_pose`] gives the pose back.
pub fn look_at_of(target_from_camera: &Isometry3<f64>, centre: &Point3<f64>) -> LookAtSpec {
    let eye = target_from_camera.translation.vector;
    let z = target_from_camera.rotation * Vector3::z();
    let y = target_from_camera.rotation * Vector3::y();
    let ahead = (centre.coords - eye).dot(&z);
    let at = eye + z * if ahead > 1e-6 { ahead } else { 1.0 };
    LookAtSpec {
        eye_m: eye.into(),
        at_m: at.into(),
        up: (-y).into(),
    }
}

fn triple(v: [f64; 3]) -> String {
    format!("[{:.6}, {:.6}, {:.6}]", v[0], v[1], v[2])
}

/// One line per view: the camera in T by position, `zyz` and `rpy` angles, and look-at
/// (a robot scenario's cameras are those its end-effector poses give; for it the line
/// adds the camera's look-at in W, which its `[poses]` take).
pub fn explain_poses(s: &Scenario) -> Vec<String> {
    let n = s.points.len().max(1) as f64;
    let centre = Point3::from(s.points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n);
    let mut views = vec![
        ("initial", s.target_from_initial),
        ("goal", s.target_from_goal),
    ];
    views.extend(s.target_from_auxiliary.map(|p| ("auxiliary", p)));
    views
        .into_iter()
        .map(|(name, pose)| {
            let r = pose.rotation.to_rotation_matrix().into_inner();
            let deg = |e: EulerConvention| e.from_matrix(&r).map(f64::to_degrees);
            let l = look_at_of(&pose, &centre);
            let chosen = match (name, &s.auxiliary_choice) {
                ("auxiliary", Some(c)) => format!(" ({})", c.describe()),
                _ => String::new(),
            };
            // On an arm a view's look-at is the camera's in W.
            let in_world = s.robot.as_ref().map_or(String::new(), |r| {
                let w = r.config.world_from_target;
                let l = look_at_of(&(w * pose), &(w * centre));
                format!(
                    "; as the arm's camera in W: look_at = {{ eye_m = {}, at_m = {}, up = {} }}",
                    triple(l.eye_m),
                    triple(l.at_m),
                    triple(l.up)
                )
            });
            format!(
                "poses.{name}{chosen}: camera in T at position_m = {}, zyz angles_deg = {}, rpy angles_deg = {}; look_at = {{ eye_m = {}, at_m = {}, up = {} }}{in_world}",
                triple(pose.translation.vector.into()),
                triple(deg(EulerConvention::Zyz)),
                triple(deg(EulerConvention::Rpy)),
                triple(l.eye_m),
                triple(l.at_m),
                triple(l.up),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The look-at of any camera pose gives that pose back.
        #[test]
        fn look_at_round_trips(
            t in prop::array::uniform3(-2.0f64..2.0),
            axis in prop::array::uniform3(-1.0f64..1.0),
            angle in 0.0f64..3.1,
            c in prop::array::uniform3(-0.3f64..0.3),
        ) {
            let axis = Vector3::from(axis);
            prop_assume!(axis.norm() > 0.1);
            let pose = Isometry3::new(Vector3::from(t), axis.normalize() * angle);
            let l = look_at_of(&pose, &Point3::from(c));
            let back = super::super::look_at_pose(&l).unwrap();
            let d = (back.inverse() * pose).to_homogeneous() - nalgebra::Matrix4::identity();
            prop_assert!(d.norm() < 1e-9, "{}", d.norm());
        }
    }
}
