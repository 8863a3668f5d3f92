//! Mass properties of a link that the URDF does not give (`<inertial>` missing): those of
//! its collision geometry (or, without any, its visual geometry) as a uniform solid of a
//! given density; meshes by their convex hull.

use nalgebra::{Isometry3, Matrix3, Point3};
use rapier3d::geometry::{MeshConverter, SharedShape};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::prelude::MassProperties;
use rapier3d_urdf::urdf_rs;

use super::model::urdf_pose;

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

fn pose_to_rapier(p: &Isometry3<f64>) -> Pose {
    let t = p.translation.vector;
    let q = p.rotation.coords;
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    )
}

/// The shapes of one URDF geometry, with their poses in the geometry's frame (meshes as
/// convex hulls; a mesh that cannot be read gives none).
fn shapes(g: &urdf_rs::Geometry) -> Vec<(SharedShape, Pose)> {
    use urdf_rs::Geometry as G;
    match g {
        G::Box { size } => vec![(
            SharedShape::cuboid(
                size[0] as f32 / 2.0,
                size[1] as f32 / 2.0,
                size[2] as f32 / 2.0,
            ),
            Pose::IDENTITY,
        )],
        // URDF cylinders are along z, rapier's along y.
        G::Cylinder { radius, length } => vec![(
            SharedShape::cylinder(*length as f32 / 2.0, *radius as f32),
            Pose::rotation(Vector::X * std::f32::consts::FRAC_PI_2),
        )],
        G::Capsule { radius, length } => vec![(
            SharedShape::capsule_z(*length as f32 / 2.0, *radius as f32),
            Pose::IDENTITY,
        )],
        G::Sphere { radius } => vec![(SharedShape::ball(*radius as f32), Pose::IDENTITY)],
        G::Mesh { filename, scale } => {
            let s = scale.map(|s| s.0).unwrap_or([1.0; 3]);
            let scale = Vector::new(s[0].abs() as f32, s[1].abs() as f32, s[2].abs() as f32);
            match rapier3d_meshloader::load_from_path(filename, &MeshConverter::ConvexHull, scale) {
                Ok(loaded) => loaded
                    .into_iter()
                    .filter_map(|l| l.ok())
                    .map(|l| (l.shape, l.pose))
                    .collect(),
                Err(_) => Vec::new(),
            }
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
        for (shape, pose) in shapes(geometry) {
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
