//! The arm as described by a URDF file: the serial chain from a base link to a tip link,
//! its joint limits, and the mass properties of every link the chain carries. Parsed with
//! `rapier3d_urdf::urdf_rs` (the same parser that builds the rapier multibody).
//!
//! Every error names the file and the URDF element (`link`, `joint`) at fault.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs;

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
    #[error("{file}: <joint name=\"{joint}\" type=\"{kind}\">: unsupported joint type on the chain (revolute, continuous and fixed only)")]
    UnsupportedJoint {
        file: PathBuf,
        joint: String,
        kind: String,
    },
    #[error("{file}: the chain {base} → {tip} has {count} actuated joints ({names}); a 6-DOF arm needs exactly 6 revolute joints")]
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
    #[error("{file}: <joint name=\"{joint}\"> moves <link name=\"{link}\"> but is not on the chain {base} → {tip}")]
    Branch {
        file: PathBuf,
        joint: String,
        link: String,
        base: String,
        tip: String,
    },
}

/// One revolute joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    pub name: String,
    /// The joint frame in the parent joint's frame (or in the base link for the first
    /// joint) at q = 0, including the fixed joints between them.
    pub parent_from_joint: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Position limits (rad); ±∞ for continuous joints.
    pub lower: f64,
    pub upper: f64,
    /// Effort (N m) and velocity (rad/s) limits; ∞ when the URDF gives 0.
    pub effort: f64,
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
    /// Non-fatal problems (meshes that cannot be loaded and were replaced).
    pub warnings: Vec<String>,
    /// The parsed URDF, with unloadable meshes replaced by primitives.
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

impl RobotModel {
    /// Load `file` and extract the chain `base_link → tip_link`.
    pub fn load(file: &Path, base_link: &str, tip_link: &str) -> Result<Self, UrdfError> {
        let text = std::fs::read_to_string(file).map_err(|e| UrdfError::Io {
            file: file.to_owned(),
            reason: e.to_string(),
        })?;
        let dir = file.parent().unwrap_or(Path::new("."));
        Self::from_str(&text, file, dir, base_link, tip_link)
    }

    /// Parse URDF text; `file` names it in errors, `mesh_dir` resolves mesh paths.
    pub fn from_str(
        text: &str,
        file: &Path,
        mesh_dir: &Path,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self, UrdfError> {
        let f = || file.to_owned();
        let mut urdf = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Malformed {
            file: f(),
            reason: e.to_string(),
        })?;
        check_numbers(&urdf).map_err(|(element, reason)| UrdfError::Invalid {
            file: f(),
            element,
            reason,
        })?;
        let warnings = replace_unreadable_meshes(&mut urdf, mesh_dir);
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
                matches!(
                    j.joint_type,
                    urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
                )
            })
            .collect();
        for j in &path {
            use urdf_rs::JointType as T;
            if !matches!(j.joint_type, T::Revolute | T::Continuous | T::Fixed) {
                return Err(UrdfError::UnsupportedJoint {
                    file: f(),
                    joint: j.name.clone(),
                    kind: format!("{:?}", j.joint_type).to_lowercase(),
                });
            }
        }
        if actuated.len() != 6 {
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
            joints.push(ChainJoint {
                name: j.name.clone(),
                parent_from_joint: acc,
                axis: axis / norm,
                lower,
                upper,
                effort: inf_if_zero(j.limit.effort),
                velocity: inf_if_zero(j.limit.velocity),
                child_link: j.child.link.clone(),
            });
            acc = Isometry3::identity();
        }
        let last_from_tip = acc;
        // Every link carried rigidly by the base or by a chain joint. Links hanging from
        // other moving joints would not be a serial arm.
        let chain_children: Vec<&str> = joints.iter().map(|j| j.child_link.as_str()).collect();
        let mut links = Vec::new();
        let mut stack: Vec<(String, Option<usize>, Isometry3<f64>)> =
            vec![(base_link.to_owned(), None, Isometry3::identity())];
        while let Some((name, carrier, pose)) = stack.pop() {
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
            for j in urdf.joints.iter().filter(|j| j.parent.link == name) {
                let child = j.child.link.clone();
                if matches!(j.joint_type, urdf_rs::JointType::Fixed) {
                    stack.push((child, carrier, pose * urdf_pose(&j.origin)));
                } else if let Some(k) = chain_children.iter().position(|c| *c == child) {
                    stack.push((child, Some(k), Isometry3::identity()));
                } else {
                    return Err(UrdfError::Branch {
                        file: f(),
                        joint: j.name.clone(),
                        link: child,
                        base: base_link.into(),
                        tip: tip_link.into(),
                    });
                }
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
        let a = j.axis.xyz.0;
        if !finite(&a) || a.iter().all(|x| *x == 0.0) {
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

/// Why rapier's mesh loader cannot turn the file into a collision shape, if it cannot
/// (rapier3d-urdf would then drop the shape without a word).
fn mesh_read_problem(path: &Path) -> Option<String> {
    let converter = rapier3d::geometry::MeshConverter::TriMesh;
    let scale = rapier3d::math::Vector::splat(1.0);
    match rapier3d_meshloader::load_from_path(path, &converter, scale) {
        Err(e) => Some(format!("{} cannot be read: {e}", path.display())),
        Ok(shapes) if shapes.is_empty() => Some(format!("{} holds no mesh", path.display())),
        Ok(shapes) => shapes.into_iter().find_map(|s| {
            s.err()
                .map(|e| format!("{} is not a valid triangle mesh: {e}", path.display()))
        }),
    }
}

/// Meshes the loader cannot read (missing file, unknown format, unreadable or empty
/// contents) are replaced by a small
/// box so that the link keeps a collision shape; each replacement is reported.
fn replace_unreadable_meshes(urdf: &mut urdf_rs::Robot, mesh_dir: &Path) -> Vec<String> {
    let mut warnings = Vec::new();
    let mut check = |link: &str, what: &str, g: &mut urdf_rs::Geometry| {
        if let urdf_rs::Geometry::Mesh { filename, .. } = g {
            let name = filename.trim_start_matches("file://");
            let path = mesh_dir.join(name);
            let ext = path
                .extension()
                .map(|e| e.to_string_lossy().to_lowercase())
                .unwrap_or_default();
            let supported = matches!(ext.as_str(), "stl" | "obj" | "dae");
            let problem = if name.starts_with("package://") {
                Some("package:// URIs are not resolved".to_owned())
            } else if !supported {
                Some(format!("format `.{ext}` is not supported (stl, obj, dae)"))
            } else if !path.is_file() {
                Some(format!("{} does not exist", path.display()))
            } else {
                mesh_read_problem(&path)
            };
            if let Some(p) = problem {
                warnings.push(format!(
                    "<link name=\"{link}\"> <{what}> mesh `{filename}`: {p}; replaced by a 5 cm box"
                ));
                *g = urdf_rs::Geometry::Box {
                    size: urdf_rs::Vec3([0.05, 0.05, 0.05]),
                };
            }
        }
    };
    for l in &mut urdf.links {
        let name = l.name.clone();
        for v in &mut l.visual {
            check(&name, "visual", &mut v.geometry);
        }
        for c in &mut l.collision {
            check(&name, "collision", &mut c.geometry);
        }
    }
    warnings
}
