//! The full CCD perspective camera of thesis §2.4.3–2.4.4: intrinsics `K` with skew
//! (2.26), the pixel ↔ normalized mapping `p = K m̃` (2.27), and the projection of 3D
//! points in the camera (OpenCV optical) frame, optionally through plumb-bob distortion
//! (2.30)–(2.31).
//!
//! Pixel coordinates `(u, v)` have the centre of the top-left pixel at `(0, 0)`.

use nalgebra::{Matrix3, Point3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use super::distortion::{PlumbBob, UndistortError};

/// Eq. (2.26): `K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]]`, all in pixels
/// (`fx = f s_x`, `fy = f s_y`, `skew = f s_θ`, `(cx, cy)` the principal point).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    #[serde(default)]
    pub skew: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// K of thesis (6.1), the simulations of §6.1.1.
    pub const THESIS_6_1: Intrinsics = Intrinsics {
        fx: 458.0,
        fy: 462.0,
        skew: 0.01,
        cx: 323.0,
        cy: 237.0,
    };
    /// K of thesis (6.5), the calibrated camera of the robot experiments of §6.2.
    pub const THESIS_6_5: Intrinsics = Intrinsics {
        fx: 1120.10,
        fy: 1120.19,
        skew: 0.0,
        cx: 342.05,
        cy: 199.57,
    };

    /// The matrix `K` of (2.26).
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.fx, self.skew, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0,
        )
    }

    /// `K⁻¹` in closed form (upper triangular).
    pub fn inverse(&self) -> Matrix3<f64> {
        let (fx, fy, s, cx, cy) = (self.fx, self.fy, self.skew, self.cx, self.cy);
        Matrix3::new(
            1.0 / fx,
            -s / (fx * fy),
            (s * cy - cx * fy) / (fx * fy),
            0.0,
            1.0 / fy,
            -cy / fy,
            0.0,
            0.0,
            1.0,
        )
    }

    /// Intrinsics from a matrix of the form (2.26) (the last row must be `[0, 0, 1]`
    /// and the lower-left entries zero up to rounding, which this does not check).
    pub fn from_matrix(k: &Matrix3<f64>) -> Self {
        Self {
            fx: k[(0, 0)],
            fy: k[(1, 1)],
            skew: k[(0, 1)],
            cx: k[(0, 2)],
            cy: k[(1, 2)],
        }
    }

    /// (2.27): `p = K m̃`, for a non-homogeneous normalized point.
    pub fn normalized_to_pixel(&self, m: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            self.fx * m.x + self.skew * m.y + self.cx,
            self.fy * m.y + self.cy,
        )
    }

    /// Inverse of (2.27): `m̃ = K⁻¹ p`.
    pub fn pixel_to_normalized(&self, p: Vector2<f64>) -> Vector2<f64> {
        let y = (p.y - self.cy) / self.fy;
        let x = (p.x - self.cx - self.skew * y) / self.fx;
        Vector2::new(x, y)
    }

    /// Every reason why `K` cannot be a camera, as `(field, reason)`: non-finite
    /// entries, non-positive focal lengths (a singular or mirrored `K`).
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        for (name, v) in [
            ("fx", self.fx),
            ("fy", self.fy),
            ("skew", self.skew),
            ("cx", self.cx),
            ("cy", self.cy),
        ] {
            if !v.is_finite() {
                out.push((name, format!("must be a finite number, got {v}")));
            } else if (name == "fx" || name == "fy") && v <= 0.0 {
                out.push((
                    name,
                    format!("must be positive (K would be singular or mirrored), got {v}"),
                ));
            }
        }
        out
    }

    /// `Ok` when `K` can be a camera, else the first of [`Self::problems`].
    pub fn check(&self) -> Result<(), String> {
        match self.problems().into_iter().next() {
            Some((field, reason)) => Err(format!("{field} {reason}")),
            None => Ok(()),
        }
    }
}

/// A camera: intrinsics, image size in pixels and optional lens distortion.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub intrinsics: Intrinsics,
    pub width: u32,
    pub height: u32,
    pub distortion: Option<PlumbBob>,
}

/// Tolerance (normalized units) and iteration cap of the distortion inversion.
pub const UNDISTORT_TOL: f64 = 1e-12;
/// Iteration cap of the distortion inversion (§2.4.4.1 reports convergence in < 10).
pub const UNDISTORT_MAX_ITER: usize = 50;

impl Camera {
    /// A 640×480 camera without distortion, the image size of every thesis experiment.
    pub fn vga(intrinsics: Intrinsics) -> Self {
        Self {
            intrinsics,
            width: 640,
            height: 480,
            distortion: None,
        }
    }

    /// Project a point given in the camera frame to pixels. `None` when the point is
    /// not in front of the camera (Z ≤ 0).
    pub fn project(&self, p: &Point3<f64>) -> Option<Vector2<f64>> {
        if p.z <= 0.0 {
            return None;
        }
        let m = Vector2::new(p.x / p.z, p.y / p.z);
        Some(self.normalized_to_pixel(m))
    }

    /// Normalized point → pixel, through the distortion when there is one ((2.31)).
    pub fn normalized_to_pixel(&self, m: Vector2<f64>) -> Vector2<f64> {
        let md = match &self.distortion {
            Some(d) => d.distort(m),
            None => m,
        };
        self.intrinsics.normalized_to_pixel(md)
    }

    /// Pixel → undistorted normalized point (§2.4.4.1: `m̃_d = K⁻¹ p`, then `δ⁻¹`).
    pub fn pixel_to_normalized(&self, p: Vector2<f64>) -> Result<Vector2<f64>, UndistortError> {
        let md = self.intrinsics.pixel_to_normalized(p);
        match &self.distortion {
            Some(d) => d.undistort(md, UNDISTORT_TOL, UNDISTORT_MAX_ITER),
            None => Ok(md),
        }
    }

    /// Signed distance in pixels from `p` to the nearest image border: positive inside
    /// the image. The image spans `[-0.5, width − 0.5] × [-0.5, height − 0.5]` since pixel
    /// centres sit at integer coordinates.
    pub fn border_margin(&self, p: Vector2<f64>) -> f64 {
        let w = self.width as f64;
        let h = self.height as f64;
        (p.x + 0.5)
            .min(w - 0.5 - p.x)
            .min(p.y + 0.5)
            .min(h - 0.5 - p.y)
    }

    /// Whether `p` is in the image (`border_margin(p) ≥ 0`; false for a NaN point), by
    /// four comparisons: the test of every projected rim point.
    #[inline]
    pub fn contains(&self, p: Vector2<f64>) -> bool {
        let (w, h) = (self.width as f64, self.height as f64);
        p.x >= -0.5 && p.x <= w - 0.5 && p.y >= -0.5 && p.y <= h - 0.5
    }
}

/// The homogeneous normalized point `m̃ = [x, y, 1]`.
pub fn homogeneous(m: Vector2<f64>) -> Vector3<f64> {
    Vector3::new(m.x, m.y, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn k61() -> Intrinsics {
        Intrinsics {
            fx: 458.0,
            fy: 462.0,
            skew: 0.01,
            cx: 323.0,
            cy: 237.0,
        }
    }

    #[test]
    fn inverse_is_inverse() {
        let k = Intrinsics {
            fx: 468.2,
            fy: 427.2,
            skew: 1.0,
            cx: 310.0,
            cy: 230.0,
        };
        assert!((k.matrix() * k.inverse() - Matrix3::identity()).norm() < 1e-14);
    }

    proptest! {
        #[test]
        fn pixel_normalized_round_trip(x in -1.0..1.0f64, y in -1.0..1.0f64) {
            let k = k61();
            let m = Vector2::new(x, y);
            let p = k.normalized_to_pixel(m);
            let pk = k.matrix() * homogeneous(m);
            prop_assert!((p - pk.xy()).norm() < 1e-10);
            prop_assert!((k.pixel_to_normalized(p) - m).norm() < 1e-12);
        }

        #[test]
        fn distorted_round_trip(x in -0.5..0.5f64, y in -0.5..0.5f64) {
            let cam = Camera {
                intrinsics: k61(), width: 640, height: 480,
                distortion: Some(PlumbBob { c1: -0.2, c2: 0.05, c3: 0.0, p1: 0.001, p2: -0.0005 }),
            };
            let p = cam.normalized_to_pixel(Vector2::new(x, y));
            let back = cam.pixel_to_normalized(p).unwrap();
            prop_assert!((back - Vector2::new(x, y)).norm() < 1e-10);
        }
    }

    #[test]
    fn projection_of_point_behind_is_none() {
        let cam = Camera {
            intrinsics: k61(),
            width: 640,
            height: 480,
            distortion: None,
        };
        assert!(cam.project(&Point3::new(0.0, 0.0, -1.0)).is_none());
        let p = cam.project(&Point3::new(0.0, 0.0, 2.0)).unwrap();
        assert_eq!(p, Vector2::new(323.0, 237.0));
        assert_eq!(cam.border_margin(Vector2::new(0.0, 100.0)), 0.5);
    }

    proptest! {
        /// `contains` is `border_margin ≥ 0`, and rejects NaN.
        #[test]
        fn contains_is_a_nonnegative_margin(u in -5.0f64..650.0, v in -5.0f64..490.0) {
            let cam = Camera { intrinsics: k61(), width: 640, height: 480, distortion: None };
            let p = Vector2::new(u, v);
            prop_assert_eq!(cam.contains(p), cam.border_margin(p) >= 0.0);
            prop_assert!(!cam.contains(Vector2::new(f64::NAN, v)));
        }
    }

    #[test]
    fn check_rejects_bad_focal() {
        let mut k = k61();
        k.fx = 0.0;
        assert!(k.check().is_err());
        k.fx = f64::NAN;
        assert!(k.check().is_err());
    }
}
