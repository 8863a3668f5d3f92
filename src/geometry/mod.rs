//! Geometry shared by every stage: rigid motions, Euler conventions, the camera model
//! with its lens distortion, conics ([`conic`]: the image of a circle, the direct
//! ellipse fit, Sampson distance, pole and polar, line–conic intersections, pencils),
//! real eigenpairs of general 3×3 matrices ([`eigen3`]), absolute orientation
//! ([`alignment`]), the perspective-three-point poses ([`p3p`]) and the box solids that
//! hide a non-planar target's points ([`solid`]).
//!
//! Frames follow ARCHITECTURE.md ("Frames and naming"): camera frames use the OpenCV optical convention
//! (x right, y down, z forward); poses are `Isometry3<f64>` named `a_from_b`.

pub mod alignment;
pub mod camera;
pub mod conic;
pub mod distortion;
pub mod eigen3;
pub mod euler;
pub mod p3p;
pub mod se3;
pub mod solid;

pub use camera::{homogeneous, Camera, Intrinsics};
pub use distortion::PlumbBob;
pub use euler::EulerConvention;
pub use se3::{axis_angle, rodrigues, rotation_angle, skew, twist_exp, twist_log, Twist};
pub use solid::Solid;
