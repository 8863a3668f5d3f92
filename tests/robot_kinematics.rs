//! The f64 kinematics of the URDF chain against rapier's multibody link poses, and the
//! geometric Jacobian (4.28) against finite differences; IK and URDF errors.

mod common;

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servocell::robot::{
    pose_error, solve_ik, JointVector, Kinematics, LoadOptions, RobotModel, RobotWorld, UrdfError,
};

fn urdf() -> PathBuf {
    common::root().join("assets/robots/kr16.urdf")
}

fn kr16() -> RobotModel {
    RobotModel::load(&urdf(), "base_link", "tool0").expect("kr16 loads")
}

fn random_q(model: &RobotModel, rng: &mut ChaCha8Rng) -> JointVector {
    JointVector::from_iterator(
        model.joints.len(),
        model.joints.iter().map(|j| {
            let (l, u) = (j.lower.max(-3.0), j.upper.min(3.0));
            rng.random_range(l..u)
        }),
    )
}

fn gap(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let e = pose_error(a, b);
    (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm())
}

#[test]
fn forward_kinematics_matches_rapier_link_poses() {
    let model = kr16();
    let kin = Kinematics::new(&model);
    let mut world = RobotWorld::new(&model, &JointVector::repeat(6, 1.0), 1000.0).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut worst: (f64, f64) = (0.0, 0.0);
    for _ in 0..50 {
        let q = random_q(&model, &mut rng);
        world.set_configuration(&q);
        let read = world.joint_positions();
        assert!(
            (&read - &q).amax() < 1e-5,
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

/// Column `i` of the Jacobian of `tip`'s pose by a central difference of step `h` of
/// the poses rapier places the links at.
fn rapier_jacobian_column(
    world: &mut RobotWorld,
    tip: &str,
    q: &JointVector,
    i: usize,
    h: f64,
) -> Vector6<f64> {
    let (mut qp, mut qm) = (q.clone(), q.clone());
    qp[i] += h;
    qm[i] -= h;
    world.set_configuration(&qp);
    let tp = world.link_pose(tip).unwrap();
    world.set_configuration(&qm);
    let tm = world.link_pose(tip).unwrap();
    pose_error(&tp, &tm) / (2.0 * h)
}

#[test]
fn geometric_jacobian_matches_finite_differences_of_rapier_poses() {
    let model = kr16();
    let kin = Kinematics::new(&model);
    let mut world = RobotWorld::new(&model, &JointVector::repeat(6, 1.0), 1000.0).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..10 {
        let q = random_q(&model, &mut rng);
        let j = kin.jacobian(&q);
        for i in 0..6 {
            let h = 1e-3;
            let col = rapier_jacobian_column(&mut world, "tool0", &q, i, h);
            // f64 central difference of our FK, exact to O(h²).
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[i] += h;
            qm[i] -= h;
            let ours: Vector6<f64> = pose_error(&kin.forward(&qp), &kin.forward(&qm)) / (2.0 * h);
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

/// The arm driven into its joint limits: every joint starts 0.05 rad below its upper
/// limit with a torque of a third of its effort pushing it up (gravity acting, no PD),
/// one solver substep per 1.2 kHz step as the robot platform steps.
/// The joints stop at their limits, and the steps are the same as with every limit in
/// rapier's solver at every step (`set_limits_always_solved`).
#[test]
fn joints_driven_into_their_limits_stop_there_and_step_as_with_every_limit_solved() {
    let model = kr16();
    let kin = Kinematics::new(&model);
    let q0 = JointVector::from_iterator(6, model.joints.iter().map(|j| j.upper - 0.05));
    let tau = JointVector::from_iterator(6, model.joints.iter().map(|j| j.effort / 3.0));
    let run = |always: bool| {
        let mut world = RobotWorld::new(&model, &JointVector::repeat(6, 1.0), 1200.0).unwrap();
        world.set_solver_substeps(1);
        world.set_limits_always_solved(always);
        world.set_configuration(&q0);
        let mut path = Vec::new();
        for _ in 0..1200 {
            let axes = kin.poses(&world.joint_positions()).axes_world;
            world.set_torques(&tau, &axes);
            world.step();
            path.push(world.joint_positions());
        }
        path
    };
    let (ours, always) = (run(false), run(true));
    let mut past = vec![0.0f64; 6];
    for (a, b) in ours.iter().zip(&always) {
        assert_eq!(a, b, "the steps differ from those with every limit solved");
        for (k, j) in model.joints.iter().enumerate() {
            past[k] = past[k].max(a[k] - j.upper);
        }
    }
    let end = ours.last().unwrap();
    println!("largest overshoot past the upper limits (rad): {past:?}; end {end}");
    for (k, p) in past.iter().enumerate() {
        assert!(*p < 0.02, "joint {k} went {p} rad past its limit");
    }
    // Joint 1 turns about the vertical: gravity does not hold it back, so it ends at its
    // limit.
    assert!(
        (end[0] - model.joints[0].upper).abs() < 0.01,
        "joint 1 ended at {} (limit {})",
        end[0],
        model.joints[0].upper
    );
}

#[test]
fn ik_reaches_random_reachable_poses_and_refuses_far_ones() {
    let model = kr16();
    let kin = Kinematics::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..10 {
        let q = random_q(&model, &mut rng);
        let target = kin.forward(&q);
        let sol = solve_ik(&model, &kin, &target, &JointVector::zeros(6)).expect("reachable");
        let (dp, dr) = gap(&kin.forward(&sol), &target);
        assert!(dp < 1e-7 && dr < 1e-7, "IK residual {dp} m {dr} rad");
        for (k, jt) in model.joints.iter().enumerate() {
            assert!(sol[k] >= jt.lower && sol[k] <= jt.upper);
        }
    }
    let far = Isometry3::translation(3.0, 0.0, 1.0);
    let err = solve_ik(&model, &kin, &far, &JointVector::zeros(6)).unwrap_err();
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
    let planar = good.replacen(
        "<joint name=\"joint_a3\" type=\"revolute\">",
        "<joint name=\"joint_a3\" type=\"planar\">",
        1,
    );
    let e = load_str(&planar, "base_link", "tool0").unwrap_err();
    assert!(
        e.to_string()
            .contains("<joint name=\"joint_a3\" type=\"planar\">: unsupported"),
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

/// The test arm written as published URDFs are (`tests/data/robots/gripper_arm.urdf`).
fn gripper_arm_path() -> PathBuf {
    common::root().join("tests/data/robots/gripper_arm.urdf")
}

fn gripper_packages() -> servocell::robot::PackagePaths {
    let mut p = servocell::robot::PackagePaths::default();
    p.packages.insert(
        "servocell_test_gripper".into(),
        common::root().join("tests/data/robots/packages/servocell_test_gripper"),
    );
    p
}

fn load_gripper(options: &LoadOptions) -> Result<RobotModel, UrdfError> {
    RobotModel::load_with(&gripper_arm_path(), "world", "flange", options)
}

fn warning<'a>(m: &'a RobotModel, part: &str) -> Option<&'a String> {
    m.warnings.iter().find(|w| w.contains(part))
}

#[test]
fn a_fixed_joint_with_a_zero_axis_and_a_limit_is_accepted() {
    let good = std::fs::read_to_string(urdf()).unwrap();
    let text = good.replacen(
        "<parent link=\"link_6\"/><child link=\"flange\"/>",
        "<parent link=\"link_6\"/><child link=\"flange\"/><axis xyz=\"0 0 0\"/><limit lower=\"1\" upper=\"-1\" effort=\"0\" velocity=\"0\"/>",
        1,
    );
    assert_ne!(text, good);
    let m = load_str(&text, "world", "flange").unwrap();
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    // A moving joint still needs its axis.
    let text = good.replacen("<axis xyz=\"0 1 0\"/>", "<axis xyz=\"0 0 0\"/>", 1);
    let e = load_str(&text, "world", "flange").unwrap_err();
    assert!(e.to_string().contains("<axis xyz>"), "{e}");
}

#[test]
fn joints_off_the_chain_are_held_rigid_with_a_warning() {
    let mut options = LoadOptions {
        packages: gripper_packages(),
        ..Default::default()
    };
    let m = load_gripper(&options).unwrap();
    assert_eq!(m.joints.len(), 6);
    let w = warning(&m, "<joint name=\"finger_left_joint\" type=\"prismatic\">").unwrap();
    assert!(
        w.contains("not on the chain world → flange: held rigid at 0 m"),
        "{w}"
    );
    // Held where asked, and the mimic follows.
    options.hold_joints.insert("finger_left_joint".into(), 0.03);
    let m = load_gripper(&options).unwrap();
    let w = warning(&m, "<joint name=\"finger_right_joint\"").unwrap();
    assert!(w.contains("held rigid at 0.03 m (its <mimic"), "{w}");
    let mut world = RobotWorld::new(&m, &JointVector::repeat(6, 1.0), 1000.0).unwrap();
    let q = JointVector::from_row_slice(&[0.1, -0.5, 0.4, 0.2, 0.3, -0.1]);
    world.set_configuration(&q);
    let palm = world.link_pose("gripper_palm").unwrap();
    let left = world.link_pose("finger_left").unwrap();
    let right = world.link_pose("finger_right").unwrap();
    let gap =
        (palm.inverse() * left).translation.vector - (palm.inverse() * right).translation.vector;
    assert!(
        (gap.y - (0.01 + 2.0 * 0.03)).abs() < 1e-5,
        "finger gap {gap}"
    );
    // The fingers' masses are carried by joint_a6.
    assert!(m
        .links
        .iter()
        .any(|l| l.link == "finger_left" && l.carrier == Some(5)));
    // Bad values are refused by name.
    for (name, v, reason) in [
        ("finger_left_joint", 0.5, "outside the joint's limits"),
        (
            "no_such_joint",
            0.0,
            "there is no <joint name=\"no_such_joint\">",
        ),
        ("joint_a3", 0.0, "is on the chain"),
        ("tool0-gripper_palm", 0.0, "is fixed"),
    ] {
        let mut o = options.clone();
        o.hold_joints.clear();
        o.hold_joints.insert(name.into(), v);
        match load_gripper(&o).unwrap_err() {
            UrdfError::Setting {
                setting, reason: r, ..
            } => {
                assert_eq!(setting, format!("hold_joints.{name}"));
                assert!(r.contains(reason), "{r}");
            }
            e => panic!("{e}"),
        }
    }
}

#[test]
fn package_uris_resolve_through_package_paths_and_the_search_path() {
    // package_paths.
    let m = load_gripper(&LoadOptions {
        packages: gripper_packages(),
        ..Default::default()
    })
    .unwrap();
    assert!(warning(&m, "mesh").is_none(), "{:?}", m.warnings);
    // ROS_PACKAGE_PATH: folders holding package folders.
    let packages = servocell::robot::PackagePaths {
        search: servocell::robot::PackagePaths::split_search_path(&format!(
            "/nonexistent:{}",
            common::root().join("tests/data/robots/packages").display()
        )),
        ..Default::default()
    };
    let m = load_gripper(&LoadOptions {
        packages,
        ..Default::default()
    })
    .unwrap();
    assert!(warning(&m, "mesh").is_none(), "{:?}", m.warnings);
    let palm = m
        .urdf
        .links
        .iter()
        .find(|l| l.name == "gripper_palm")
        .unwrap();
    match &palm.visual[0].geometry {
        rapier3d_urdf::urdf_rs::Geometry::Mesh { filename, .. } => {
            assert!(Path::new(filename).is_file(), "{filename}");
        }
        g => panic!("the palm's mesh became {g:?}"),
    }
    // Unresolved: a warning, and the link's collision geometry instead.
    let m = load_gripper(&LoadOptions::default()).unwrap();
    let w = warning(
        &m,
        "mesh `package://servocell_test_gripper/meshes/palm.stl`",
    )
    .unwrap();
    assert!(
        w.contains("package `servocell_test_gripper` not found")
            && w.contains("replaced by the link's collision geometry"),
        "{w}"
    );
}

#[test]
fn a_link_without_inertial_gets_its_geometrys_mass_with_a_warning() {
    let packages = gripper_packages();
    let m = load_gripper(&LoadOptions {
        packages: packages.clone(),
        ..Default::default()
    })
    .unwrap();
    // The palm's collision box 0.08 × 0.12 × 0.06 m at 1000 kg/m³.
    let palm = m.links.iter().find(|l| l.link == "gripper_palm").unwrap();
    assert!((palm.mass - 0.576).abs() < 1e-4, "{}", palm.mass);
    assert!((palm.com.z - 0.03).abs() < 1e-6);
    let ixx = 0.576 / 12.0 * (0.12f64.powi(2) + 0.06f64.powi(2));
    assert!(
        (palm.inertia[(0, 0)] - ixx).abs() < 1e-6,
        "{}",
        palm.inertia
    );
    let w = warning(&m, "<link name=\"gripper_palm\"> has no <inertial>").unwrap();
    assert!(
        w.contains("0.576 kg from its collision geometry") && w.contains("1000 kg/m³"),
        "{w}"
    );
    // Links without geometry stay massless frames, without a word.
    assert!(warning(&m, "<link name=\"tool0\">").is_none());
    // link_masses gives the mass (and scales the inertia).
    let mut options = LoadOptions {
        packages,
        ..Default::default()
    };
    options.link_masses.insert("gripper_palm".into(), 1.152);
    let m = load_gripper(&options).unwrap();
    let palm = m.links.iter().find(|l| l.link == "gripper_palm").unwrap();
    assert!((palm.mass - 1.152).abs() < 1e-9);
    assert!((palm.inertia[(0, 0)] - 2.0 * ixx).abs() < 1e-6);
    assert!(
        warning(&m, "has no <inertial>").is_none(),
        "{:?}",
        m.warnings
    );
    options.link_masses.insert("no_such_link".into(), 1.0);
    let e = load_gripper(&options).unwrap_err();
    assert!(
        e.to_string()
            .contains("link_masses.no_such_link: there is no <link"),
        "{e}"
    );
}

#[test]
fn an_effort_of_zero_gets_the_default_limit_with_a_warning() {
    let m = load_gripper(&LoadOptions {
        packages: gripper_packages(),
        ..Default::default()
    })
    .unwrap();
    let a6 = m.joints.iter().find(|j| j.name == "joint_a6").unwrap();
    assert_eq!(a6.effort, servocell::robot::DEFAULT_EFFORT_NM);
    let w = warning(&m, "<joint name=\"joint_a6\"> <limit effort=\"0\">").unwrap();
    assert!(w.contains("limited to 10000 N m"), "{w}");
    let a5 = m.joints.iter().find(|j| j.name == "joint_a5").unwrap();
    assert_eq!(a5.effort, 250.0);
    let m = load_gripper(&LoadOptions {
        packages: gripper_packages(),
        default_effort_nm: 300.0,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(m.joints[5].effort, 300.0);
}

#[test]
fn a_truncated_urdf_is_reported_with_its_line_and_column() {
    let good = std::fs::read_to_string(urdf()).unwrap();
    let cut = good.find("<joint name=\"joint_a3\"").unwrap() + 40;
    let e = load_str(&good[..cut], "world", "flange")
        .unwrap_err()
        .to_string();
    let line = good[..cut].matches('\n').count() + 1;
    assert!(
        e.starts_with(&format!("arm.urdf: malformed URDF: line {line}, column ")),
        "{e}"
    );
    assert!(e.contains("inside <joint> opened at line"), "{e}");
    // A tag closed by the wrong name: its position.
    let bad = good.replacen("</link>", "</joint>", 1);
    let e = load_str(&bad, "world", "flange").unwrap_err().to_string();
    assert!(e.contains("malformed URDF: line "), "{e}");
}

/// Chains of more than six joints, revolute and prismatic: the forward kinematics and the
/// Jacobian agree with rapier's multibody (link poses, finite differences of its tip
/// pose), and the joint coordinates read back as set.
#[test]
fn longer_chains_and_prismatic_joints_match_rapier() {
    let root = common::root();
    let models = [
        (
            root.join("tests/data/robots/seven_dof.urdf"),
            "base",
            "tool",
        ),
        (
            root.join("tests/data/robots/kr16_on_track.urdf"),
            "world",
            "tool0",
        ),
        (
            root.join("assets/robots/panda/panda.urdf"),
            "base",
            "fer_hand_tcp",
        ),
    ];
    for (file, base, tip) in models {
        let model = RobotModel::load(&file, base, tip).unwrap_or_else(|e| panic!("{e}"));
        let n = model.joints.len();
        assert!(n >= 7, "{}: {n} joints", file.display());
        let kin = Kinematics::new(&model);
        let mut world = RobotWorld::new(&model, &JointVector::repeat(n, 1.0), 1000.0).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..10 {
            let q = random_q(&model, &mut rng);
            world.set_configuration(&q);
            let read = world.joint_positions();
            assert!((&read - &q).amax() < 1e-5, "read back {read} for {q}");
            let p = kin.poses(&q);
            let (dp, dr) = gap(&p.world_from_tip, &world.link_pose(tip).unwrap());
            assert!(
                dp < 1e-5 && dr < 1e-5,
                "{}: FK vs rapier {dp} m {dr} rad",
                file.display()
            );
            let j = kin.jacobian(&q);
            assert_eq!(j.ncols(), n);
            for i in 0..n {
                let col = rapier_jacobian_column(&mut world, tip, &q, i, 1e-3);
                assert!(
                    (j.column(i) - col).amax() < 2e-3,
                    "{}: J column {i} vs rapier: {} vs {}",
                    file.display(),
                    j.column(i),
                    col
                );
            }
        }
    }
}
