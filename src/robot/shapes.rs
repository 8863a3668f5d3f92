//! A URDF `<geometry>` as parry shapes (rapier's f32 types): boxes, cylinders, capsules
//! and spheres as they are, meshes by their convex hull. The solids a link without
//! `<inertial>` is weighed from (`robot::inertia`) and the bodies the plan check's
//! collision queries use (`robot::collision`).

use nalgebra::Isometry3;
use rapier3d::geometry::{MeshConverter, SharedShape};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d_urdf::urdf_rs;

/// An f64 isometry as rapier's f32 pose.
pub(crate) fn pose_to_rapier(p: &Isometry3<f64>) -> Pose {
    let t = p.translation.vector;
    let q = p.rotation.coords;
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    )
}

/// The shapes of one URDF geometry, with their poses in the geometry's frame (meshes as
/// convex hulls; a mesh that cannot be read gives none).
pub(crate) fn geometry_shapes(g: &urdf_rs::Geometry) -> Vec<(SharedShape, Pose)> {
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
