//! Camera poses by look-at (`[poses.X] look_at = { eye_m, at_m, up }`): the same camera
//! as the Euler form, checked by field when it cannot be one.

mod common;

use servocell::scenario::Scenario;

use common::scenario_text;

/// `sim_nonplanar`'s goal is the look-at from (0.3575, 0.325, 0.39) at the cube's centre
/// with +z of T up in the image, written in ZYZ angles to 1e-4°: both forms give the
/// same camera.
#[test]
fn a_look_at_is_the_camera_its_euler_form_writes() {
    let (text, path) = scenario_text("sim_nonplanar.toml");
    let euler = Scenario::from_toml(&text, &path).unwrap();
    let goal = "[poses.goal]\nposition_m = [0.3575, 0.325, 0.39]\neuler = \"zyz\"\nangles_deg = [-137.7263, 128.9107, -90.0]";
    assert!(text.contains(goal), "sim_nonplanar's goal changed");
    let looked = text.replace(
        goal,
        "[poses.goal]\nlook_at = { eye_m = [0.3575, 0.325, 0.39], at_m = [0.0, 0.0, 0.0], up = [0.0, 0.0, 1.0] }",
    );
    let s = Scenario::from_toml(&looked, &path).unwrap_or_else(|e| panic!("{e}"));
    let d = (s.target_from_goal.inverse() * euler.target_from_goal).to_homogeneous()
        - nalgebra::Matrix4::identity();
    assert!(d.norm() < 1e-5, "{d}");
    // The optical axis goes through the point looked at; the image's up is +z's side.
    let c = s.target_from_goal.inverse() * nalgebra::Point3::origin();
    assert!(c.x.abs() < 1e-12 && c.y.abs() < 1e-12 && c.z > 0.0, "{c}");
    let up_in_camera = s.target_from_goal.inverse().rotation * nalgebra::Vector3::z();
    assert!(
        up_in_camera.y < 0.0,
        "up is −y in the image: {up_in_camera}"
    );
    // `up` defaults to +z.
    let default_up = text.replace(
        goal,
        "[poses.goal]\nlook_at = { eye_m = [0.3575, 0.325, 0.39], at_m = [0.0, 0.0, 0.0] }",
    );
    let t = Scenario::from_toml(&default_up, &path).unwrap();
    assert_eq!(t.target_from_goal, s.target_from_goal);
}

#[test]
fn bad_look_ats_are_refused_by_field() {
    let (text, path) = scenario_text("sim_nonplanar.toml");
    let goal = "[poses.goal]\nposition_m = [0.3575, 0.325, 0.39]\neuler = \"zyz\"\nangles_deg = [-137.7263, 128.9107, -90.0]";
    for (replacement, needles) in [
        (
            "[poses.goal]\nlook_at = { eye_m = [0.3, 0.3, 0.4], at_m = [0.3, 0.3, 0.4] }",
            &["poses.goal.look_at", "optical axis is undefined"][..],
        ),
        (
            "[poses.goal]\nlook_at = { eye_m = [0.0, 0.0, 0.6], at_m = [0.0, 0.0, 0.0], up = [0.0, 0.0, 1.0] }",
            &["poses.goal.look_at", "along the optical axis"][..],
        ),
        (
            "[poses.goal]\nposition_m = [0.3575, 0.325, 0.39]\nlook_at = { eye_m = [0.3575, 0.325, 0.39], at_m = [0.0, 0.0, 0.0] }",
            &["poses.goal", "not both"][..],
        ),
        (
            "[poses.goal]\nposition_m = [0.3575, 0.325, 0.39]\neuler = \"zyz\"",
            &["poses.goal.angles_deg", "missing"][..],
        ),
        (
            "[poses.goal]\nlook_at = { eye_m = [0.3, 0.3, 0.4], at = [0.0, 0.0, 0.0] }",
            &["unknown field `at`"][..],
        ),
    ] {
        let bad = text.replace(goal, replacement);
        let e = Scenario::from_toml(&bad, &path).unwrap_err().to_string();
        for n in needles {
            assert!(e.contains(n), "`{replacement}`: message lacks `{n}`: {e}");
        }
    }
}

/// On the arm a view's look-at places the camera in W; the hand-eye transform gives the
/// end-effector pose. Experiment II's goal written as the look-at `validate --explain`
/// prints for it gives the same end-effector pose and joints. A frame in W takes no
/// look-at.
#[test]
fn a_look_at_on_the_arm_places_the_camera_in_w() {
    let (text, path) = scenario_text("robot_exp02.toml");
    let euler = Scenario::from_toml(&text, &path).unwrap();
    let line = servocell::scenario::explain_poses(&euler)
        .into_iter()
        .find(|l| l.starts_with("poses.goal:"))
        .unwrap();
    let look_at = line
        .split("as the arm's camera in W: ")
        .nth(1)
        .expect("the look-at in W");
    let start = text.find("[poses.goal]").unwrap();
    let end = start + text[start..].find("\n\n").unwrap();
    let looked = format!("{}[poses.goal]\n{look_at}{}", &text[..start], &text[end..]);
    let s = Scenario::from_toml(&looked, &path).unwrap_or_else(|e| panic!("{e}"));
    let (a, b) = (euler.robot.as_ref().unwrap(), s.robot.as_ref().unwrap());
    let d = (a.world_from_goal_tip.inverse() * b.world_from_goal_tip).to_homogeneous()
        - nalgebra::Matrix4::identity();
    assert!(d.norm() < 1e-5, "{d}");
    assert!(
        (&a.q_goal - &b.q_goal).norm() < 1e-4,
        "{} {}",
        a.q_goal,
        b.q_goal
    );
    let d = (euler.target_from_goal.inverse() * s.target_from_goal).to_homogeneous()
        - nalgebra::Matrix4::identity();
    assert!(d.norm() < 1e-5, "{d}");
    // The target's pose in W is a frame: no look-at.
    let anchor = "[target.pose_in_world]\n";
    let at = text.find(anchor).expect("a target pose in W");
    let end = at + text[at..].find("\n\n").unwrap();
    let bad = format!(
        "{}{anchor}look_at = {{ eye_m = [-0.8, -0.3, 1.2], at_m = [-1.2, -0.4, 1.25] }}{}",
        &text[..at],
        &text[end..]
    );
    let e = Scenario::from_toml(&bad, &path).unwrap_err().to_string();
    assert!(
        e.contains("target.pose_in_world.look_at") && e.contains("a frame in W"),
        "{e}"
    );
}
