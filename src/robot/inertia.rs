//! Mass properties of a link that the URDF does not give (`<inertial>` missing): those of
//! its collision geometry (or, without any, its visual geometry) as a uniform solid of a
//! given density; meshes by their convex hull.

use nalgebra::{Matrix3, Point3};
use rapier3d::prelude::MassProperties;
use rapier3d_urdf::urdf_rs;

use super::model::urdf_pose;
use super::shapes::{geometry_shapes, pose_to_rapier};

/// Mass (kg), centre of mass and inertia about it (kg m², link axes), in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Solid {
    pub mass: f64,
    pub com: Point3<f64>,
    pub inertia: Matrix3<f64>,
}

impl Solid {
    /// The same body scaled to `mass`.
    pub fn with_mass(&self, mass: f64) -> Solid {
        let k = if self.mass > 0.0 {
            mass / self.mass
        } else {
            0.0
        };
        Solid {
            mass,
            com: self.com,
            inertia: self.inertia * k,
        }
    }

    /// As a URDF `<inertial>`.
    pub fn to_urdf(&self) -> urdf_rs::Inertial {
        let m = &self.inertia;
        urdf_rs::Inertial {
            origin: urdf_rs::Pose {
                xyz: urdf_rs::Vec3([self.com.x, self.com.y, self.com.z]),
                rpy: urdf_rs::Vec3([0.0, 0.0, 0.0]),
            },
            mass: urdf_rs::Mass { value: self.mass },
            inertia: urdf_rs::Inertia {
                ixx: m[(0, 0)],
                ixy: m[(0, 1)],
                ixz: m[(0, 2)],
                iyy: m[(1, 1)],
                iyz: m[(1, 2)],
                izz: m[(2, 2)],
            },
        }
    }
}

/// The link's collision geometry (or, without any, its visual geometry) as a solid of
/// `density` (kg/m³), and which geometry it came from; `None` without geometry.
pub(crate) fn from_geometry(link: &urdf_rs::Link, density: f64) -> Option<(Solid, &'static str)> {
    let (parts, source): (Vec<(&urdf_rs::Pose, &urdf_rs::Geometry)>, _) =
        if !link.collision.is_empty() {
            (
                link.collision
                    .iter()
                    .map(|c| (&c.origin, &c.geometry))
                    .collect(),
                "collision",
            )
        } else if !link.visual.is_empty() {
            (
                link.visual
                    .iter()
                    .map(|v| (&v.origin, &v.geometry))
                    .collect(),
                "visual",
            )
        } else {
            return None;
        };
    let mut total = MassProperties::default();
    for (origin, geometry) in parts {
        let at = urdf_pose(origin);
        for (shape, pose) in geometry_shapes(geometry) {
            let mp = shape
                .mass_properties(density as f32)
                .transform_by(&(pose_to_rapier(&at) * pose));
            total += mp;
        }
    }
    let mass = total.mass() as f64;
    if !(mass.is_finite() && mass > 0.0) {
        return None;
    }
    let c = total.local_com;
    let m = total.reconstruct_inertia_matrix();
    let inertia = Matrix3::from_fn(|i, j| m.col(j)[i] as f64);
    // Symmetric to the last bit, as a URDF gives it.
    let inertia = (inertia + inertia.transpose()) * 0.5;
    Some((
        Solid {
            mass,
            com: Point3::new(c.x as f64, c.y as f64, c.z as f64),
            inertia,
        },
        source,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(geometry: urdf_rs::Geometry, origin: [f64; 3]) -> urdf_rs::Link {
        urdf_rs::Link {
            name: "l".into(),
            inertial: Default::default(),
            visual: Vec::new(),
            collision: vec![urdf_rs::Collision {
                name: None,
                origin: urdf_rs::Pose {
                    xyz: urdf_rs::Vec3(origin),
                    rpy: urdf_rs::Vec3([0.0; 3]),
                },
                geometry,
            }],
        }
    }

    #[test]
    fn a_box_has_the_textbook_inertia() {
        let l = link(
            urdf_rs::Geometry::Box {
                size: urdf_rs::Vec3([0.1, 0.2, 0.3]),
            },
            [0.0, 0.0, 0.5],
        );
        let (s, source) = from_geometry(&l, 1000.0).unwrap();
        assert_eq!(source, "collision");
        assert!((s.mass - 6.0).abs() < 1e-4, "{}", s.mass);
        assert!((s.com.z - 0.5).abs() < 1e-6);
        let ixx = 6.0 / 12.0 * (0.2f64.powi(2) + 0.3f64.powi(2));
        assert!((s.inertia[(0, 0)] - ixx).abs() < 1e-5, "{}", s.inertia);
        assert!(s.inertia[(0, 1)].abs() < 1e-7);
    }

    #[test]
    fn a_cylinder_is_along_z() {
        let l = link(
            urdf_rs::Geometry::Cylinder {
                radius: 0.1,
                length: 1.0,
            },
            [0.0; 3],
        );
        let (s, _) = from_geometry(&l, 1000.0).unwrap();
        let m = 1000.0 * std::f64::consts::PI * 0.01;
        assert!((s.mass - m).abs() < 1e-3 * m);
        assert!((s.inertia[(2, 2)] - m * 0.01 / 2.0).abs() < 1e-3 * m * 0.005);
        assert!(s.inertia[(0, 0)] > s.inertia[(2, 2)]);
    }
}
