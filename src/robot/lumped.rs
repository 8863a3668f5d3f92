//! The arm as rapier steps it: one rigid body per chain link, every link fixed to it
//! (flanges, tool frames, the camera, side branches held rigid) lumped into that body's
//! mass properties, and no colliders.
//!
//! A link welded to its carrier moves with it, so lumping changes no motion: the
//! composite body has the summed mass, the mass-weighted centre of mass and the inertia
//! `Σ_b R_b I_b R_bᵀ + m_b (|d_b|² I − d_b d_bᵀ)` about it (parallel axes, `d_b` from the
//! composite's centre of mass to the link's). What it saves is rapier's per-link work
//! in every 1.2 kHz step (the multibody's mass matrix and Coriolis terms, its forward
//! kinematics), which a zero-mass frame link costs as much as a real one. The collision
//! checks (`robot::collision`) have their own parry3d shapes; the arm has no contacts
//! in the simulation (self-contacts are off), so colliders in the rapier world would
//! only be carried through its broad phase and narrow phase at every step.

use nalgebra::{Matrix3, Point3};
use rapier3d_urdf::urdf_rs;

use super::inertia::Solid;
use super::model::{pose_to_urdf, LinkMass, RobotModel};

/// The composite body of the links in `parts`, in the frame their `carrier_from_link`
/// poses are given in.
pub(crate) fn composite(parts: &[&LinkMass]) -> Solid {
    let mass: f64 = parts.iter().map(|l| l.mass).sum();
    if mass <= 0.0 {
        return Solid {
            mass: 0.0,
            com: Point3::origin(),
            inertia: Matrix3::zeros(),
        };
    }
    let com_of = |l: &LinkMass| l.carrier_from_link * l.com;
    let com = Point3::from(
        parts
            .iter()
            .map(|l| com_of(l).coords * l.mass)
            .sum::<nalgebra::Vector3<f64>>()
            / mass,
    );
    let mut inertia = Matrix3::zeros();
    for l in parts {
        let r = l
            .carrier_from_link
            .rotation
            .to_rotation_matrix()
            .into_inner();
        let d = com_of(l) - com;
        inertia += r * l.inertia * r.transpose()
            + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * l.mass;
    }
    Solid { mass, com, inertia }
}

/// The name of the body that carries chain joint `k`'s child (`None`: the base).
pub(crate) fn body_name(model: &RobotModel, carrier: Option<usize>) -> &str {
    match carrier {
        Some(k) => &model.joints[k].child_link,
        None => &model.base_link,
    }
}

/// The URDF rapier builds the multibody from: the base link and one link per chain
/// joint's child, each with the lumped mass of everything it carries and no geometry;
/// the chain joints as the model has them (type, axis, limits), each placed in the
/// previous chain link's frame.
pub(crate) fn lumped_urdf(model: &RobotModel) -> urdf_rs::Robot {
    let carriers = std::iter::once(None).chain((0..model.joints.len()).map(Some));
    let links = carriers
        .map(|carrier| {
            let parts: Vec<&LinkMass> = model
                .links
                .iter()
                .filter(|l| l.carrier == carrier)
                .collect();
            urdf_rs::Link {
                name: body_name(model, carrier).to_owned(),
                inertial: composite(&parts).to_urdf(),
                visual: Vec::new(),
                collision: Vec::new(),
            }
        })
        .collect();
    let joints = model
        .joints
        .iter()
        .enumerate()
        .map(|(k, j)| {
            let original = model
                .urdf
                .joints
                .iter()
                .find(|u| u.name == j.name)
                .expect("a chain joint is a URDF joint");
            let parent = body_name(model, k.checked_sub(1));
            urdf_rs::Joint {
                origin: pose_to_urdf(&j.parent_from_joint),
                parent: urdf_rs::LinkName {
                    link: parent.to_owned(),
                },
                child: urdf_rs::LinkName {
                    link: j.child_link.clone(),
                },
                ..original.clone()
            }
        })
        .collect();
    urdf_rs::Robot {
        name: model.urdf.name.clone(),
        links,
        joints,
        materials: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;
    use proptest::prelude::*;

    fn part(mass: f64, pose: Isometry3<f64>, com: [f64; 3], diag: [f64; 3]) -> LinkMass {
        LinkMass {
            link: String::new(),
            carrier: Some(0),
            carrier_from_link: pose,
            mass,
            com: Point3::from(com),
            inertia: Matrix3::from_diagonal(&diag.into()),
        }
    }

    proptest! {
        /// The composite's inertia about any axis through any point equals the sum of
        /// the parts' inertias about it (each by the parallel-axis theorem), and its
        /// centre of mass is the parts' first moment over the total mass.
        #[test]
        fn composite_is_the_sum_of_its_parts(
            m1 in 0.1f64..50.0, m2 in 0.1f64..50.0,
            t1 in prop::array::uniform3(-1.0f64..1.0), t2 in prop::array::uniform3(-1.0f64..1.0),
            r1 in prop::array::uniform3(-3.0f64..3.0), r2 in prop::array::uniform3(-3.0f64..3.0),
            c1 in prop::array::uniform3(-0.3f64..0.3), c2 in prop::array::uniform3(-0.3f64..0.3),
            d1 in prop::array::uniform3(0.01f64..2.0), d2 in prop::array::uniform3(0.01f64..2.0),
            axis in prop::array::uniform3(-1.0f64..1.0), at in prop::array::uniform3(-2.0f64..2.0),
        ) {
            let iso = |t: [f64; 3], r: [f64; 3]| {
                Isometry3::new(nalgebra::Vector3::from(t), nalgebra::Vector3::from(r))
            };
            let a = part(m1, iso(t1, r1), c1, d1);
            let b = part(m2, iso(t2, r2), c2, d2);
            let s = composite(&[&a, &b]);
            prop_assume!(nalgebra::Vector3::from(axis).norm() > 0.1);
            let u = nalgebra::Vector3::from(axis).normalize();
            let p = Point3::from(at);
            // Inertia about the line through p along u, of a body of mass m, centre c
            // and central inertia i (in the common frame).
            let about = |m: f64, c: Point3<f64>, i: Matrix3<f64>| {
                let d = c - p;
                let perp = d - u * d.dot(&u);
                (u.transpose() * i * u)[0] + m * perp.norm_squared()
            };
            let world = |l: &LinkMass| {
                let r = l.carrier_from_link.rotation.to_rotation_matrix().into_inner();
                (l.carrier_from_link * l.com, r * l.inertia * r.transpose())
            };
            let (ca, ia) = world(&a);
            let (cb, ib) = world(&b);
            let parts = about(m1, ca, ia) + about(m2, cb, ib);
            let whole = about(s.mass, s.com, s.inertia);
            prop_assert!((parts - whole).abs() < 1e-9 * (1.0 + parts));
            let first = (ca.coords * m1 + cb.coords * m2) / (m1 + m2);
            prop_assert!((s.com.coords - first).norm() < 1e-12);
            prop_assert!((s.mass - (m1 + m2)).abs() < 1e-12);
        }
    }
}
