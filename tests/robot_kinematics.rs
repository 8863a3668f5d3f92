//! The f64 kinematics of the URDF chain against rapier's multibody link poses, and the
//! geometric Jacobian (4.28) against finite differences; IK and URDF errors.

mod common;

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servocell::robot::{
    pose_error, solve_ik, JointVector, Kinematics, RobotModel, RobotWorld, UrdfError,
};

fn urdf() -> PathBuf {
    common::root().join("assets/robots/kr16.urdf")
}

fn kr16() -> RobotModel {
    RobotModel::load(&urdf(), "base_link", "tool0").expect("kr16 loads")
}

fn random_q(model: &RobotModel, rng: &mut ChaCha8Rng) -> JointVector {
    JointVector::from_iterator(model.joints.iter().map(|j| {
        let (l, u) = (j.lower.max(-3.0), j.upper.min(3.0));
        rng.random_range(l..u)
    }))
}

fn gap(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let e = pose_error(a, b);
    (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm())
}

#[test]
fn forward_kinematics_matches_rapier_link_poses() {
    let model = kr16();
    let kin = Kinematics::new(&model);
    let mut world = RobotWorld::new(&model, &JointVector::repeat(1.0), 1000.0).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut worst: (f64, f64) = (0.0, 0.0);
    for _ in 0..50 {
        let q = random_q(&model, &mut rng);
        world.set_configuration(&q);
        let read = world.joint_positions();
        assert!(
            (read - q).amax() < 1e-5,
            "joint coordinates read back {read} for {q}"
        );
        let p = kin.poses(&q);
        for (j, joint) in model.joints.iter().enumerate() {
            let rapier = world.link_pose(&joint.child_link).unwrap();
            let (dp, dr) = gap(&p.world_from_joint[j], &rapier);
            worst = (worst.0.max(dp), worst.1.max(dr));
        }
        let tip = world.link_pose("tool0").unwrap();
        let (dp, dr) = gap(&p.world_from_tip, &tip);
        worst = (worst.0.max(dp), worst.1.max(dr));
        let cam = world.link_pose("camera_link").unwrap();
        let tip_from_cam = model.tip_from_fixed_link("camera_link").unwrap();
        let (dp, dr) = gap(&(p.world_from_tip * tip_from_cam), &cam);
        worst = (worst.0.max(dp), worst.1.max(dr));
    }
    println!("worst FK vs rapier: {:.2e} m, {:.2e} rad", worst.0, worst.1);
    assert!(
        worst.0 < 1e-5 && worst.1 < 1e-5,
        "FK differs from rapier: {worst:?}"
    );
}

#[test]
fn geometric_jacobian_matches_finite_differences_of_rapier_poses() {
    let model = kr16();
    let kin = Kinematics::new(&model);
    let mut world = RobotWorld::new(&model, &JointVector::repeat(1.0), 1000.0).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..10 {
        let q = random_q(&model, &mut rng);
        let j = kin.jacobian(&q);
        for i in 0..6 {
            let h = 1e-3;
            let mut qp = q;
            qp[i] += h;
            let mut qm = q;
            qm[i] -= h;
            world.set_configuration(&qp);
            let tp = world.link_pose("tool0").unwrap();
            world.set_configuration(&qm);
            let tm = world.link_pose("tool0").unwrap();
            let col: Vector6<f64> = pose_error(&tp, &tm) / (2.0 * h);
            // f64 central difference of our FK, exact to O(h²).
            let fp = kin.forward(&qp);
            let fm = kin.forward(&qm);
            let ours: Vector6<f64> = pose_error(&fp, &fm) / (2.0 * h);
            assert!(
                (j.column(i) - ours).amax() < 1e-5,
                "J column {i}: {} vs {}",
                j.column(i),
                ours
            );
            assert!(
                (j.column(i) - col).amax() < 2e-3,
                "J column {i} vs rapier: {} vs {}",
                j.column(i),
                col
            );
        }
    }
}

#[test]
fn ik_reaches_random_reachable_poses_and_refuses_far_ones() {
    let model = kr16();
    let kin = Kinematics::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..10 {
        let q = random_q(&model, &mut rng);
        let target = kin.forward(&q);
        let sol = solve_ik(&model, &kin, &target, &JointVector::zeros()).expect("reachable");
        let (dp, dr) = gap(&kin.forward(&sol), &target);
        assert!(dp < 1e-7 && dr < 1e-7, "IK residual {dp} m {dr} rad");
        for (k, jt) in model.joints.iter().enumerate() {
            assert!(sol[k] >= jt.lower && sol[k] <= jt.upper);
        }
    }
    let far = Isometry3::translation(3.0, 0.0, 1.0);
    let err = solve_ik(&model, &kin, &far, &JointVector::zeros()).unwrap_err();
    assert!(err.position_mm > 1000.0, "{err}");
    assert!(err.to_string().contains("unreachable"));
}

fn load_str(text: &str, base: &str, tip: &str) -> Result<RobotModel, UrdfError> {
    RobotModel::from_str(text, Path::new("arm.urdf"), Path::new("."), base, tip)
}

#[test]
fn urdf_errors_name_the_file_and_the_element() {
    let good = std::fs::read_to_string(urdf()).unwrap();
    let e = load_str("<robot name=\"x\"><link name=", "a", "b").unwrap_err();
    assert!(e.to_string().starts_with("arm.urdf: malformed URDF"), "{e}");
    let e = load_str(&good, "base_link", "hand").unwrap_err();
    assert!(
        e.to_string().contains("<link name=\"hand\"> not found"),
        "{e}"
    );
    let e = load_str(&good, "base_link", "link_5").unwrap_err();
    assert!(e.to_string().contains("has 5 actuated joints"), "{e}");
    let prismatic = good.replacen(
        "<joint name=\"joint_a3\" type=\"revolute\">",
        "<joint name=\"joint_a3\" type=\"prismatic\">",
        1,
    );
    let e = load_str(&prismatic, "base_link", "tool0").unwrap_err();
    assert!(
        e.to_string()
            .contains("<joint name=\"joint_a3\" type=\"prismatic\">: unsupported"),
        "{e}"
    );
    let mesh = good.replacen(
        "<geometry><box size=\"0.4 0.2 0.2\"/></geometry></collision>",
        "<geometry><mesh filename=\"meshes/missing.stl\"/></geometry></collision>",
        1,
    );
    let m = load_str(&mesh, "base_link", "tool0").unwrap();
    assert_eq!(m.warnings.len(), 1);
    assert!(
        m.warnings[0].contains("<link name=\"link_3\"> <collision> mesh `meshes/missing.stl`"),
        "{}",
        m.warnings[0]
    );
}

/// A readable mesh is loaded as the link's shape; a file that exists but is not a mesh
/// is replaced by a box, with a warning naming the link and the file (rapier itself
/// would drop the shape silently).
#[test]
fn readable_meshes_load_and_unreadable_ones_are_replaced_with_a_warning() {
    let dir = std::env::temp_dir().join(format!("servocell-meshes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let facet = |n: &str, a: &str, b: &str, c: &str| {
        format!(
            "facet normal {n}\nouter loop\nvertex {a}\nvertex {b}\nvertex {c}\nendloop\nendfacet\n"
        )
    };
    let (o, x, y, z) = ("0 0 0", "0.1 0 0", "0 0.1 0", "0 0 0.1");
    let stl = format!(
        "solid tetra\n{}{}{}{}endsolid tetra\n",
        facet("0 0 -1", o, y, x),
        facet("0 -1 0", o, x, z),
        facet("-1 0 0", o, z, y),
        facet("0.577 0.577 0.577", x, y, z)
    );
    std::fs::write(dir.join("tetra.stl"), stl).unwrap();
    std::fs::write(dir.join("broken.stl"), "solid broken\nfacet normal oops\n").unwrap();
    let good = std::fs::read_to_string(urdf()).unwrap();
    let with_mesh = |file: &str| {
        let text = good.replacen(
            "<geometry><box size=\"0.4 0.2 0.2\"/></geometry></collision>",
            &format!("<geometry><mesh filename=\"{file}\"/></geometry></collision>"),
            1,
        );
        RobotModel::from_str(&text, Path::new("arm.urdf"), &dir, "base_link", "tool0").unwrap()
    };
    let m = with_mesh("tetra.stl");
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    let m = with_mesh("broken.stl");
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    assert!(
        m.warnings[0].contains("<link name=\"link_3\"> <collision> mesh `broken.stl`")
            && m.warnings[0].contains("replaced by a 5 cm box"),
        "{}",
        m.warnings[0]
    );
    std::fs::remove_dir_all(&dir).ok();
}
