//! The arm as described by a URDF file: the serial chain from a base link to a tip link,
//! its joint limits, and the mass properties of every link the chain carries. Parsed with
//! `rapier3d_urdf::urdf_rs` (the same parser that builds the rapier multibody).
//!
//! Every error names the file and the URDF element (`link`, `joint`) at fault.

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use nalgebra::{
    Isometry3, Matrix3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3,
};
use rapier3d_urdf::urdf_rs;

pub use super::meshes::PackagePaths;

/// Why a URDF cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    #[error("{file}: cannot read the URDF: {reason}")]
    Io { file: PathBuf, reason: String },
    #[error("{file}: malformed URDF: {reason}")]
    Malformed { file: PathBuf, reason: String },
    #[error("{file}: {element}: {reason}")]
    Invalid {
        file: PathBuf,
        element: String,
        reason: String,
    },
    #[error("{file}: <link name=\"{link}\"> not found (named as {role})")]
    MissingLink {
        file: PathBuf,
        link: String,
        role: &'static str,
    },
    #[error("{file}: <link name=\"{tip}\"> is not a descendant of <link name=\"{base}\">")]
    NotAChain {
        file: PathBuf,
        base: String,
        tip: String,
    },
    #[error("{file}: <joint name=\"{joint}\" type=\"{kind}\">: unsupported joint type on the chain (revolute, continuous, prismatic and fixed only)")]
    UnsupportedJoint {
        file: PathBuf,
        joint: String,
        kind: String,
    },
    #[error("{file}: the chain {base} → {tip} has {count} actuated joints ({names}); the camera's six degrees of freedom need at least {MIN_CHAIN_JOINTS} (revolute, continuous or prismatic)")]
    ActuatedJoints {
        file: PathBuf,
        base: String,
        tip: String,
        count: usize,
        names: String,
    },
    #[error("{file}: <joint name=\"{joint}\">: {reason}")]
    BadJoint {
        file: PathBuf,
        joint: String,
        reason: String,
    },
    #[error("{file}: {setting}: {reason}")]
    Setting {
        file: PathBuf,
        /// The loading option at fault (`hold_joints.NAME`, `link_masses.NAME`).
        setting: String,
        reason: String,
    },
}

/// The fewest actuated joints a chain may have: the camera twist (4.10) has six
/// components, and (4.28) must be solvable for any of them away from singularities.
pub const MIN_CHAIN_JOINTS: usize = 6;

/// Effort limit (N m) of a chain joint whose URDF gives `effort="0"` or none (unknown, the
/// ROS-Industrial convention): large enough not to limit an arm of the shipped KR 16's
/// size (its largest limit is 2500 N m), finite so that a runaway still ends the run.
pub const DEFAULT_EFFORT_NM: f64 = 10_000.0;

/// Density (kg/m³) of the solid a link without `<inertial>` is taken to be: water's.
pub const DEFAULT_DENSITY_KG_M3: f64 = 1000.0;

/// How a URDF is read beyond its own text.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// Positions at which moving joints off the chain are held rigid, in the scenario
    /// file's units: degrees for revolute and continuous joints, metres for prismatic
    /// ones. Joints off the chain not named here are held at 0 (or at what their
    /// `<mimic>` gives).
    pub hold_joints: BTreeMap<String, f64>,
    /// Where `package://NAME/…` mesh URIs are looked up.
    pub packages: PackagePaths,
    /// Masses (kg) of links: a link without `<inertial>` gets its geometry's inertia
    /// scaled to this mass (a point mass without geometry), one with `<inertial>` keeps
    /// its centre of mass and has its inertia scaled.
    pub link_masses: BTreeMap<String, f64>,
    /// Density of the solid a link without `<inertial>` is taken to be (kg/m³).
    pub density_kg_m3: f64,
    /// Effort limit of a chain joint with `effort="0"` or none (N m).
    pub default_effort_nm: f64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            hold_joints: BTreeMap::new(),
            packages: PackagePaths::default(),
            link_masses: BTreeMap::new(),
            density_kg_m3: DEFAULT_DENSITY_KG_M3,
            default_effort_nm: DEFAULT_EFFORT_NM,
        }
    }
}

/// How a chain joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Turns about its axis (URDF `revolute` and `continuous`); positions in rad.
    Revolute,
    /// Slides along its axis (URDF `prismatic`); positions in m.
    Prismatic,
}

impl JointKind {
    /// The unit of the joint's positions in files and messages (`deg` or `m`), and the
    /// factor from SI (rad or m) to it.
    pub fn file_unit(self) -> (&'static str, f64) {
        match self {
            JointKind::Revolute => ("°", 180.0 / std::f64::consts::PI),
            JointKind::Prismatic => (" m", 1.0),
        }
    }
}

/// One actuated joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    pub name: String,
    pub kind: JointKind,
    /// The joint frame in the parent joint's frame (or in the base link for the first
    /// joint) at q = 0, including the fixed joints between them.
    pub parent_from_joint: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Position limits (rad, or m for a prismatic joint); ±∞ for continuous joints.
    pub lower: f64,
    pub upper: f64,
    /// Effort limit (N m, or N for a prismatic joint); [`LoadOptions::default_effort_nm`]
    /// when the URDF gives 0.
    pub effort: f64,
    /// Velocity limit (rad/s, or m/s); ∞ when the URDF gives 0.
    pub velocity: f64,
    /// The URDF link this joint moves.
    pub child_link: String,
}

/// Mass properties of a link, rigidly carried by joint `carrier` (`None`: the base).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkMass {
    pub link: String,
    /// Index of the last chain joint before this link (`None`: fixed to the base).
    pub carrier: Option<usize>,
    /// The link frame in the carrier joint's frame.
    pub carrier_from_link: Isometry3<f64>,
    pub mass: f64,
    /// Centre of mass in the link frame.
    pub com: Point3<f64>,
    /// Inertia about the centre of mass, in the link frame axes.
    pub inertia: Matrix3<f64>,
}

/// Where a link is: rigidly carried by chain joint `carrier` (`None`: the base).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkFrame {
    pub link: String,
    /// Index of the last chain joint before this link (`None`: fixed to the base).
    pub carrier: Option<usize>,
    /// The link frame in the carrier joint's frame (in W for the base).
    pub carrier_from_link: Isometry3<f64>,
}

/// A serial arm loaded from URDF.
#[derive(Debug, Clone)]
pub struct RobotModel {
    pub file: PathBuf,
    pub name: String,
    pub base_link: String,
    pub tip_link: String,
    pub joints: Vec<ChainJoint>,
    /// The tip link in the last joint's frame.
    pub last_from_tip: Isometry3<f64>,
    /// Every link carried by the chain (and the base's own), for the dynamics model.
    pub links: Vec<LinkMass>,
    /// Every link carried by the chain (and the base's own), with or without mass, for
    /// the collision bodies.
    pub frames: Vec<LinkFrame>,
    /// Non-fatal problems: meshes that cannot be loaded and were replaced, joints off the
    /// chain held rigid, masses taken from geometry, unknown effort limits.
    pub warnings: Vec<String>,
    /// The parsed URDF as simulated: mesh file names resolved (unloadable meshes replaced
    /// by boxes), joints off the chain made fixed at their held positions, missing
    /// inertials filled in.
    pub urdf: urdf_rs::Robot,
}

/// `<origin xyz rpy>` as an isometry: URDF rpy is `Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn urdf_pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let r = Rotation3::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]);
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// An isometry as a URDF `<origin>` (the inverse of [`urdf_pose`]).
pub(crate) fn pose_to_urdf(p: &Isometry3<f64>) -> urdf_rs::Pose {
    let (roll, pitch, yaw) = p.rotation.euler_angles();
    let t = p.translation.vector;
    urdf_rs::Pose {
        xyz: urdf_rs::Vec3([t.x, t.y, t.z]),
        rpy: urdf_rs::Vec3([roll, pitch, yaw]),
    }
}

fn joint_kind(t: &urdf_rs::JointType) -> String {
    format!("{t:?}").to_lowercase()
}

/// A joint off the chain, now fixed.
struct Held {
    joint: String,
    kind: String,
    /// Where, in words.
    at: String,
}

/// Every moving joint that is not on the chain becomes a fixed joint at its held
/// position (`options.hold_joints`, else what its `<mimic>` gives, else 0, brought into
/// its limits). Errors are `(joint, reason)` about `hold_joints`.
fn hold_off_chain_joints(
    urdf: &mut urdf_rs::Robot,
    on_chain: &[&str],
    options: &LoadOptions,
) -> Result<Vec<Held>, (String, String)> {
    use urdf_rs::JointType as T;
    // The values asked for, in SI.
    let mut asked = BTreeMap::new();
    for (name, &v) in &options.hold_joints {
        let j = urdf
            .joints
            .iter()
            .find(|j| &j.name == name)
            .expect("checked");
        if !v.is_finite() {
            return Err((name.clone(), format!("must be a finite number, got {v}")));
        }
        let si = match j.joint_type {
            T::Revolute | T::Continuous => v.to_radians(),
            T::Prismatic => v,
            T::Fixed => {
                return Err((
                    name.clone(),
                    format!("<joint name=\"{name}\"> is fixed: there is nothing to hold"),
                ))
            }
            ref t => {
                return Err((
                    name.clone(),
                    format!(
                        "<joint name=\"{name}\"> is {}: it is held at its origin only",
                        joint_kind(t)
                    ),
                ))
            }
        };
        asked.insert(name.clone(), si);
    }
    let mut held = Vec::new();
    for j in urdf.joints.iter_mut() {
        if on_chain.contains(&j.name.as_str()) || matches!(j.joint_type, T::Fixed) {
            continue;
        }
        let kind = joint_kind(&j.joint_type);
        let one_dof = matches!(j.joint_type, T::Revolute | T::Continuous | T::Prismatic);
        let motion = if one_dof {
            let (value, why) = match (asked.get(&j.name), &j.mimic) {
                (Some(&v), _) => (v, " (hold_joints)".to_owned()),
                (None, Some(m)) => {
                    let of = asked.get(&m.joint).copied().unwrap_or(0.0);
                    (
                        m.multiplier.unwrap_or(1.0) * of + m.offset.unwrap_or(0.0),
                        format!(" (its <mimic joint=\"{}\">)", m.joint),
                    )
                }
                (None, None) => (0.0, String::new()),
            };
            let prismatic = matches!(j.joint_type, T::Prismatic);
            let bounded = !matches!(j.joint_type, T::Continuous);
            let (lower, upper) = (j.limit.lower, j.limit.upper);
            let show = |v: f64| {
                if prismatic {
                    format!("{v} m")
                } else {
                    format!("{}°", v.to_degrees())
                }
            };
            let mut value = value;
            let mut why = why;
            if bounded && !(lower - 1e-12..=upper + 1e-12).contains(&value) {
                if asked.contains_key(&j.name) {
                    return Err((
                        j.name.clone(),
                        format!(
                            "{} is outside the joint's limits [{}, {}]",
                            show(value),
                            show(lower),
                            show(upper)
                        ),
                    ));
                }
                value = value.clamp(lower, upper);
                why = format!("{why} (the nearest position within its limits)");
            }
            let axis =
                Unit::new_normalize(Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]));
            held.push(Held {
                joint: j.name.clone(),
                kind,
                at: format!("{}{why}", show(value)),
            });
            if prismatic {
                Isometry3::from_parts(
                    Translation3::from(axis.into_inner() * value),
                    UnitQuaternion::identity(),
                )
            } else {
                Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&axis, value),
                )
            }
        } else {
            held.push(Held {
                joint: j.name.clone(),
                kind,
                at: "its origin".into(),
            });
            Isometry3::identity()
        };
        j.origin = pose_to_urdf(&(urdf_pose(&j.origin) * motion));
        j.joint_type = T::Fixed;
        j.mimic = None;
    }
    Ok(held)
}

impl RobotModel {
    /// Load `file` and extract the chain `base_link → tip_link`, with default options.
    pub fn load(file: &Path, base_link: &str, tip_link: &str) -> Result<Self, UrdfError> {
        Self::load_with(file, base_link, tip_link, &LoadOptions::default())
    }

    /// Load `file` and extract the chain `base_link → tip_link`.
    pub fn load_with(
        file: &Path,
        base_link: &str,
        tip_link: &str,
        options: &LoadOptions,
    ) -> Result<Self, UrdfError> {
        let text = std::fs::read_to_string(file).map_err(|e| UrdfError::Io {
            file: file.to_owned(),
            reason: e.to_string(),
        })?;
        let dir = file.parent().unwrap_or(Path::new("."));
        Self::from_str_with(&text, file, dir, base_link, tip_link, options)
    }

    /// Parse URDF text with default options; `file` names it in errors, `mesh_dir`
    /// resolves relative mesh paths.
    pub fn from_str(
        text: &str,
        file: &Path,
        mesh_dir: &Path,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self, UrdfError> {
        Self::from_str_with(
            text,
            file,
            mesh_dir,
            base_link,
            tip_link,
            &LoadOptions::default(),
        )
    }

    /// Parse URDF text; `file` names it in errors, `mesh_dir` resolves relative mesh
    /// paths.
    pub fn from_str_with(
        text: &str,
        file: &Path,
        mesh_dir: &Path,
        base_link: &str,
        tip_link: &str,
        options: &LoadOptions,
    ) -> Result<Self, UrdfError> {
        let f = || file.to_owned();
        let setting = |setting: &str, reason: String| UrdfError::Setting {
            file: f(),
            setting: setting.to_owned(),
            reason,
        };
        let facts =
            super::xml::check(text).map_err(|reason| UrdfError::Malformed { file: f(), reason })?;
        let mut urdf = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Malformed {
            file: f(),
            reason: e.to_string(),
        })?;
        check_numbers(&urdf).map_err(|(element, reason)| UrdfError::Invalid {
            file: f(),
            element,
            reason,
        })?;
        let mut warnings = super::meshes::resolve_meshes(&mut urdf, mesh_dir, &options.packages);
        for (name, role) in [(base_link, "base_link"), (tip_link, "tip_link")] {
            if !urdf.links.iter().any(|l| l.name == name) {
                return Err(UrdfError::MissingLink {
                    file: f(),
                    link: name.to_owned(),
                    role,
                });
            }
        }
        for j in &urdf.joints {
            for (link, role) in [(&j.parent.link, "parent"), (&j.child.link, "child")] {
                if !urdf.links.iter().any(|l| &l.name == link) {
                    return Err(UrdfError::BadJoint {
                        file: f(),
                        joint: j.name.clone(),
                        reason: format!("{role} <link name=\"{link}\"> does not exist"),
                    });
                }
            }
        }
        for name in options.hold_joints.keys() {
            if !urdf.joints.iter().any(|j| &j.name == name) {
                return Err(setting(
                    &format!("hold_joints.{name}"),
                    format!("there is no <joint name=\"{name}\">"),
                ));
            }
        }
        for (name, &mass) in &options.link_masses {
            if !urdf.links.iter().any(|l| &l.name == name) {
                return Err(setting(
                    &format!("link_masses.{name}"),
                    format!("there is no <link name=\"{name}\">"),
                ));
            }
            if !(mass.is_finite() && mass > 0.0) {
                return Err(setting(
                    &format!("link_masses.{name}"),
                    format!("must be a positive finite mass (kg), got {mass}"),
                ));
            }
        }
        // Walk up from the tip to the base.
        let mut path = Vec::new();
        let mut link = tip_link.to_owned();
        while link != base_link {
            let Some(j) = urdf.joints.iter().find(|j| j.child.link == link) else {
                return Err(UrdfError::NotAChain {
                    file: f(),
                    base: base_link.into(),
                    tip: tip_link.into(),
                });
            };
            if path.len() > urdf.joints.len() {
                return Err(UrdfError::Malformed {
                    file: f(),
                    reason: "the joints form a loop".into(),
                });
            }
            path.push(j.clone());
            link = j.parent.link.clone();
        }
        path.reverse();
        let actuated: Vec<&urdf_rs::Joint> = path
            .iter()
            .filter(|j| {
                use urdf_rs::JointType as T;
                matches!(j.joint_type, T::Revolute | T::Continuous | T::Prismatic)
            })
            .collect();
        for j in &path {
            use urdf_rs::JointType as T;
            if !matches!(
                j.joint_type,
                T::Revolute | T::Continuous | T::Prismatic | T::Fixed
            ) {
                return Err(UrdfError::UnsupportedJoint {
                    file: f(),
                    joint: j.name.clone(),
                    kind: joint_kind(&j.joint_type),
                });
            }
        }
        if actuated.len() < MIN_CHAIN_JOINTS {
            return Err(UrdfError::ActuatedJoints {
                file: f(),
                base: base_link.into(),
                tip: tip_link.into(),
                count: actuated.len(),
                names: actuated
                    .iter()
                    .map(|j| j.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        // Moving joints off the chain are held rigid.
        let on_chain: Vec<&str> = path.iter().map(|j| j.name.as_str()).collect();
        for name in options.hold_joints.keys() {
            if on_chain.contains(&name.as_str()) {
                return Err(setting(
                    &format!("hold_joints.{name}"),
                    format!(
                        "<joint name=\"{name}\"> is on the chain {base_link} → {tip_link}; only joints off it are held"
                    ),
                ));
            }
        }
        let held = hold_off_chain_joints(&mut urdf, &on_chain, options)
            .map_err(|(name, reason)| setting(&format!("hold_joints.{name}"), reason))?;
        for h in held {
            warnings.push(format!(
                "<joint name=\"{}\" type=\"{}\"> is not on the chain {base_link} → {tip_link}: held rigid at {}",
                h.joint, h.kind, h.at
            ));
        }
        // Chain joints with the fixed transforms folded in.
        let mut joints = Vec::new();
        let mut acc = Isometry3::identity();
        for j in &path {
            acc *= urdf_pose(&j.origin);
            if matches!(j.joint_type, urdf_rs::JointType::Fixed) {
                continue;
            }
            let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
            let norm = axis.norm();
            if !(norm.is_finite() && norm > 1e-9) {
                return Err(UrdfError::BadJoint {
                    file: f(),
                    joint: j.name.clone(),
                    reason: "<axis xyz> must be a non-zero vector".into(),
                });
            }
            let continuous = matches!(j.joint_type, urdf_rs::JointType::Continuous);
            let (lower, upper) = if continuous {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (j.limit.lower, j.limit.upper)
            };
            if !continuous && lower.partial_cmp(&upper) != Some(std::cmp::Ordering::Less) {
                return Err(UrdfError::BadJoint {
                    file: f(),
                    joint: j.name.clone(),
                    reason: format!(
                        "<limit lower={lower} upper={upper}>: lower must be below upper"
                    ),
                });
            }
            let inf_if_zero = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
            let effort = if j.limit.effort > 0.0 {
                j.limit.effort
            } else {
                warnings.push(format!(
                    "<joint name=\"{}\"> <limit effort=\"0\"> (or none): the effort is unknown; limited to {} N m (default_effort_nm)",
                    j.name, options.default_effort_nm
                ));
                options.default_effort_nm
            };
            let kind = if matches!(j.joint_type, urdf_rs::JointType::Prismatic) {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            };
            joints.push(ChainJoint {
                name: j.name.clone(),
                kind,
                parent_from_joint: acc,
                axis: axis / norm,
                lower,
                upper,
                effort,
                velocity: inf_if_zero(j.limit.velocity),
                child_link: j.child.link.clone(),
            });
            acc = Isometry3::identity();
        }
        let last_from_tip = acc;
        // Every link carried rigidly by the base or by a chain joint (every joint off the
        // chain is fixed by now).
        let chain_children: Vec<&str> = joints.iter().map(|j| j.child_link.as_str()).collect();
        let mut carried = Vec::new();
        let mut stack: Vec<(String, Option<usize>, Isometry3<f64>)> =
            vec![(base_link.to_owned(), None, Isometry3::identity())];
        let mut seen = HashSet::new();
        while let Some((name, carrier, pose)) = stack.pop() {
            if !seen.insert(name.clone()) {
                return Err(UrdfError::Malformed {
                    file: f(),
                    reason: format!(
                        "<link name=\"{name}\"> is reached twice from <link name=\"{base_link}\">: the joints do not form a tree"
                    ),
                });
            }
            for j in urdf.joints.iter().filter(|j| j.parent.link == name) {
                let child = j.child.link.clone();
                if let Some(k) = chain_children.iter().position(|c| *c == child) {
                    stack.push((child, Some(k), Isometry3::identity()));
                } else if matches!(j.joint_type, urdf_rs::JointType::Fixed) {
                    stack.push((child, carrier, pose * urdf_pose(&j.origin)));
                }
            }
            carried.push((name, carrier, pose));
        }
        // Links without `<inertial>` that a chain joint moves get their geometry's.
        for (name, carrier, _) in &carried {
            let l = urdf
                .links
                .iter_mut()
                .find(|l| &l.name == name)
                .expect("checked");
            let given = options.link_masses.get(name).copied();
            if facts.links_with_inertial.contains(name) {
                if let Some(mass) = given {
                    let i = &l.inertial;
                    let k = if i.mass.value > 0.0 {
                        mass / i.mass.value
                    } else {
                        0.0
                    };
                    let t = &mut l.inertial.inertia;
                    for v in [
                        &mut t.ixx, &mut t.ixy, &mut t.ixz, &mut t.iyy, &mut t.iyz, &mut t.izz,
                    ] {
                        *v *= k;
                    }
                    l.inertial.mass.value = mass;
                }
                continue;
            }
            if carrier.is_none() && given.is_none() {
                continue;
            }
            let derived = super::inertia::from_geometry(l, options.density_kg_m3);
            let solid = match (derived, given) {
                (Some((solid, source)), None) => {
                    warnings.push(format!(
                        "<link name=\"{name}\"> has no <inertial>: {:.3} kg from its {source} geometry as a solid of {} kg/m³ (link_masses gives its mass)",
                        solid.mass, options.density_kg_m3
                    ));
                    solid
                }
                (Some((solid, _)), Some(mass)) => solid.with_mass(mass),
                (None, Some(mass)) => super::inertia::Solid {
                    mass,
                    com: Point3::origin(),
                    inertia: Matrix3::zeros(),
                },
                (None, None) => continue,
            };
            l.inertial = solid.to_urdf();
        }
        let frames = carried
            .iter()
            .map(|(link, carrier, pose)| LinkFrame {
                link: link.clone(),
                carrier: *carrier,
                carrier_from_link: *pose,
            })
            .collect();
        let mut links = Vec::new();
        for (name, carrier, pose) in carried {
            let l = urdf.links.iter().find(|l| l.name == name).expect("checked");
            let i = &l.inertial;
            if i.mass.value > 0.0 {
                let c = urdf_pose(&i.origin);
                let r = c.rotation.to_rotation_matrix().into_inner();
                let m = &i.inertia;
                let local = Matrix3::new(
                    m.ixx, m.ixy, m.ixz, m.ixy, m.iyy, m.iyz, m.ixz, m.iyz, m.izz,
                );
                links.push(LinkMass {
                    link: name.clone(),
                    carrier,
                    carrier_from_link: pose,
                    mass: i.mass.value,
                    com: Point3::from(c.translation.vector),
                    inertia: r * local * r.transpose(),
                });
            }
        }
        Ok(RobotModel {
            file: file.to_owned(),
            name: urdf.name.clone(),
            base_link: base_link.into(),
            tip_link: tip_link.into(),
            joints,
            last_from_tip,
            links,
            frames,
            warnings,
            urdf,
        })
    }

    /// The transform from `tip_link` to another link rigidly attached to it (e.g. the
    /// camera link), or `None` when `link` is not rigidly attached below the tip.
    pub fn tip_from_fixed_link(&self, link: &str) -> Option<Isometry3<f64>> {
        if link == self.tip_link {
            return Some(Isometry3::identity());
        }
        let j = self.urdf.joints.iter().find(|j| j.child.link == link)?;
        if !matches!(j.joint_type, urdf_rs::JointType::Fixed) {
            return None;
        }
        Some(self.tip_from_fixed_link(&j.parent.link)? * urdf_pose(&j.origin))
    }
}

/// Every number the dynamics and the collision shapes use must make sense (the physics
/// engine asserts on some of them): finite poses, positive sizes, non-negative masses
/// and inertia diagonals, non-zero axes, ordered finite limits. The error names the
/// element and the attribute.
fn check_numbers(urdf: &urdf_rs::Robot) -> Result<(), (String, String)> {
    fn finite(v: &[f64]) -> bool {
        v.iter().all(|x| x.is_finite())
    }
    let pose = |what: &str, p: &urdf_rs::Pose| -> Result<(), (String, String)> {
        if finite(&p.xyz.0) && finite(&p.rpy.0) {
            Ok(())
        } else {
            Err((
                format!("{what} <origin>"),
                format!("xyz {:?} and rpy {:?} must be finite", p.xyz.0, p.rpy.0),
            ))
        }
    };
    let geometry = |what: &str, g: &urdf_rs::Geometry| -> Result<(), (String, String)> {
        use urdf_rs::Geometry as G;
        let positive = |name: &str, v: &[f64]| {
            if v.iter().all(|x| x.is_finite() && *x > 0.0) {
                Ok(())
            } else {
                Err((
                    format!("{what} <{name}>"),
                    format!("sizes must be finite and positive, got {v:?}"),
                ))
            }
        };
        match g {
            G::Box { size } => positive("box size", &size.0),
            G::Cylinder { radius, length } => positive("cylinder", &[*radius, *length]),
            G::Capsule { radius, length } => positive("capsule", &[*radius, *length]),
            G::Sphere { radius } => positive("sphere", &[*radius]),
            G::Mesh { scale, .. } => match scale {
                Some(sc) if !sc.0.iter().all(|x| x.is_finite() && *x != 0.0) => Err((
                    format!("{what} <mesh scale>"),
                    format!("must be finite and non-zero, got {:?}", sc.0),
                )),
                _ => Ok(()),
            },
        }
    };
    for l in &urdf.links {
        let at = format!("<link name=\"{}\">", l.name);
        let i = &l.inertial;
        pose(&format!("{at} <inertial>"), &i.origin)?;
        if !(i.mass.value.is_finite() && i.mass.value >= 0.0) {
            return Err((
                format!("{at} <inertial> <mass value>"),
                format!("must be finite and ≥ 0, got {}", i.mass.value),
            ));
        }
        let t = &i.inertia;
        let all = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
        if !finite(&all) || t.ixx < 0.0 || t.iyy < 0.0 || t.izz < 0.0 {
            return Err((
                format!("{at} <inertial> <inertia>"),
                format!("entries must be finite with a non-negative diagonal, got {all:?}"),
            ));
        }
        for v in &l.visual {
            pose(&format!("{at} <visual>"), &v.origin)?;
            geometry(&format!("{at} <visual>"), &v.geometry)?;
        }
        for c in &l.collision {
            pose(&format!("{at} <collision>"), &c.origin)?;
            geometry(&format!("{at} <collision>"), &c.geometry)?;
        }
    }
    for j in &urdf.joints {
        let at = format!("<joint name=\"{}\">", j.name);
        pose(&at, &j.origin)?;
        // URDF ignores the axis and the limits of a fixed joint (and a floating or
        // spherical joint has no axis).
        use urdf_rs::JointType as T;
        if matches!(j.joint_type, T::Fixed) {
            continue;
        }
        let a = j.axis.xyz.0;
        let needs_axis = !matches!(j.joint_type, T::Floating | T::Spherical);
        if needs_axis && (!finite(&a) || a.iter().all(|x| *x == 0.0)) {
            return Err((
                format!("{at} <axis xyz>"),
                format!("must be a finite non-zero vector, got {a:?}"),
            ));
        }
        let lim = &j.limit;
        if !(finite(&[lim.lower, lim.upper]) && lim.lower <= lim.upper) {
            return Err((
                format!("{at} <limit lower upper>"),
                format!(
                    "must be finite with lower ≤ upper, got {} and {}",
                    lim.lower, lim.upper
                ),
            ));
        }
        for (name, v) in [("effort", lim.effort), ("velocity", lim.velocity)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((
                    format!("{at} <limit {name}>"),
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
    }
    Ok(())
}
