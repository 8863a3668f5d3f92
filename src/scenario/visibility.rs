//! What is wrong with a view of the target, point by point and by how much: a point
//! behind the camera (its depth), outside the image (its pixel, by how many pixels and
//! past which edge), hidden by the target's own solid; with what to change.

use nalgebra::{Isometry3, Point3};

use crate::geometry::{Camera, Solid};

/// The problems of every point of `points` (target frame) seen from `target_from_camera`,
/// as one message, or `None` when every point is in sight.
pub fn view_problems(
    camera: &Camera,
    points: &[Point3<f64>],
    solid: Option<&Solid>,
    target_from_camera: &Isometry3<f64>,
) -> Option<String> {
    let camera_from_target = target_from_camera.inverse();
    let eye = Point3::from(target_from_camera.translation.vector);
    let (w, h) = (camera.width as f64, camera.height as f64);
    let mut behind = Vec::new();
    let mut outside = Vec::new();
    let mut hidden = Vec::new();
    for (j, p) in points.iter().enumerate() {
        let c = camera_from_target * p;
        if c.z <= 0.0 {
            behind.push(format!("point {j} at depth {:.3} m", c.z));
            continue;
        }
        let Some(px) = camera.project(&c) else {
            behind.push(format!("point {j} at depth {:.3} m", c.z));
            continue;
        };
        if !camera.contains(px) {
            let mut edges = Vec::new();
            if px.x < -0.5 {
                edges.push(format!("{:.1} px past the left edge", -0.5 - px.x));
            }
            if px.x > w - 0.5 {
                edges.push(format!("{:.1} px past the right edge", px.x - (w - 0.5)));
            }
            if px.y < -0.5 {
                edges.push(format!("{:.1} px past the top edge", -0.5 - px.y));
            }
            if px.y > h - 0.5 {
                edges.push(format!("{:.1} px past the bottom edge", px.y - (h - 0.5)));
            }
            outside.push(format!(
                "point {j} at ({:.1}, {:.1}) px, {}",
                px.x,
                px.y,
                edges.join(" and ")
            ));
            continue;
        }
        if solid.is_some_and(|s| s.hides(&eye, p)) {
            hidden.push(j);
        }
    }
    let mut parts = Vec::new();
    if !behind.is_empty() {
        parts.push(format!(
            "target {} behind the camera ({}): turn the camera to face the target",
            if behind.len() == 1 {
                "point is"
            } else {
                "points are"
            },
            behind.join("; ")
        ));
    }
    if !outside.is_empty() {
        parts.push(format!(
            "target {} outside the image ({}): turn the camera towards {} or move it back",
            if outside.len() == 1 {
                "point is"
            } else {
                "points are"
            },
            outside.join("; "),
            if outside.len() == 1 { "it" } else { "them" },
        ));
    }
    if !hidden.is_empty() {
        let list: Vec<String> = hidden.iter().map(|j| j.to_string()).collect();
        parts.push(format!(
            "target point{} {} {} hidden by the target's own solid (target.boxes) in this view: move the camera to the side of {} face",
            if hidden.len() == 1 { "" } else { "s" },
            list.join(", "),
            if hidden.len() == 1 { "is" } else { "are" },
            if hidden.len() == 1 { "its" } else { "their" },
        ));
    }
    (!parts.is_empty()).then(|| parts.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Intrinsics;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn square() -> Vec<Point3<f64>> {
        vec![
            Point3::new(-0.1, -0.1, 0.0),
            Point3::new(0.1, -0.1, 0.0),
            Point3::new(0.1, 0.1, 0.0),
            Point3::new(-0.1, 0.1, 0.0),
        ]
    }

    #[test]
    fn a_point_past_an_edge_is_reported_with_its_distance() {
        let camera = Camera::vga(Intrinsics::THESIS_6_1);
        // Head-on at 0.5 m, shifted so that points 1 and 2 (x = +0.1) leave on the left.
        let pose = Isometry3::from_parts(
            Translation3::new(0.45, 0.0, -0.5),
            UnitQuaternion::identity(),
        );
        let m = view_problems(&camera, &square(), None, &pose).unwrap();
        // x = 0.1 − 0.45 = −0.35 m at 0.5 m: u = 323 − 458 · 0.7 = 2.4 px is inside; the
        // points at x = −0.1 are at u = 323 − 458 · 1.1 = −180.8 px.
        assert!(m.contains("points are outside the image"), "{m}");
        assert!(m.contains("point 0 at (-180.8"), "{m}");
        assert!(m.contains("180.3 px past the left edge"), "{m}");
        assert!(!m.contains("point 1 at"), "{m}");
        assert!(m.contains("move it back"), "{m}");
    }

    #[test]
    fn points_behind_and_hidden_are_named() {
        let camera = Camera::vga(Intrinsics::THESIS_6_1);
        let behind = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, -0.5),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI),
        );
        let m = view_problems(&camera, &square(), None, &behind).unwrap();
        assert!(
            m.contains("behind the camera") && m.contains("point 3 at depth -0.500 m"),
            "{m}"
        );
        let cube = Solid::new([([-0.1; 3], [0.1; 3])]);
        let on_faces = vec![Point3::new(0.1, 0.0, 0.0), Point3::new(-0.1, 0.0, 0.0)];
        let side = Isometry3::from_parts(
            Translation3::new(0.8, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2),
        );
        let m = view_problems(&camera, &on_faces, Some(&cube), &side).unwrap();
        assert!(m.contains("target point 1 is hidden"), "{m}");
        assert!(view_problems(&camera, &on_faces[..1], Some(&cube), &side).is_none());
    }
}
