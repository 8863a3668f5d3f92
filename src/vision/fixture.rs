//! Test fixture: exact synthetic images of dots (filled discs or rings on a plane)
//! seen by a pinhole camera, so that the ground truth is the analytic projection.
//!
//! Every pixel whose footprint may meet a rim is supersampled 16×16: each sample's ray
//! (through [`Camera::pixel_to_normalized`], hence through the lens distortion when the
//! camera has one) is intersected with the target plane `z = 0` of T and tested against
//! the circles. Pixels far from every rim are 0 or 1 exactly. Not a renderer: slow,
//! CPU-only, for tests.

use image::GrayImage;
use nalgebra::{Isometry3, Point3, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::geometry::conic::{circle_image, Conic};
use crate::geometry::Camera;

/// A dot in the plane `z = 0` of the target frame: a disc, or a ring when
/// `hole_radius > 0`.
#[derive(Debug, Clone, Copy)]
pub struct Disc {
    pub centre: Vector2<f64>,
    pub radius: f64,
    pub hole_radius: f64,
}

/// What to draw.
#[derive(Debug, Clone)]
pub struct Scene {
    pub camera: Camera,
    pub discs: Vec<Disc>,
    pub background: f64,
    pub foreground: f64,
    /// σ of Gaussian pixel noise (grey levels), 0 for none.
    pub noise: f64,
    pub seed: u64,
}

/// Samples per pixel side.
const SS: usize = 16;

impl Scene {
    /// Dark discs of radius `radius` (the first one a ring of inner radius `radius/2`
    /// when `marker`) at the given target points.
    pub fn dots(camera: Camera, points: &[Point3<f64>], radius: f64, marker: bool) -> Self {
        let discs = points
            .iter()
            .enumerate()
            .map(|(j, p)| Disc {
                centre: p.xy().coords,
                radius,
                hole_radius: if marker && j == 0 { radius / 2.0 } else { 0.0 },
            })
            .collect();
        Self {
            camera,
            discs,
            background: 220.0,
            foreground: 30.0,
            noise: 0.0,
            seed: 0,
        }
    }

    fn hit(&self, target_from_camera: &Isometry3<f64>, p: Vector2<f64>) -> Option<Vector2<f64>> {
        let m = self.camera.pixel_to_normalized(p).ok()?;
        let o = target_from_camera.translation.vector;
        let d = target_from_camera.rotation * Vector3::new(m.x, m.y, 1.0);
        let t = -o.z / d.z;
        (t > 0.0).then(|| (o + d * t).xy())
    }

    /// The image seen from `target_from_camera`.
    pub fn render(&self, target_from_camera: &Isometry3<f64>) -> GrayImage {
        let cam = &self.camera;
        let mut cover = vec![0.0f64; (cam.width * cam.height) as usize];
        let camera_from_target = target_from_camera.inverse();
        for d in &self.discs {
            // Bounding box of the projected rim.
            let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
            for k in 0..128 {
                let a = k as f64 * std::f64::consts::TAU / 128.0;
                let p = d.centre + Vector2::new(a.cos(), a.sin()) * d.radius;
                if let Some(px) = cam.project(&(camera_from_target * Point3::new(p.x, p.y, 0.0))) {
                    lo = lo.inf(&px);
                    hi = hi.sup(&px);
                }
            }
            let x0 = (lo.x - 3.0).floor().max(0.0) as u32;
            let y0 = (lo.y - 3.0).floor().max(0.0) as u32;
            let x1 = ((hi.x + 4.0).ceil().max(0.0) as u32).min(cam.width);
            let y1 = ((hi.y + 4.0).ceil().max(0.0) as u32).min(cam.height);
            for v in y0..y1 {
                for u in x0..x1 {
                    let pc = Vector2::new(u as f64, v as f64);
                    let Some(q) = self.hit(target_from_camera, pc) else {
                        continue;
                    };
                    let Some(qc) = self.hit(target_from_camera, pc + Vector2::new(0.5, 0.5)) else {
                        continue;
                    };
                    let foot = 2.0 * (qc - q).norm();
                    let r = (q - d.centre).norm();
                    let near_rim = (r - d.radius).abs() < 2.0 * foot
                        || (d.hole_radius > 0.0 && (r - d.hole_radius).abs() < 2.0 * foot);
                    let c = if near_rim {
                        let mut n = 0usize;
                        for i in 0..SS {
                            for j in 0..SS {
                                let s = pc
                                    + Vector2::new(
                                        (j as f64 + 0.5) / SS as f64 - 0.5,
                                        (i as f64 + 0.5) / SS as f64 - 0.5,
                                    );
                                if let Some(h) = self.hit(target_from_camera, s) {
                                    let rr = (h - d.centre).norm();
                                    if rr <= d.radius && rr >= d.hole_radius {
                                        n += 1;
                                    }
                                }
                            }
                        }
                        n as f64 / (SS * SS) as f64
                    } else if r <= d.radius && r >= d.hole_radius {
                        1.0
                    } else {
                        0.0
                    };
                    cover[(v * cam.width + u) as usize] += c;
                }
            }
        }
        let noise = (self.noise > 0.0).then(|| Normal::new(0.0, self.noise).unwrap());
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        GrayImage::from_fn(cam.width, cam.height, |u, v| {
            let c = cover[(v * cam.width + u) as usize].min(1.0);
            let mut val = self.background + (self.foreground - self.background) * c;
            if let Some(n) = &noise {
                val += n.sample(&mut rng);
            }
            image::Luma([val.round().clamp(0.0, 255.0) as u8])
        })
    }

    /// The analytic projection of every disc's centre (through the distortion).
    pub fn true_centres(&self, target_from_camera: &Isometry3<f64>) -> Vec<Vector2<f64>> {
        let ct = target_from_camera.inverse();
        self.discs
            .iter()
            .map(|d| {
                self.camera
                    .project(&(ct * Point3::new(d.centre.x, d.centre.y, 0.0)))
                    .expect("in front")
            })
            .collect()
    }

    /// The exact image conic of disc `j`'s outer rim (pinhole cameras only):
    /// [`circle_image`], `C = H⁻ᵀ Q H⁻¹` with `H = K [r₁ r₂ t]`.
    pub fn true_conic(&self, target_from_camera: &Isometry3<f64>, j: usize) -> Conic {
        let d = self.discs[j];
        let c = circle_image(
            &self.camera.intrinsics.matrix(),
            &target_from_camera.inverse(),
            &Vector3::new(d.centre.x, d.centre.y, 0.0),
            d.radius,
        )
        .expect("plane not through the camera");
        Conic::from_matrix(c)
    }

    /// The target plane's normal in the camera frame.
    pub fn normal_in_camera(target_from_camera: &Isometry3<f64>) -> Vector3<f64> {
        target_from_camera.inverse().rotation * Vector3::z()
    }
}
