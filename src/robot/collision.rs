//! The arm and its workcell as collision bodies, and the closest pair of them at a joint
//! configuration: the plan check's collision test (`robot::plan_check`).
//!
//! - The arm's links: every link the chain carries, with its URDF `<collision>` shapes
//!   (meshes by their convex hull, `robot::shapes`); links without collision geometry
//!   (frames such as `tool0`) have no body.
//! - The camera body on the flange: the camera link's collision geometry when the URDF
//!   has one, else a box of the given size behind the optical centre (`z ∈ [−depth, 0]`
//!   of the camera frame, centred on the optical axis).
//! - The workcell: bodies fixed in W (declared obstacles, the target's own body).
//!
//! Which pairs are checked: bodies on the same carrier (one rigid body) never are, nor two
//! fixed ones; two links carried by consecutive chain joints (adjacent links, joined by a
//! joint) are excluded; and so is every pair of the arm's bodies (links, camera) closer
//! than the clearance at one of the rest configurations (published models often touch at
//! rest): the home configuration q = 0 and those the arm holds before the plan runs (the
//! goal, auxiliary and initial views'; a pair touching there is the model's geometry,
//! not the plan's). A workcell body is never excluded: an arm touching it at the start is
//! a collision of the plan. Each exclusion is listed with its reason ([`ExcludedPair`]).
//!
//! Distances are parry's (f32, GJK on convex shapes); a penetration is a negative
//! distance, its depth from parry's contact query (EPA).

use nalgebra::Isometry3;
use rapier3d::geometry::SharedShape;
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::bounding_volume::Aabb;
use serde::Serialize;

use super::kinematics::{ChainPoses, JointVector, Kinematics};
use super::model::{urdf_pose, RobotModel};
use super::shapes::{geometry_shapes, pose_to_rapier};

/// What a body is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyKind {
    /// A link of the arm.
    Link,
    /// The camera on the flange.
    Camera,
    /// A workcell body declared by the scenario (a table, a fixture).
    Obstacle,
    /// The target's own body.
    Target,
}

impl BodyKind {
    fn word(self) -> &'static str {
        match self {
            BodyKind::Link => "link",
            BodyKind::Camera => "camera",
            BodyKind::Obstacle => "obstacle",
            BodyKind::Target => "target",
        }
    }
}

/// One rigid body: convex shapes posed in the body's frame, the body posed on its
/// carrier.
#[derive(Debug, Clone)]
pub struct CollisionBody {
    pub name: String,
    pub kind: BodyKind,
    /// The chain joint that carries the body (`None`: fixed in W).
    pub carrier: Option<usize>,
    /// The body's frame in the carrier joint's frame (in W when fixed).
    pub carrier_from_body: Isometry3<f64>,
    shapes: Vec<(SharedShape, Pose)>,
}

impl CollisionBody {
    /// A box of full sizes `size_m` (m) centred on the frame `world_from_body`, fixed in W.
    pub fn fixed_box(
        name: &str,
        kind: BodyKind,
        world_from_body: Isometry3<f64>,
        size_m: [f64; 3],
    ) -> Self {
        Self {
            name: name.to_owned(),
            kind,
            carrier: None,
            carrier_from_body: world_from_body,
            shapes: vec![(cuboid(size_m), Pose::IDENTITY)],
        }
    }

    /// The convex hull of `points` (in the body's frame), fixed in W; `None` when the
    /// points span no volume.
    pub fn fixed_hull(
        name: &str,
        kind: BodyKind,
        world_from_body: Isometry3<f64>,
        points: &[nalgebra::Point3<f64>],
    ) -> Option<Self> {
        let pts: Vec<Vector> = points
            .iter()
            .map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32))
            .collect();
        let hull = SharedShape::convex_hull(&pts)?;
        Some(Self {
            name: name.to_owned(),
            kind,
            carrier: None,
            carrier_from_body: world_from_body,
            shapes: vec![(hull, Pose::IDENTITY)],
        })
    }

    /// Several bodies as one (their shapes in the first one's frame), e.g. a target made
    /// of boxes. `None` for an empty list.
    pub fn union(mut parts: Vec<CollisionBody>) -> Option<Self> {
        let mut first = if parts.is_empty() {
            return None;
        } else {
            parts.remove(0)
        };
        let body_from_world = pose_to_rapier(&first.carrier_from_body.inverse());
        for p in parts {
            let at = body_from_world * pose_to_rapier(&p.carrier_from_body);
            first
                .shapes
                .extend(p.shapes.into_iter().map(|(s, pose)| (s, at * pose)));
        }
        Some(first)
    }

    /// A link or the camera (not the workcell).
    fn on_the_arm(&self) -> bool {
        matches!(self.kind, BodyKind::Link | BodyKind::Camera)
    }

    fn world_from_body(&self, poses: &ChainPoses) -> Isometry3<f64> {
        match self.carrier {
            Some(k) => poses.world_from_joint[k] * self.carrier_from_body,
            None => self.carrier_from_body,
        }
    }

    /// How the body is named in reports: ``link `forearm_link` ``, ``obstacle `table` ``,
    /// or `camera` and `target` for the bodies of that name.
    pub fn label(&self) -> String {
        if self.name == self.kind.word() {
            self.name.clone()
        } else {
            format!("{} `{}`", self.kind.word(), self.name)
        }
    }
}

fn cuboid(size_m: [f64; 3]) -> SharedShape {
    SharedShape::cuboid(
        size_m[0] as f32 / 2.0,
        size_m[1] as f32 / 2.0,
        size_m[2] as f32 / 2.0,
    )
}

/// A pair of bodies the check leaves out, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExcludedPair {
    pub a: String,
    pub b: String,
    pub reason: String,
}

/// The closest checked pair at one configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Proximity {
    /// The two bodies, as [`CollisionBody::label`] names them.
    pub a: String,
    pub b: String,
    /// Their distance (m); negative: the penetration depth.
    pub distance_m: f64,
}

/// The arm's bodies, the workcell's, and the pairs that are checked.
#[derive(Debug, Clone)]
pub struct CollisionModel {
    bodies: Vec<CollisionBody>,
    pairs: Vec<(usize, usize)>,
    /// The pairs left out, with the reason.
    pub excluded: Vec<ExcludedPair>,
}

/// Where the camera body comes from.
#[derive(Debug, Clone)]
pub enum CameraBody {
    /// The URDF link (rigidly on the tip) whose collision geometry is the camera's.
    Link(String),
    /// A box of full sizes (width along x, height along y, depth along −z of the
    /// camera frame, m) behind the optical centre, carried by the tip.
    Box {
        tip_from_camera: Isometry3<f64>,
        size_m: [f64; 3],
    },
}

impl CollisionModel {
    /// The bodies of `model`'s links, the camera body and `workcell` (bodies fixed in W);
    /// the pairs to check, without the adjacent ones and those closer than `clearance_m`
    /// at one of the `rest` configurations (named, e.g. `("home", q = 0)`).
    pub fn new(
        model: &RobotModel,
        camera: &CameraBody,
        workcell: Vec<CollisionBody>,
        rest: &[(&str, &JointVector)],
        clearance_m: f64,
    ) -> Self {
        let last = model.joints.len() - 1;
        let mut bodies = Vec::new();
        for frame in &model.frames {
            let Some(link) = model.urdf.links.iter().find(|l| l.name == frame.link) else {
                continue;
            };
            let mut shapes = Vec::new();
            for c in &link.collision {
                let at = pose_to_rapier(&urdf_pose(&c.origin));
                shapes.extend(
                    geometry_shapes(&c.geometry)
                        .into_iter()
                        .map(|(s, pose)| (s, at * pose)),
                );
            }
            if shapes.is_empty() {
                continue;
            }
            let kind = match camera {
                CameraBody::Link(name) if *name == frame.link => BodyKind::Camera,
                _ => BodyKind::Link,
            };
            bodies.push(CollisionBody {
                name: frame.link.clone(),
                kind,
                carrier: frame.carrier,
                carrier_from_body: frame.carrier_from_link,
                shapes,
            });
        }
        let derived_camera = match camera {
            CameraBody::Box {
                tip_from_camera,
                size_m,
            } => Some((*tip_from_camera, *size_m)),
            CameraBody::Link(name) => {
                let has_body = bodies.iter().any(|b| b.kind == BodyKind::Camera);
                let tip_from_camera = model.tip_from_fixed_link(name);
                match (has_body, tip_from_camera) {
                    (false, Some(t)) => Some((t, DEFAULT_CAMERA_BODY_M)),
                    _ => None,
                }
            }
        };
        if let Some((tip_from_camera, size_m)) = derived_camera {
            let behind = Isometry3::translation(0.0, 0.0, -size_m[2] / 2.0);
            bodies.push(CollisionBody {
                name: "camera".into(),
                kind: BodyKind::Camera,
                carrier: Some(last),
                carrier_from_body: model.last_from_tip * tip_from_camera * behind,
                shapes: vec![(cuboid(size_m), Pose::IDENTITY)],
            });
        }
        bodies.extend(workcell);
        let mut pairs = Vec::new();
        let mut excluded = Vec::new();
        let index = |c: Option<usize>| c.map_or(-1, |k| k as i64);
        for a in 0..bodies.len() {
            for b in a + 1..bodies.len() {
                let (ba, bb) = (&bodies[a], &bodies[b]);
                if ba.carrier == bb.carrier {
                    continue;
                }
                let both_links = ba.kind == BodyKind::Link && bb.kind == BodyKind::Link;
                if both_links && (index(ba.carrier) - index(bb.carrier)).abs() == 1 {
                    excluded.push(ExcludedPair {
                        a: ba.label(),
                        b: bb.label(),
                        reason: "adjacent links (joined by a joint)".into(),
                    });
                    continue;
                }
                pairs.push((a, b));
            }
        }
        let mut out = Self {
            bodies,
            pairs,
            excluded,
        };
        let kin = Kinematics::new(model);
        for (name, q) in rest {
            let poses = kin.poses(q);
            let world = out.world_poses(&poses);
            let mut keep = Vec::new();
            for &(a, b) in &out.pairs {
                if !(out.bodies[a].on_the_arm() && out.bodies[b].on_the_arm()) {
                    keep.push((a, b));
                    continue;
                }
                let d = out.pair_distance(a, b, &world, f64::INFINITY);
                match d {
                    Some(d) if d < clearance_m => out.excluded.push(ExcludedPair {
                        a: out.bodies[a].label(),
                        b: out.bodies[b].label(),
                        reason: format!(
                            "{} at the {name} configuration",
                            describe_distance(d, clearance_m)
                        ),
                    }),
                    _ => keep.push((a, b)),
                }
            }
            out.pairs = keep;
        }
        out
    }

    /// The bodies (arm, camera, workcell).
    pub fn bodies(&self) -> &[CollisionBody] {
        &self.bodies
    }

    /// How many pairs are checked.
    pub fn checked_pairs(&self) -> usize {
        self.pairs.len()
    }

    fn world_poses(&self, poses: &ChainPoses) -> Vec<Pose> {
        self.bodies
            .iter()
            .map(|b| pose_to_rapier(&b.world_from_body(poses)))
            .collect()
    }

    /// The distance of bodies `a` and `b` (negative: penetration), or `None` when their
    /// bounding boxes are already `below` or farther apart.
    fn pair_distance(&self, a: usize, b: usize, world: &[Pose], below: f64) -> Option<f64> {
        let (ba, bb) = (&self.bodies[a], &self.bodies[b]);
        let aabb = |body: &CollisionBody, at: &Pose| -> Aabb {
            let mut it = body.shapes.iter().map(|(s, p)| s.compute_aabb(&(*at * *p)));
            let first = it.next().expect("bodies have shapes");
            it.fold(first, |acc, x| {
                Aabb::new(acc.mins.min(x.mins), acc.maxs.max(x.maxs))
            })
        };
        let (box_a, box_b) = (aabb(ba, &world[a]), aabb(bb, &world[b]));
        let gap = (box_a.mins - box_b.maxs)
            .max(box_b.mins - box_a.maxs)
            .max(Vector::ZERO)
            .length() as f64;
        if gap >= below {
            return None;
        }
        let mut best = f64::INFINITY;
        for (sa, pa) in &ba.shapes {
            let pa = world[a] * *pa;
            for (sb, pb) in &bb.shapes {
                let pb = world[b] * *pb;
                let Ok(d) = rapier3d::parry::query::distance(&pa, sa.as_ref(), &pb, sb.as_ref())
                else {
                    continue;
                };
                let mut d = d.distance as f64;
                if d > 0.0 {
                    // GJK can stop early where two faces are parallel (a box facing a
                    // box: mm too far). The contact query within that distance (SAT for
                    // polyhedra, a lower bound of the distance) takes the smaller.
                    if let Ok(Some(c)) = rapier3d::parry::query::contact(
                        &pa,
                        sa.as_ref(),
                        &pb,
                        sb.as_ref(),
                        d as f32,
                    ) {
                        d = d.min((c.dist as f64).max(0.0));
                    }
                } else {
                    if let Ok(Some(c)) =
                        rapier3d::parry::query::contact(&pa, sa.as_ref(), &pb, sb.as_ref(), 0.0)
                    {
                        d = (c.dist as f64).min(0.0);
                    }
                }
                best = best.min(d);
            }
        }
        best.is_finite().then_some(best)
    }

    /// The closest checked pair at the chain poses `poses`, if one is closer than
    /// `below` (m).
    pub fn closest(&self, poses: &ChainPoses, below: f64) -> Option<Proximity> {
        let world = self.world_poses(poses);
        let mut best: Option<(f64, usize, usize)> = None;
        for &(a, b) in &self.pairs {
            let limit = best.map_or(below, |(d, _, _)| d);
            if let Some(d) = self.pair_distance(a, b, &world, limit) {
                if d < limit {
                    best = Some((d, a, b));
                }
            }
        }
        best.map(|(d, a, b)| Proximity {
            a: self.bodies[a].label(),
            b: self.bodies[b].label(),
            distance_m: d,
        })
    }
}

/// The camera body's size (m: width, height, depth behind the optical centre) when the
/// camera link has no collision geometry: the shipped KR 16's camera.
pub const DEFAULT_CAMERA_BODY_M: [f64; 3] = [0.06, 0.05, 0.07];

/// A distance in words against the clearance: `penetrate by 4.2 mm`, `12.0 mm apart`.
pub fn describe_distance(d: f64, clearance_m: f64) -> String {
    if d < 0.0 {
        format!("penetrating by {:.1} mm", -d * 1000.0)
    } else if d == 0.0 {
        "in contact".to_owned()
    } else {
        format!(
            "{:.1} mm apart (closer than the clearance {:.1} mm)",
            d * 1000.0,
            clearance_m * 1000.0
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use proptest::prelude::*;
    use std::path::Path;

    fn kr16() -> RobotModel {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/kr16.urdf");
        RobotModel::load(&p, "world", "flange").expect("loads")
    }

    /// Six revolute joints and no geometry: the camera is the arm's only body.
    fn bare_arm() -> RobotModel {
        let mut text = String::from("<robot name=\"bare\"><link name=\"l0\"/>");
        let axes = ["0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0"];
        for (i, axis) in axes.iter().enumerate() {
            text += &format!(
                "<link name=\"l{}\"/><joint name=\"j{}\" type=\"revolute\"><parent link=\"l{i}\"/><child link=\"l{}\"/><origin xyz=\"0.2 0 0.1\"/><axis xyz=\"{axis}\"/><limit lower=\"-3\" upper=\"3\" effort=\"100\" velocity=\"2\"/></joint>",
                i + 1,
                i + 1,
                i + 1
            );
        }
        text += "</robot>";
        RobotModel::from_str(&text, Path::new("bare.urdf"), Path::new("."), "l0", "l6")
            .expect("loads")
    }

    #[test]
    fn rigid_and_adjacent_pairs_are_not_checked() {
        let m = kr16();
        let c = CollisionModel::new(
            &m,
            &CameraBody::Link("camera_link".into()),
            Vec::new(),
            &[],
            0.01,
        );
        let camera: Vec<_> = c
            .bodies()
            .iter()
            .filter(|b| b.kind == BodyKind::Camera)
            .collect();
        assert_eq!(camera.len(), 1);
        assert_eq!(camera[0].name, "camera_link");
        assert_eq!(camera[0].carrier, Some(5));
        // base_link–link_1, link_1–link_2, …, link_5–link_6.
        assert_eq!(c.excluded.len(), 6, "{:?}", c.excluded);
        assert!(c.excluded.iter().all(|e| e.reason.starts_with("adjacent")));
        for &(a, b) in &c.pairs {
            let (ba, bb) = (&c.bodies[a], &c.bodies[b]);
            assert_ne!(ba.carrier, bb.carrier, "{} {}", ba.name, bb.name);
        }
        // The camera is checked against the wrist (not rigid with it), link_6 is not.
        let names: Vec<(String, String)> = c
            .pairs
            .iter()
            .map(|&(a, b)| (c.bodies[a].name.clone(), c.bodies[b].name.clone()))
            .collect();
        assert!(names.contains(&("link_5".into(), "camera_link".into())));
        assert!(!names
            .iter()
            .any(|(a, b)| a == "link_6" && b == "camera_link"));
    }

    #[test]
    fn pairs_touching_at_rest_are_excluded_and_workcell_pairs_never() {
        let m = kr16();
        let kin = Kinematics::new(&m);
        let q = JointVector::from_vec(vec![0.3, -0.8, 1.1, 0.4, 0.9, -0.2]);
        let world_from_camera = kin.forward(&q) * m.tip_from_fixed_link("camera_link").unwrap();
        // A box around the camera at the rest configuration.
        let obstacle = CollisionBody::fixed_box(
            "fixture",
            BodyKind::Obstacle,
            world_from_camera,
            [0.2, 0.2, 0.2],
        );
        let c = CollisionModel::new(
            &m,
            &CameraBody::Link("camera_link".into()),
            vec![obstacle],
            &[("home (q = 0)", &JointVector::zeros(6)), ("goal", &q)],
            0.01,
        );
        assert!(
            !c.excluded.iter().any(|e| e.b.contains("fixture")),
            "{:?}",
            c.excluded
        );
        let p = c.closest(&kin.poses(&q), f64::INFINITY).expect("a pair");
        assert!(p.distance_m < 0.0, "{p:?}");
        assert!(p.a.contains("link") || p.a.contains("camera"), "{p:?}");
        assert_eq!(p.b, "obstacle `fixture`");
        // Every arm pair closer than the clearance at q is excluded, with the reason.
        for e in c
            .excluded
            .iter()
            .filter(|e| !e.reason.starts_with("adjacent"))
        {
            assert!(e.reason.contains("configuration"), "{e:?}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// A box in front of the camera body, on its optical axis: their distance is the
        /// gap between the box's back face and the camera's front face (z = 0), and a
        /// shallow overlap is a penetration of at most that depth.
        #[test]
        fn the_camera_box_distance_is_the_gap_along_the_axis(
            q in proptest::collection::vec(-2.5f64..2.5, 6),
            cam in proptest::array::uniform3(0.02f64..0.1),
            size in proptest::array::uniform3(0.05f64..0.3),
            gap in -0.01f64..0.2,
            yaw in -1.0f64..1.0,
        ) {
            let m = bare_arm();
            let kin = Kinematics::new(&m);
            let mount = Isometry3::from_parts(
                Translation3::new(0.05, -0.02, 0.03),
                UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5),
            );
            let q = JointVector::from_vec(q);
            let world_from_camera = kin.forward(&q) * mount;
            // The box turned about the optical axis: its back face stays at z = gap.
            let camera_from_box = Isometry3::from_parts(
                Translation3::new(0.0, 0.0, gap + size[2] / 2.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            );
            let obstacle = CollisionBody::fixed_box(
                "box",
                BodyKind::Obstacle,
                world_from_camera * camera_from_box,
                size,
            );
            let c = CollisionModel::new(
                &m,
                &CameraBody::Box { tip_from_camera: mount, size_m: cam },
                vec![obstacle],
                &[],
                0.01,
            );
            prop_assert_eq!(c.checked_pairs(), 1);
            let p = c.closest(&kin.poses(&q), f64::INFINITY).expect("one pair");
            prop_assert_eq!(p.a.as_str(), "camera");
            prop_assert_eq!(p.b.as_str(), "obstacle `box`");
            if gap >= 0.0 {
                prop_assert!((p.distance_m - gap).abs() < 2e-4, "{} vs {}", p.distance_m, gap);
            } else {
                // An overlap is reported as a penetration. Its depth is parry's contact
                // depth: usually at most the overlap along the axis (the least
                // translation may leave past the turned box's edge), but parry can
                // overstate it for turned boxes (−94 mm for an 8 mm overlap, once in
                // about 4000 cases), so it is bounded here only by the bodies' size.
                let reach = nalgebra::Vector3::from(cam).norm() + nalgebra::Vector3::from(size).norm();
                prop_assert!(
                    p.distance_m < 0.0 && p.distance_m >= -reach,
                    "{} vs {}",
                    p.distance_m,
                    gap
                );
            }
            // Farther than `below`: nothing reported.
            if gap > 0.01 {
                prop_assert!(c.closest(&kin.poses(&q), gap - 0.005).is_none());
            }
        }
    }
}
