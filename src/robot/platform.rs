//! `platform = robot`: the eye-in-hand camera on the simulated arm, in the dynamic
//! look-and-move architecture of thesis §4.1 and §6.2. At each visual step the camera
//! twist `w` (4.10) from the IBVS law becomes the end-effector twist in W (4.26)–(4.27),
//! joint velocities by damped least squares on (4.28), and integrated joint references;
//! a 100 Hz PD loop with gravity compensation tracks them on the rapier multibody,
//! stepped at ≥ 1 kHz.

use nalgebra::{Isometry3, Vector3, Vector6};

use super::dls::{dls_solve, DlsSettings};
use super::kinematics::{JointVector, Kinematics};
use super::model::{JointKind, RobotModel};
use super::pd::{pd_torques, DynamicsModel, PdGains};
use super::world::{RobotWorld, WorldError};
use crate::geometry::Twist;
use crate::platform::{JointSample, Platform, PlatformFault, TrackingSummary};

/// Everything that defines the robot of a run.
#[derive(Debug, Clone)]
pub struct RobotConfig {
    pub model: RobotModel,
    /// Hand-eye transform (4.3): the camera frame in the tip (end-effector) frame.
    pub tip_from_camera: Isometry3<f64>,
    /// The target frame in W.
    pub world_from_target: Isometry3<f64>,
    /// Reflected motor inertia per joint (kg m²), rapier's multibody armature.
    pub armature: JointVector,
    /// PD gains; `None`: from `bandwidth_hz` and `damping_ratio` at the start pose.
    pub kp: Option<JointVector>,
    pub kd: Option<JointVector>,
    pub bandwidth_hz: f64,
    pub damping_ratio: f64,
    pub pd_rate_hz: f64,
    pub physics_rate_hz: f64,
    /// Substeps of rapier's solver per physics step ([`RobotWorld::set_solver_substeps`]).
    pub solver_substeps: usize,
    pub dls: DlsSettings,
    /// Below this smallest singular value of J the run ends as `kinematic_singularity`.
    pub min_singular_value: f64,
    /// A joint reference closer than this to a limit (rad) ends the run as `joint_limit`.
    pub limit_tolerance: f64,
    /// The same for prismatic joints (m).
    pub limit_tolerance_m: f64,
    /// A joint torque saturated for longer than this (s) ends the run as `torque_limit`.
    pub torque_saturation_s: f64,
    /// Time given to the PD loop to settle after each acquisition move (s).
    pub settle_s: f64,
    /// A control step whose joint speeds the damped least squares must scale into the
    /// velocity limits ends the run as `speed_limit` (`control.on_limit = "stop"`);
    /// otherwise it is scaled, and counted in the tracking summary.
    pub stop_at_speed_limit: bool,
}

/// The arm carrying the camera.
pub struct RobotPlatform {
    cfg: RobotConfig,
    kin: Kinematics,
    dynamics: DynamicsModel,
    gains: PdGains,
    world: RobotWorld,
    lower: JointVector,
    upper: JointVector,
    vel_limit: JointVector,
    q_ref: JointVector,
    qd_ref: JointVector,
    steps_per_pd: u64,
    /// Physics time (s): `dt` per physics step taken.
    time_s: f64,
    /// The time (s) the platform has been asked to run for, in total: the physics steps
    /// are scheduled on it ([`Self::run_for`]).
    clock_s: f64,
    /// `time_s` at the end of the last acquisition move ([`Self::move_to`]): the servo
    /// loop's clock starts there, and the faults say their time on it.
    loop_start_s: f64,
    saturated_s: Vec<f64>,
    sigma_min: f64,
    samples: Vec<JointSample>,
    stats: TrackingSummary,
    sq_sum: Vec<f64>,
}

fn arr(v: &JointVector) -> Vec<f64> {
    v.as_slice().to_vec()
}

impl RobotPlatform {
    /// Build the arm at rest at `q0`.
    pub fn new(cfg: RobotConfig, q0: &JointVector) -> Result<Self, WorldError> {
        let kin = Kinematics::new(&cfg.model);
        let dynamics = DynamicsModel::new(&cfg.model);
        let mut world = RobotWorld::new(&cfg.model, &cfg.armature, cfg.physics_rate_hz)?;
        world.set_solver_substeps(cfg.solver_substeps);
        let j = &cfg.model.joints;
        let n = j.len();
        let lower = JointVector::from_iterator(n, j.iter().map(|j| j.lower));
        let upper = JointVector::from_iterator(n, j.iter().map(|j| j.upper));
        let vel_limit = JointVector::from_iterator(n, j.iter().map(|j| j.velocity));
        let effort = JointVector::from_iterator(n, j.iter().map(|j| j.effort));
        let inertia = dynamics.axis_inertias(&kin.poses(q0)) + &cfg.armature;
        let mut gains =
            PdGains::from_bandwidth(&inertia, cfg.bandwidth_hz, cfg.damping_ratio, effort);
        if let Some(kp) = &cfg.kp {
            gains.kp = kp.clone();
        }
        if let Some(kd) = &cfg.kd {
            gains.kd = kd.clone();
        }
        world.set_configuration(q0);
        let steps_per_pd = (cfg.physics_rate_hz / cfg.pd_rate_hz).round().max(1.0) as u64;
        let mut p = Self {
            cfg,
            kin,
            dynamics,
            gains,
            world,
            lower,
            upper,
            vel_limit,
            q_ref: q0.clone(),
            qd_ref: JointVector::zeros(n),
            steps_per_pd,
            time_s: 0.0,
            clock_s: 0.0,
            loop_start_s: 0.0,
            saturated_s: vec![0.0; n],
            sigma_min: f64::NAN,
            samples: Vec::new(),
            stats: TrackingSummary {
                max_error_deg: vec![0.0; n],
                rms_error_deg: vec![0.0; n],
                max_torque_nm: vec![0.0; n],
                min_singular_value: f64::INFINITY,
                smallest_joint_speed_scale: 1.0,
                ..Default::default()
            },
            sq_sum: vec![0.0; n],
        };
        p.pd_sample();
        Ok(p)
    }

    pub fn gains(&self) -> &PdGains {
        &self.gains
    }

    /// Measured joint positions (the encoders).
    pub fn joint_positions(&self) -> JointVector {
        self.world.joint_positions()
    }

    /// The tip (end-effector) pose in W from rapier's link pose (ground truth).
    pub fn world_from_tip(&self) -> Isometry3<f64> {
        self.world
            .link_pose(&self.cfg.model.tip_link)
            .unwrap_or_else(|| self.kin.forward(&self.world.joint_positions()))
    }

    /// The camera pose in W from the encoders and the kinematic model.
    fn encoder_camera(&self) -> Isometry3<f64> {
        self.kin.forward(&self.world.joint_positions()) * self.cfg.tip_from_camera
    }

    /// The joint samples recorded so far (one per visual step).
    pub fn samples(&self) -> &[JointSample] {
        &self.samples
    }

    /// Tracking statistics.
    pub fn tracking(&self) -> TrackingSummary {
        let mut s = self.stats.clone();
        let n = s.pd_samples.max(1) as f64;
        for i in 0..s.rms_error_deg.len() {
            s.rms_error_deg[i] = (self.sq_sum[i] / n).sqrt().to_degrees();
        }
        s.physics_steps = self.world.steps();
        s
    }

    /// Move to `q` as an acquisition step: the reference jumps there, the arm is placed
    /// there and the PD loop holds it for `settle_s` (thesis §4.1.1: the robot is moved to
    /// the goal and auxiliary poses to take their views, then to the initial pose).
    pub fn move_to(&mut self, q: &JointVector) -> Result<(), PlatformFault> {
        self.world.set_configuration(q);
        self.q_ref = q.clone();
        self.qd_ref = JointVector::zeros(q.len());
        self.pd_sample();
        self.run_for(self.cfg.settle_s)?;
        self.loop_start_s = self.time_s;
        Ok(())
    }

    /// Which joint a step's joint speeds were scaled for, and by how much, in words.
    fn speed_limit_reason(&self, sol: &super::DlsOutput) -> String {
        // Unscaled, the joint at its limit after the scaling asked the most of it.
        let (i, ratio) = (0..sol.qd.len())
            .map(|i| (i, sol.qd[i].abs() / sol.velocity_scale / self.vel_limit[i]))
            .fold((0, 0.0), |best, x| if x.1 > best.1 { x } else { best });
        let joint = &self.cfg.model.joints[i];
        let (unit, k) = joint.kind.file_unit();
        format!(
            "joint `{}` would need {:.3}{unit}/s, {:.0} % of its velocity limit {:.3}{unit}/s, at t = {:.3} s (control.on_limit = \"stop\")",
            joint.name,
            sol.qd[i].abs() / sol.velocity_scale * k,
            ratio * 100.0,
            self.vel_limit[i] * k,
            self.loop_time_s()
        )
    }

    /// The time (s) on the servo loop's clock: since the end of the last acquisition move.
    fn loop_time_s(&self) -> f64 {
        self.time_s - self.loop_start_s
    }

    /// Drive the joint loop directly: the reference starts at `q_ref` and moves at the
    /// constant rate `qd_ref` for `duration_s` (a step when `qd_ref = 0`, a ramp otherwise).
    pub fn follow(
        &mut self,
        q_ref: &JointVector,
        qd_ref: &JointVector,
        duration_s: f64,
    ) -> Result<(), PlatformFault> {
        self.q_ref = q_ref.clone();
        self.qd_ref = qd_ref.clone();
        self.run_for(duration_s)
    }

    /// The current joint reference.
    pub fn joint_reference(&self) -> JointVector {
        self.q_ref.clone()
    }

    fn pd_sample(&mut self) -> Vec<bool> {
        let q = self.world.joint_positions();
        let qd = self.world.joint_velocities();
        let poses = self.kin.poses(&q);
        let g = self.dynamics.gravity_torques(&poses);
        let out = pd_torques(&self.gains, &q, &qd, &self.q_ref, &self.qd_ref, &g);
        self.world.set_torques(&out.torque, &poses.axes_world);
        let e = &self.q_ref - q;
        self.stats.pd_samples += 1;
        for i in 0..e.len() {
            self.stats.max_error_deg[i] = self.stats.max_error_deg[i].max(e[i].abs().to_degrees());
            self.stats.max_torque_nm[i] = self.stats.max_torque_nm[i].max(out.torque[i].abs());
            self.sq_sum[i] += e[i] * e[i];
        }
        out.saturated
    }

    /// Run for `duration_s` more: the physics steps that bring the steps taken to the
    /// total asked for so far, rounded (a rate that is not a multiple of the visual
    /// rate, 1 kHz under 60 Hz, takes 17, 17, 16, … steps and keeps the clocks
    /// together).
    fn run_for(&mut self, duration_s: f64) -> Result<(), PlatformFault> {
        self.clock_s += duration_s;
        let due = (self.clock_s * self.cfg.physics_rate_hz).round() as u64;
        self.run_physics(due.saturating_sub(self.world.steps()))
    }

    /// Step physics `n` times, with a PD sample every `steps_per_pd` steps.
    fn run_physics(&mut self, n: u64) -> Result<(), PlatformFault> {
        let dt = self.world.dt();
        let pd_dt = self.steps_per_pd as f64 * dt;
        for _ in 0..n {
            if self.world.steps() % self.steps_per_pd == 0 {
                let sat = self.pd_sample();
                for (i, &saturated) in sat.iter().enumerate() {
                    if saturated {
                        self.saturated_s[i] += pd_dt;
                        if self.saturated_s[i] > self.cfg.torque_saturation_s {
                            return Err(PlatformFault::TorqueLimit(format!(
                                "joint `{}` held its effort limit {:.0} N m for more than {} s at t = {:.3} s",
                                self.cfg.model.joints[i].name,
                                self.gains.effort[i],
                                self.cfg.torque_saturation_s,
                                self.loop_time_s()
                            )));
                        }
                    } else {
                        self.saturated_s[i] = 0.0;
                    }
                }
            }
            self.q_ref.axpy(dt, &self.qd_ref, 1.0);
            self.world.step();
            self.time_s += dt;
        }
        Ok(())
    }

    fn record(&mut self) {
        let q = self.world.joint_positions();
        self.samples.push(JointSample {
            time_s: self.time_s,
            q: arr(&q),
            q_ref: arr(&self.q_ref),
            qd: arr(&self.world.joint_velocities()),
            qd_ref: arr(&self.qd_ref),
            torque: arr(&self.world.torques()),
            tracking_error: arr(&(&self.q_ref - &q)),
            sigma_min: self.sigma_min,
        });
    }
}

impl Platform for RobotPlatform {
    fn target_from_camera(&self) -> Isometry3<f64> {
        self.cfg.world_from_target.inverse() * self.world_from_tip() * self.cfg.tip_from_camera
    }

    /// (4.26)–(4.27): the camera twist `(v, ω)` in C becomes the end-effector twist in W,
    /// `ω_W = R_wc ω`, `v_E = R_wc v + ω_W × (p_E − p_C)`; (4.28) inverted by damped least
    /// squares gives `q̇_ref`, integrated into `q_ref` over the visual period while the PD
    /// loop runs. Returns the camera displacement measured by the encoders.
    fn apply_twist(&mut self, w: &Twist, dt: f64) -> Result<Isometry3<f64>, PlatformFault> {
        let q = self.world.joint_positions();
        let poses = self.kin.poses(&q);
        let world_from_tip = poses.world_from_tip;
        let world_from_camera = world_from_tip * self.cfg.tip_from_camera;
        let r = world_from_camera.rotation;
        let omega = r * Vector3::new(w[3], w[4], w[5]);
        let v_cam = r * Vector3::new(w[0], w[1], w[2]);
        let v_tip = v_cam
            + omega
                .cross(&(world_from_tip.translation.vector - world_from_camera.translation.vector));
        let xd = Vector6::new(v_tip.x, v_tip.y, v_tip.z, omega.x, omega.y, omega.z);
        let j = super::kinematics::jacobian_of(&poses);
        let null_space = super::redundancy::null_space_motion(
            &self.kin,
            &self.q_ref,
            &self.lower,
            &self.upper,
            &self.cfg.dls,
        );
        let sol = dls_solve(
            &j,
            &xd,
            &self.q_ref,
            &self.lower,
            &self.upper,
            &self.vel_limit,
            &self.cfg.dls,
            null_space.as_ref(),
        );
        self.sigma_min = sol.sigma_min;
        self.stats.min_singular_value = self.stats.min_singular_value.min(sol.sigma_min);
        if sol.sigma_min < self.cfg.min_singular_value {
            self.record();
            return Err(PlatformFault::Singularity(format!(
                "smallest singular value of the Jacobian {:.2e} < {:.1e} at t = {:.3} s",
                sol.sigma_min,
                self.cfg.min_singular_value,
                self.loop_time_s()
            )));
        }
        if sol.velocity_scale < 1.0 {
            if self.cfg.stop_at_speed_limit {
                self.record();
                return Err(PlatformFault::SpeedLimit(self.speed_limit_reason(&sol)));
            }
            self.stats.speed_limited_steps += 1;
            self.stats.smallest_joint_speed_scale = self
                .stats
                .smallest_joint_speed_scale
                .min(sol.velocity_scale);
        }
        let next = &self.q_ref + &sol.qd * dt;
        for i in 0..next.len() {
            let joint = self.cfg.model.joints[i].clone();
            let tol = match joint.kind {
                JointKind::Revolute => self.cfg.limit_tolerance,
                JointKind::Prismatic => self.cfg.limit_tolerance_m,
            };
            if next[i] < self.lower[i] + tol || next[i] > self.upper[i] - tol {
                self.record();
                let (unit, k) = joint.kind.file_unit();
                return Err(PlatformFault::JointLimit(format!(
                    "joint `{}` reference {:.2}{unit} reaches its limit [{:.1}{unit}, {:.1}{unit}] at t = {:.3} s",
                    joint.name,
                    next[i] * k,
                    self.lower[i] * k,
                    self.upper[i] * k,
                    self.loop_time_s()
                )));
            }
        }
        self.qd_ref = sol.qd;
        let before = self.encoder_camera();
        let result = self.run_for(dt);
        self.record();
        result?;
        Ok(before.inverse() * self.encoder_camera())
    }

    fn stop(&mut self) {
        self.qd_ref.fill(0.0);
    }

    fn tracking(&self) -> Option<TrackingSummary> {
        Some(RobotPlatform::tracking(self))
    }

    fn joint_sample(&self) -> Option<JointSample> {
        self.samples.last().cloned()
    }

    fn world_from_tip(&self) -> Option<Isometry3<f64>> {
        Some(RobotPlatform::world_from_tip(self))
    }

    fn world_from_target(&self) -> Isometry3<f64> {
        self.cfg.world_from_target
    }

    fn frame_chain(&self) -> Vec<crate::platform::FrameLink> {
        super::recording::frame_chain(
            &self.cfg.model,
            &self.world.link_poses(),
            &self.cfg.tip_from_camera,
        )
    }

    fn joint_states(&self) -> Option<crate::platform::JointStates> {
        Some(match self.samples.last() {
            Some(s) => super::recording::joint_states(&self.cfg.model, s),
            // Before the first control step: the state the arm rests in.
            None => crate::platform::JointStates {
                names: self
                    .cfg
                    .model
                    .joints
                    .iter()
                    .map(|j| j.name.clone())
                    .collect(),
                position: arr(&self.world.joint_positions()).to_vec(),
                reference: arr(&self.q_ref).to_vec(),
                torque: arr(&self.world.torques()).to_vec(),
            },
        })
    }

    fn scene(&self) -> Vec<crate::foxglove::SceneEntity> {
        super::recording::link_entities(&self.cfg.model)
    }
}
