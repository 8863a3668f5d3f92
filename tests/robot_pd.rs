//! The 100 Hz joint PD with gravity compensation on the rapier arm: a step and a ramp.

mod common;

use nalgebra::{Isometry3, Vector3};
use servocell::robot::{DlsSettings, JointVector, RobotConfig, RobotModel, RobotPlatform};

fn config() -> RobotConfig {
    let urdf = common::root().join("assets/robots/kr16.urdf");
    let model = RobotModel::load(&urdf, "base_link", "tool0").unwrap();
    RobotConfig {
        tip_from_camera: model.tip_from_fixed_link("camera_link").unwrap(),
        world_from_target: Isometry3::translation(-1.0, 0.0, 0.5),
        armature: JointVector::from_row_slice(&[8.0, 8.0, 4.0, 0.6, 0.6, 0.3]),
        kp: None,
        kd: None,
        bandwidth_hz: 4.0,
        damping_ratio: 1.0,
        pd_rate_hz: 100.0,
        physics_rate_hz: 1200.0,
        solver_substeps: 1,
        dls: DlsSettings::default(),
        min_singular_value: 1e-3,
        limit_tolerance: 0.5f64.to_radians(),
        limit_tolerance_m: 1e-3,
        torque_saturation_s: 0.05,
        settle_s: 0.3,
        stop_at_speed_limit: false,
        model,
    }
}

fn deg(v: [f64; 6]) -> JointVector {
    JointVector::from_iterator(6, v.iter().map(|d| d.to_radians()))
}

#[test]
fn gravity_compensation_holds_the_arm_still() {
    let q0 = deg([170.0, -60.0, 70.0, 10.0, 40.0, -20.0]);
    let mut arm = RobotPlatform::new(config(), &q0).unwrap();
    arm.follow(&q0, &JointVector::zeros(6), 2.0).unwrap();
    let drift = (arm.joint_positions() - q0).amax().to_degrees();
    println!("drift after 2 s: {drift:.2e}°");
    assert!(drift < 0.01, "the arm drifted {drift}° under gravity");
}

#[test]
fn pd_tracks_a_step_and_a_ramp() {
    let q0 = deg([170.0, -60.0, 70.0, 10.0, 40.0, -20.0]);
    let mut arm = RobotPlatform::new(config(), &q0).unwrap();
    // Step of 5° on every joint: settles within 1.5 s.
    let q1 = &q0 + deg([5.0; 6]);
    arm.follow(&q1, &JointVector::zeros(6), 1.5).unwrap();
    let err = (arm.joint_positions() - &q1).amax().to_degrees();
    println!("step: residual {err:.2e}°, {:?}", arm.tracking());
    assert!(err < 0.02, "step residual {err}°");
    // Ramp at 10°/s (velocity feed-forward): after the transient the error stays small.
    let rate = deg([10.0, -10.0, 10.0, 20.0, -20.0, 30.0]);
    arm.follow(&q1, &rate, 0.5).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        let r = arm.joint_reference();
        arm.follow(&r, &rate, 0.01).unwrap();
        worst = worst.max((arm.joint_reference() - arm.joint_positions()).amax());
    }
    println!("ramp: worst tracking error {:.3}°", worst.to_degrees());
    assert!(
        worst.to_degrees() < 0.2,
        "ramp tracking error {}°",
        worst.to_degrees()
    );
    let _ = Vector3::<f64>::zeros();
}

/// At 1 kHz under a 60 Hz visual loop (a rate the physics rate is not a multiple of)
/// each period takes the physics steps that keep the clocks together: one simulated
/// second is 1000 steps, not 60 × round(16.67) = 1020, and the ramp is tracked as at
/// 1.2 kHz.
#[test]
fn physics_steps_follow_the_clock_at_a_rate_the_visual_rate_does_not_divide() {
    let q0 = deg([170.0, -60.0, 70.0, 10.0, 40.0, -20.0]);
    let rate = deg([10.0, -10.0, 10.0, 20.0, -20.0, 30.0]);
    let mut reached = Vec::new();
    for physics_rate_hz in [1000.0, 1200.0] {
        let mut arm = RobotPlatform::new(
            RobotConfig {
                physics_rate_hz,
                ..config()
            },
            &q0,
        )
        .unwrap();
        for k in 0..60 {
            let r = &q0 + &rate * (k as f64 / 60.0);
            arm.follow(&r, &rate, 1.0 / 60.0).unwrap();
        }
        assert_eq!(
            arm.tracking().physics_steps,
            physics_rate_hz as u64,
            "one second at {physics_rate_hz} Hz"
        );
        reached.push(arm.joint_positions());
    }
    let gap = (&reached[0] - &reached[1]).amax().to_degrees();
    println!("1 kHz against 1.2 kHz after 1 s of ramp: {gap:.2e}°");
    assert!(gap < 0.01, "the two rates end {gap}° apart");
}
