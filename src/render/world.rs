//! The third-person view of the workcell (`--view world`): a virtual observer camera
//! placed to see the target and the eye-in-hand camera(s), which are drawn as frusta.
//! Robot links join the same list of posed meshes ([`Scene::meshes`]).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::mesh::Mesh;
use super::scene::{PosedMesh, Rgb, Scene};
use crate::geometry::{Camera, Intrinsics};

/// The pose (`target_from_view`, OpenCV optical axes) of a camera at `eye` looking at
/// `at`, with `up` (in the same frame) appearing up in its image. `None` when `up` is
/// parallel to the viewing direction or `eye == at`.
pub fn look_at(eye: &Point3<f64>, at: &Point3<f64>, up: &Vector3<f64>) -> Option<Isometry3<f64>> {
    let z = (at - eye).try_normalize(1e-12)?;
    let down = -up;
    let y = (down - z * down.dot(&z)).try_normalize(1e-9)?;
    let x = y.cross(&z);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Some(Isometry3::from_parts(
        Translation3::from(eye.coords),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}

/// The frustum of `camera` drawn to `depth` (m) in its own frame: four rays from the
/// optical centre through the image corners, the image rectangle at `depth`, and a tick
/// from the top edge's middle towards −y (which way is up in the image).
pub fn frustum(camera: &Camera, depth: f64) -> Mesh {
    let k = &camera.intrinsics;
    let (w, h) = (camera.width as f64 - 0.5, camera.height as f64 - 0.5);
    let at = |u: f64, v: f64| {
        let m = k.pixel_to_normalized(nalgebra::Vector2::new(u, v));
        Point3::new(m.x * depth, m.y * depth, depth)
    };
    let c = [at(-0.5, -0.5), at(w, -0.5), at(w, h), at(-0.5, h)];
    let o = Point3::origin();
    let mut seg = Vec::new();
    for i in 0..4 {
        seg.push((o, c[i]));
        seg.push((c[i], c[(i + 1) % 4]));
    }
    let top = Point3::from((c[0].coords + c[1].coords) / 2.0);
    seg.push((top, top - Vector3::y() * 0.15 * (c[3] - c[0]).norm()));
    Mesh::lines(&seg)
}

/// A camera drawn into a scene at `target_from_camera`.
pub fn add_camera(
    scene: &mut Scene,
    camera: &Camera,
    target_from_camera: &Isometry3<f64>,
    depth: f64,
    colour: Rgb,
) {
    scene.meshes.push(PosedMesh {
        mesh: frustum(camera, depth),
        target_from_mesh: *target_from_camera,
        colour,
        lit: false,
    });
}

/// An observer that sees every point of `keep_in_view` (target corners, camera centres),
/// looking at their centroid from behind the cameras, with the cameras' mean image-up
/// direction up. Its image is `width × height` with a 60° horizontal field of view.
pub fn observer(
    keep_in_view: &[Point3<f64>],
    cameras: &[Isometry3<f64>],
    width: u32,
    height: u32,
) -> (Camera, Isometry3<f64>) {
    let n = keep_in_view.len().max(1) as f64;
    let centre = Point3::from(keep_in_view.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n);
    let radius = keep_in_view
        .iter()
        .map(|p| (p - centre).norm())
        .fold(0.0, f64::max)
        .max(0.1);
    // Mean direction from the centre to the cameras, and their mean "up" (−y).
    let mut back = cameras
        .iter()
        .map(|c| (c.translation.vector - centre.coords).normalize())
        .sum::<Vector3<f64>>();
    if back.norm() < 1e-6 {
        back = -Vector3::z();
    }
    let back = back.normalize();
    let mut up = cameras
        .iter()
        .map(|c| -(c.rotation * Vector3::y()))
        .sum::<Vector3<f64>>();
    if up.cross(&back).norm() < 1e-3 {
        up = back.cross(&Vector3::x());
        if up.norm() < 1e-3 {
            up = back.cross(&Vector3::y());
        }
    }
    // Sideways a little so the frusta do not point straight at the observer.
    let side = up.cross(&back).normalize();
    let dir = (back + 0.35 * side + 0.25 * up.normalize()).normalize();
    let fx = 0.5 * width as f64 / (30f64.to_radians()).tan();
    let half = (0.5 * width.min(height) as f64 / fx).atan();
    let distance = 1.15 * radius / half.sin();
    let eye = centre + dir * distance;
    let pose = look_at(&eye, &centre, &up).unwrap_or_else(|| {
        look_at(&eye, &centre, &Vector3::x()).expect("x and the view direction differ")
    });
    // Tighten the framing: centre the points' extent in the image and move along the
    // view axis until the farthest-out point sits at 90 % of the half field of view
    // (the bounding sphere above leaves most of the image empty when the points are
    // spread in depth). Moving the eye along its own axis by Δ adds Δ to every depth
    // and leaves the lateral coordinates as they are.
    let local: Vec<Vector3<f64>> = keep_in_view
        .iter()
        .map(|p| (pose.inverse() * p).coords)
        .collect();
    let (tx, ty) = (
        0.9 * 0.5 * width as f64 / fx,
        0.9 * 0.5 * height as f64 / fx,
    );
    let span = |f: fn(&Vector3<f64>) -> f64| {
        let lo = local.iter().map(f).fold(f64::INFINITY, f64::min);
        let hi = local.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + hi)
    };
    let (mx, my) = (span(|v| v.x), span(|v| v.y));
    let delta = local
        .iter()
        .map(|v| ((v.x - mx).abs() / tx).max((v.y - my).abs() / ty) - v.z)
        .fold(f64::NEG_INFINITY, f64::max);
    let pose = if delta.is_finite() {
        let shift = pose.rotation * Vector3::new(mx, my, -delta);
        Isometry3::from_parts(
            Translation3::from(pose.translation.vector + shift),
            pose.rotation,
        )
    } else {
        pose
    };
    let camera = Camera {
        intrinsics: Intrinsics {
            fx,
            fy: fx,
            skew: 0.0,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
        },
        width,
        height,
        distortion: None,
    };
    (camera, pose)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_puts_the_target_on_the_optical_axis_with_up_up() {
        let eye = Point3::new(1.0, -2.0, -3.0);
        let at = Point3::new(0.1, 0.2, 0.0);
        let up = Vector3::new(0.0, -1.0, 0.0);
        let pose = look_at(&eye, &at, &up).unwrap();
        let p = pose.inverse() * at;
        assert!(p.x.abs() < 1e-12 && p.y.abs() < 1e-12 && p.z > 0.0);
        // A point above the target (along up) appears above the centre: v < cy, y < 0.
        let q = pose.inverse() * (at + up * 0.1);
        assert!(q.y < 0.0);
        assert!((pose.rotation.to_rotation_matrix().matrix().determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn observer_sees_every_point() {
        let pts = [
            Point3::new(-0.2, -0.2, 0.0),
            Point3::new(0.2, 0.2, 0.0),
            Point3::new(-0.6, 0.7, -1.0),
            Point3::new(1.5, 2.8, -3.0),
        ];
        let cams = [look_at(&pts[2], &Point3::origin(), &-Vector3::y()).unwrap()];
        let (cam, pose) = observer(&pts, &cams, 640, 480);
        for p in pts {
            let px = cam.project(&(pose.inverse() * p)).unwrap();
            assert!(cam.border_margin(px) > 0.0, "{px}");
        }
    }
}
