//! What a robot run shows in a recording: the frame chain W → links →
//! camera for `foxglove.FrameTransform`, the joint states of every step, and the
//! links' visual geometry from the URDF as `foxglove.SceneUpdate` entities locked to
//! the links' frames (so a 3D panel shows the arm moving).

use nalgebra::Isometry3;
use rapier3d_urdf::urdf_rs;

use super::model::{urdf_pose, RobotModel};
use crate::foxglove::{self as fg, Color, Pose, Timestamp};
use crate::platform::{FrameLink, JointSample, JointStates, CAMERA_FRAME, WORLD_FRAME};

/// The name of the frame W in recordings: the base link when it is the URDF's `world`
/// link, else a `world` frame above it (identity).
fn parent_of_base(model: &RobotModel) -> Option<FrameLink> {
    (model.base_link != WORLD_FRAME).then(|| FrameLink {
        parent: WORLD_FRAME.to_owned(),
        child: model.base_link.clone(),
        parent_from_child: Isometry3::identity(),
    })
}

/// The frame tree of one step, as the URDF nests it: world → base → each link in its
/// parent link's frame (`parent⁻¹ · link`, both poses in W) → … → flange, then the
/// camera's optical frame on the tip by the hand-eye transform (4.3). A link whose
/// parent is not among `links` hangs from the base frame. Links are in the order of
/// `links` (sorted names: a stable order for the recording).
pub fn frame_chain(
    model: &RobotModel,
    links: &[(String, Isometry3<f64>)],
    tip_from_camera: &Isometry3<f64>,
) -> Vec<FrameLink> {
    let base_frame = if model.base_link == WORLD_FRAME {
        WORLD_FRAME.to_owned()
    } else {
        model.base_link.clone()
    };
    let pose_of = |name: &str| links.iter().find(|(n, _)| n == name).map(|(_, p)| *p);
    let mut out: Vec<FrameLink> = parent_of_base(model).into_iter().collect();
    for (name, pose) in links {
        if name == &model.base_link {
            continue;
        }
        let parent = model
            .urdf
            .joints
            .iter()
            .find(|j| &j.child.link == name)
            .map(|j| j.parent.link.as_str())
            .filter(|p| *p == model.base_link || pose_of(p).is_some());
        let (parent_frame, parent_from_child) = match parent {
            Some(p) if p != model.base_link => (
                p.to_owned(),
                pose_of(p).expect("filtered above").inverse() * pose,
            ),
            _ => (base_frame.clone(), *pose),
        };
        out.push(FrameLink {
            parent: parent_frame,
            child: name.clone(),
            parent_from_child,
        });
    }
    out.push(FrameLink {
        parent: model.tip_link.clone(),
        child: CAMERA_FRAME.to_owned(),
        parent_from_child: *tip_from_camera,
    });
    out
}

/// The joint states of a sample, named after the URDF joints.
pub fn joint_states(model: &RobotModel, s: &JointSample) -> JointStates {
    JointStates {
        names: model.joints.iter().map(|j| j.name.clone()).collect(),
        position: s.q.to_vec(),
        reference: s.q_ref.to_vec(),
        torque: s.torque.to_vec(),
    }
}

fn urdf_colour(model: &RobotModel, visual: &urdf_rs::Visual) -> Color {
    let named = visual.material.as_ref().and_then(|m| {
        m.color.as_ref().map(|c| c.rgba).or_else(|| {
            model
                .urdf
                .materials
                .iter()
                .find(|g| g.name == m.name)
                .and_then(|g| g.color.as_ref().map(|c| c.rgba))
        })
    });
    match named {
        Some(c) => Color::rgba(c[0], c[1], c[2], c[3]),
        None => Color::rgba(0.7, 0.7, 0.7, 1.0),
    }
}

/// One `foxglove.SceneEntity` per link with visual geometry (boxes, cylinders,
/// spheres; meshes were replaced by primitives when the model was loaded), locked to
/// the link's frame.
pub fn link_entities(model: &RobotModel) -> Vec<fg::SceneEntity> {
    let ts = Timestamp::from_nanos(0);
    let mut out = Vec::new();
    for link in &model.urdf.links {
        if link.visual.is_empty() {
            continue;
        }
        let mut e = fg::SceneEntity::new(ts, &link.name, &format!("robot/{}", link.name));
        for v in &link.visual {
            let pose = Pose::from_isometry(&urdf_pose(&v.origin));
            let color = urdf_colour(model, v);
            match &v.geometry {
                urdf_rs::Geometry::Box { size } => e.cubes.push(fg::CubePrimitive {
                    pose,
                    size: fg::Vector3 {
                        x: size[0],
                        y: size[1],
                        z: size[2],
                    },
                    color,
                }),
                urdf_rs::Geometry::Sphere { radius } => e.spheres.push(fg::SpherePrimitive {
                    pose,
                    size: fg::Vector3 {
                        x: 2.0 * radius,
                        y: 2.0 * radius,
                        z: 2.0 * radius,
                    },
                    color,
                }),
                urdf_rs::Geometry::Cylinder { radius, length }
                | urdf_rs::Geometry::Capsule { radius, length } => {
                    // foxglove.CylinderPrimitive: axis along z of its pose, as URDF's.
                    e.cylinders.push(fg::CylinderPrimitive {
                        pose,
                        size: fg::Vector3 {
                            x: 2.0 * radius,
                            y: 2.0 * radius,
                            z: *length,
                        },
                        bottom_scale: 1.0,
                        top_scale: 1.0,
                        color,
                    })
                }
                urdf_rs::Geometry::Mesh { .. } => {}
            }
        }
        out.push(e);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kr16() -> RobotModel {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/kr16.urdf");
        RobotModel::load(&p, "world", "flange").unwrap()
    }

    #[test]
    fn every_link_with_visuals_becomes_an_entity_with_its_primitives() {
        let m = kr16();
        let entities = link_entities(&m);
        let with_visuals = m.urdf.links.iter().filter(|l| !l.visual.is_empty()).count();
        assert_eq!(entities.len(), with_visuals);
        assert!(entities.len() >= 7, "base + 6 links");
        for e in &entities {
            let n = e.cubes.len() + e.spheres.len() + e.cylinders.len();
            assert!(n > 0, "{} has no primitive", e.id);
            assert!(e.frame_locked);
        }
    }

    #[test]
    fn the_frames_nest_as_the_urdf_and_end_at_the_camera_on_the_tip() {
        let m = kr16();
        let base = Isometry3::translation(0.0, 0.0, 0.0);
        let l1 = Isometry3::translation(0.0, 0.0, 0.675);
        let l2 = Isometry3::translation(0.26, 0.0, 0.675);
        let links = vec![
            ("base_link".to_owned(), base),
            ("link_1".to_owned(), l1),
            ("link_2".to_owned(), l2),
        ];
        let cam = Isometry3::translation(0.0, -0.07, 0.04);
        let chain = frame_chain(&m, &links, &cam);
        let find = |c: &str| chain.iter().find(|l| l.child == c).unwrap();
        assert_eq!(find("base_link").parent, WORLD_FRAME);
        assert_eq!(find("link_1").parent, "base_link");
        assert_eq!(find("link_2").parent, "link_1");
        // Composing the tree gives back the poses in W.
        let w_l2 = find("base_link").parent_from_child
            * find("link_1").parent_from_child
            * find("link_2").parent_from_child;
        assert!((w_l2.translation.vector - l2.translation.vector).norm() < 1e-12);
        let last = chain.last().unwrap();
        assert_eq!(
            (last.parent.as_str(), last.child.as_str()),
            ("flange", CAMERA_FRAME)
        );
        assert_eq!(last.parent_from_child, cam);
    }
}
