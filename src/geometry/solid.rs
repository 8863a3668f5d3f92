//! The solid that carries a non-planar target's points (`[[target.boxes]]`): a union of
//! boxes aligned with the target frame's axes, and which points it hides from a camera.

use nalgebra::{Point3, Vector3};

/// A union of axis-aligned boxes in the target frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Solid {
    /// `(min, max)` corners of each box (m).
    boxes: Vec<(Vector3<f64>, Vector3<f64>)>,
}

/// How far (m) inside a box the segment to a point must pass for the point to be hidden:
/// a point on a face turned to the camera, or on an edge seen from its side, stays in
/// sight.
const INSIDE_M: f64 = 1e-9;

impl Solid {
    pub fn new(boxes: impl IntoIterator<Item = ([f64; 3], [f64; 3])>) -> Self {
        Self {
            boxes: boxes
                .into_iter()
                .map(|(a, b)| (Vector3::from(a), Vector3::from(b)))
                .collect(),
        }
    }

    /// Whether the solid hides `point` (on its surface or anywhere) from a camera at
    /// `eye`: the segment between them passes through a box's interior (slab test, each
    /// box shrunk by [`INSIDE_M`]). A point on a face turned away from the camera is hidden
    /// by its own box.
    pub fn hides(&self, eye: &Point3<f64>, point: &Point3<f64>) -> bool {
        let d = point - eye;
        self.boxes.iter().any(|(lo, hi)| {
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            for k in 0..3 {
                let (a, b) = (lo[k] + INSIDE_M, hi[k] - INSIDE_M);
                if d[k].abs() < 1e-15 {
                    if eye[k] <= a || eye[k] >= b {
                        return false;
                    }
                    continue;
                }
                let (mut ta, mut tb) = ((a - eye[k]) / d[k], (b - eye[k]) / d[k]);
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                }
                t0 = t0.max(ta);
                t1 = t1.min(tb);
                if t0 >= t1 {
                    return false;
                }
            }
            true
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cube_hides_the_faces_turned_away_and_what_lies_behind_it() {
        let cube = Solid::new([([-0.1; 3], [0.1; 3])]);
        let eye = Point3::new(1.0, 0.8, 0.6);
        // Faces +x, +y, +z are turned to the eye; −x, −y, −z away.
        for (p, hidden) in [
            (Point3::new(0.1, 0.02, -0.03), false),
            (Point3::new(0.05, 0.1, 0.0), false),
            (Point3::new(-0.02, 0.03, 0.1), false),
            (Point3::new(-0.1, 0.02, -0.03), true),
            (Point3::new(0.05, -0.1, 0.0), true),
            (Point3::new(-0.02, 0.03, -0.1), true),
            (Point3::new(-0.5, -0.4, -0.3), true), // behind the cube
            (Point3::new(0.5, -0.4, -0.3), false), // beside it
            (Point3::new(0.1, 0.1, 0.1), false),   // the nearest corner
        ] {
            assert_eq!(cube.hides(&eye, &p), hidden, "{p}");
        }
    }

    #[test]
    fn a_step_hides_part_of_the_step_below() {
        // A lower slab and a box on it: from low on the +x side, the slab's top behind
        // the box is hidden, in front of it seen.
        let steps = Solid::new([
            ([-0.2, -0.2, 0.0], [0.2, 0.2, 0.05]),
            ([-0.1, -0.1, 0.05], [0.1, 0.1, 0.15]),
        ]);
        let eye = Point3::new(1.0, 0.0, 0.2);
        assert!(!steps.hides(&eye, &Point3::new(0.15, 0.0, 0.05)));
        assert!(steps.hides(&eye, &Point3::new(-0.15, 0.0, 0.05)));
    }
}
