//! The physically simulated arm: the URDF as a rapier multibody with a fixed base, one
//! body per chain link with the links fixed to it lumped in ([`super::lumped`]),
//! stepped at a fixed rate (≥ 1 kHz). Joint torques are applied as equal and opposite
//! torque pairs on the two links of each joint and held until the next command, as a
//! zero-order hold does on a real drive. The joints' reflected motor inertia is rapier's
//! multibody armature; the joint limits are rapier's joint limits, handed to its solver
//! only in the steps that start past one ([`RobotWorld::step`]).
//!
//! rapier works in f32 with glam types; everything here is converted to f64 nalgebra at
//! the boundary, and expressed in W, the frame of the chain's base link.

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use super::kinematics::JointVector;
use super::lumped::lumped_urdf;
use super::model::{JointKind, LinkFrame, RobotModel};

/// Standard gravity (m/s²), along −z of W.
pub const GRAVITY: f64 = 9.81;

/// Why the simulated arm could not be built.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error("{file}: rapier did not build a multibody for the chain (link `{link}` has no multibody link)")]
    NoMultibody { file: String, link: String },
    #[error("{file}: the multibody has {found} degrees of freedom, expected {expected} (one per chain joint)")]
    Dofs {
        file: String,
        found: usize,
        expected: usize,
    },
}

/// rapier pose → nalgebra f64.
pub fn iso_from_rapier(p: &Pose) -> Isometry3<f64> {
    let q = p.rotation;
    Isometry3::from_parts(
        Translation3::new(
            p.translation.x as f64,
            p.translation.y as f64,
            p.translation.z as f64,
        ),
        UnitQuaternion::new_normalize(Quaternion::new(
            q.w as f64, q.x as f64, q.y as f64, q.z as f64,
        )),
    )
}

fn vec_to_rapier(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// The rapier world holding one arm.
pub struct RobotWorld {
    world: PhysicsWorld,
    /// The rigid bodies: the base's, then each chain joint's child link's (the body of
    /// carrier `k` is `bodies[k + 1]`, the base's `bodies[0]`).
    bodies: Vec<RigidBodyHandle>,
    /// Every link the chain carries, each on its carrier's body, sorted by name.
    frames: Vec<LinkFrame>,
    /// DoF index of each chain joint in the multibody's generalized coordinates.
    dof: Vec<usize>,
    /// Multibody link id of each chain joint's child.
    mb_link: Vec<usize>,
    kinds: Vec<JointKind>,
    multibody: MultibodyIndex,
    /// Pose of W (the base link) in rapier's world frame.
    rapier_from_base: Isometry3<f64>,
    torques: JointVector,
    steps: u64,
    /// Each chain joint's limit as rapier has it (`None`: an unlimited joint).
    limits: Vec<Option<JointLimit>>,
    /// Every limit in the solver at every step, as rapier would have it (for comparison).
    limits_always_solved: bool,
}

/// A chain joint's limit: its axis in rapier's joint frame, the coordinate it bounds,
/// the bounds.
#[derive(Debug, Clone, Copy)]
struct JointLimit {
    axis: JointAxesMask,
    coordinate: usize,
    min: f32,
    max: f32,
}

impl RobotWorld {
    /// Build the arm at q = 0 with the given per-joint armature (kg m²), stepping at
    /// `rate_hz`.
    pub fn new(
        model: &RobotModel,
        armature: &JointVector,
        rate_hz: f64,
    ) -> Result<Self, WorldError> {
        let file = model.file.display().to_string();
        let options = UrdfLoaderOptions {
            create_colliders_from_collision_shapes: false,
            create_colliders_from_visual_shapes: false,
            make_roots_fixed: true,
            squeeze_empty_fixed_links: false,
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            ..Default::default()
        };
        let urdf = lumped_urdf(model);
        let robot = UrdfRobot::from_robot(&urdf, options, Path::new(""));
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = (1.0 / rate_hz) as f32;
        // Nothing collides: no continuous collision detection to run.
        world.integration_parameters.max_ccd_substeps = 0;
        let handles = robot.insert_using_multibody_joints(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let body_of = |name: &str| {
            urdf.links
                .iter()
                .zip(&handles.links)
                .find(|(l, _)| l.name == name)
                .map(|(_, h)| h.body)
                .expect("the lumped URDF has a link per carrier")
        };
        let bodies: Vec<RigidBodyHandle> = std::iter::once(body_of(&model.base_link))
            .chain(model.joints.iter().map(|j| body_of(&j.child_link)))
            .collect();
        let mut multibody = None;
        let mut mb_link = Vec::new();
        for (j, h) in model.joints.iter().zip(&bodies[1..]) {
            let Some(id) = world.multibody_joints.rigid_body_link(*h).copied() else {
                return Err(WorldError::NoMultibody {
                    file,
                    link: j.child_link.clone(),
                });
            };
            multibody = Some(id.multibody);
            mb_link.push(id.id);
        }
        let multibody = multibody.expect("the chain has joints");
        let rapier_from_base = iso_from_rapier(world.bodies[bodies[0]].position());
        let mut frames = model.frames.clone();
        frames.sort_by(|a, b| a.link.cmp(&b.link));
        let mut w = Self {
            world,
            bodies,
            frames,
            dof: Vec::new(),
            mb_link,
            kinds: model.joints.iter().map(|j| j.kind).collect(),
            multibody,
            rapier_from_base,
            torques: JointVector::zeros(model.joints.len()),
            steps: 0,
            limits: Vec::new(),
            limits_always_solved: false,
        };
        // Settle the root type (fixed base) so that the DoF count is final.
        {
            let PhysicsWorld {
                bodies,
                multibody_joints,
                ..
            } = &mut w.world;
            let mb = multibody_joints
                .get_multibody_mut(multibody)
                .expect("multibody exists");
            mb.forward_kinematics(bodies, true);
            if mb.ndofs() != model.joints.len() {
                return Err(WorldError::Dofs {
                    file,
                    found: mb.ndofs(),
                    expected: model.joints.len(),
                });
            }
            w.dof = w
                .mb_link
                .iter()
                .map(|&l| mb.link(l).expect("link").assembly_id())
                .collect();
            for (k, &d) in w.dof.iter().enumerate() {
                mb.armature_mut()[d] = armature[k] as f32;
                mb.damping_mut()[d] = 0.0;
            }
            w.limits = w
                .mb_link
                .iter()
                .zip(&w.kinds)
                .map(|(&l, kind)| {
                    let data = &mb.link(l).expect("link").joint.data;
                    let (axis, coordinate) = match kind {
                        JointKind::Revolute => (JointAxesMask::ANG_X, 3),
                        JointKind::Prismatic => (JointAxesMask::LIN_X, 0),
                    };
                    data.limit_axes.contains(axis).then(|| JointLimit {
                        axis,
                        coordinate,
                        min: data.limits[coordinate].min,
                        max: data.limits[coordinate].max,
                    })
                })
                .collect();
        }
        let g = w.rapier_from_base.rotation * Vector3::new(0.0, 0.0, -GRAVITY);
        w.world.gravity = vec_to_rapier(&g);
        Ok(w)
    }

    fn mb(&self) -> &Multibody {
        self.world
            .multibody_joints
            .get_multibody(self.multibody)
            .expect("multibody exists")
    }

    /// Physics time step (s).
    pub fn dt(&self) -> f64 {
        self.world.integration_parameters.dt as f64
    }

    /// Physics steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Joint positions (rad, m), read from the multibody's generalized coordinates.
    pub fn joint_positions(&self) -> JointVector {
        let mb = self.mb();
        JointVector::from_iterator(
            self.mb_link.len(),
            self.mb_link.iter().zip(&self.kinds).map(|(&l, kind)| {
                let link = mb.link(l).expect("link");
                // Revolute joints are rapier's AngX, the coordinate after the 3 linear
                // ones; prismatic joints its LinX.
                let coordinate = match kind {
                    JointKind::Revolute => 3,
                    JointKind::Prismatic => 0,
                };
                link.joint.coords()[coordinate] as f64
            }),
        )
    }

    /// Joint velocities (rad/s).
    pub fn joint_velocities(&self) -> JointVector {
        let v = self.mb().generalized_velocity();
        JointVector::from_iterator(self.dof.len(), self.dof.iter().map(|&d| v[d] as f64))
    }

    /// Place the arm at `q`, at rest (a teleport, used before a run starts).
    pub fn set_configuration(&mut self, q: &JointVector) {
        let current = self.joint_positions();
        let PhysicsWorld {
            bodies,
            multibody_joints,
            ..
        } = &mut self.world;
        let mb = multibody_joints
            .get_multibody_mut(self.multibody)
            .expect("multibody exists");
        let mut disp = vec![0.0f32; mb.ndofs()];
        for (k, &d) in self.dof.iter().enumerate() {
            disp[d] = (q[k] - current[k]) as f32;
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(bodies, false);
        mb.update_rigid_bodies(bodies, true);
        for h in &self.bodies {
            let b = &mut bodies[*h];
            b.set_linvel(Vector::ZERO, true);
            b.set_angvel(Vector::ZERO, true);
        }
    }

    /// Hold the joint torques `tau` (N m; N along a prismatic joint's axis) until the
    /// next call.
    pub fn set_torques(&mut self, tau: &JointVector, axes_world: &[Vector3<f64>]) {
        self.torques.copy_from(tau);
        for h in &self.bodies {
            let b = &mut self.world.bodies[*h];
            b.reset_torques(true);
            b.reset_forces(true);
        }
        for k in 0..self.kinds.len() {
            let a = self.rapier_from_base.rotation * axes_world[k];
            let t = vec_to_rapier(&(a * tau[k]));
            let (child, parent) = (self.bodies[k + 1], self.bodies[k]);
            match self.kinds[k] {
                JointKind::Revolute => {
                    self.world.bodies[child].add_torque(t, true);
                    self.world.bodies[parent].add_torque(-t, true);
                }
                JointKind::Prismatic => {
                    // Equal and opposite forces along the axis, both through the
                    // child's centre of mass (no moment on the child, the reaction's
                    // moment on the parent).
                    let at = self.world.bodies[child].center_of_mass();
                    self.world.bodies[child].add_force(t, true);
                    self.world.bodies[parent].add_force_at_point(-t, at, true);
                }
            }
        }
    }

    /// The torques being held.
    pub fn torques(&self) -> JointVector {
        self.torques.clone()
    }

    /// Substeps per physics step: rapier's `num_solver_iterations` (default 4) are the
    /// substeps of its TGS-soft solver, each integrating velocities and positions. The
    /// arm has no contacts (self-contacts are off) and its joints are reduced
    /// coordinates, so the only constraints are the joint limits; one substep at the
    /// 1.2 kHz step integrates the 4 Hz joint loop with ample margin, at a third of the
    /// time of four (`servocell bench run`).
    pub fn set_solver_substeps(&mut self, n: usize) {
        self.world.integration_parameters.num_solver_iterations = n.max(1);
    }

    /// Hand every joint limit to rapier's solver at every step (`true`), as rapier does
    /// by itself, instead of only in the steps that start past one (the default, the
    /// same steps at less cost: [`Self::step`]).
    pub fn set_limits_always_solved(&mut self, on: bool) {
        self.limits_always_solved = on;
    }

    /// One physics step.
    ///
    /// A joint's limit is in rapier's solver only when the step starts with the joint
    /// past it: rapier's limit constraint (`unit_joint_limit_constraint`) allows no
    /// impulse when the coordinate at the step's start lies within the bounds, so it
    /// changes nothing then, but it is still built (a solve with the augmented mass's
    /// LU) and iterated, 10 % of a step for six limited joints. Handing it over only
    /// past the bound gives the same steps without that cost. This holds for one solver
    /// substep per step ([`Self::set_solver_substeps`], the robot's default); with more,
    /// every limit is in the solver at every step.
    pub fn step(&mut self) {
        // With substeps, rapier rebuilds the limits at each substep from the positions
        // the substep before reached: a joint may cross its bound inside the step.
        let every_step = self.limits_always_solved
            || self.world.integration_parameters.num_solver_iterations > 1;
        let mb = self
            .world
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .expect("multibody exists");
        for (limit, &l) in self.limits.iter().zip(&self.mb_link) {
            if let Some(limit) = limit {
                let joint = &mut mb.link_mut(l).expect("link").joint;
                let c = joint.coords()[limit.coordinate];
                let past = c < limit.min || c > limit.max;
                joint.data.limit_axes.set(limit.axis, past || every_step);
            }
        }
        self.world.step();
        self.steps += 1;
    }

    /// Every link's pose in the base frame, sorted by name.
    pub fn link_poses(&self) -> Vec<(String, Isometry3<f64>)> {
        self.frames
            .iter()
            .map(|f| (f.link.clone(), self.frame_pose(f)))
            .collect()
    }

    /// The pose of a URDF link in W: its carrier's rapier body (ground truth) and the
    /// link's fixed place on it; `None` for a link the chain does not carry.
    pub fn link_pose(&self, link: &str) -> Option<Isometry3<f64>> {
        let f = self.frames.iter().find(|f| f.link == link)?;
        Some(self.frame_pose(f))
    }

    fn frame_pose(&self, f: &LinkFrame) -> Isometry3<f64> {
        let body = self.bodies[f.carrier.map_or(0, |k| k + 1)];
        self.rapier_from_base.inverse()
            * iso_from_rapier(self.world.bodies[body].position())
            * f.carrier_from_link
    }
}
