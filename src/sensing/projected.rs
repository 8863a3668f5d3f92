//! `sensing = projected`: the ideal sensor of thesis §6.1 — exact pinhole projection of
//! the target points (through the lens distortion when the camera has one), plus
//! optional zero-mean Gaussian pixel noise from a seeded generator.

use nalgebra::{Isometry3, Point3, Vector2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::{FeatureLost, LossReason, Occluder, SensingError, Sensor, SensorBusy};
use crate::geometry::Camera;
use crate::geometry::Solid;

/// Projects target points (target frame) into the camera.
#[derive(Debug, Clone)]
pub struct ProjectedSensor {
    camera: Camera,
    points: Vec<Point3<f64>>,
    noise: Option<Normal<f64>>,
    rng: ChaCha8Rng,
    busy: SensorBusy,
    /// An occluder crossing the view, and the simulation time (none off-line).
    occluder: Option<(Occluder, Option<f64>)>,
    /// The solid carrying the points, which hides those it covers.
    solid: Option<Solid>,
}

impl ProjectedSensor {
    /// `sigma_px` is the standard deviation of the noise added to each pixel coordinate
    /// (0 for none); `seed` makes the noise reproducible.
    pub fn new(camera: Camera, points: Vec<Point3<f64>>, sigma_px: f64, seed: u64) -> Self {
        let noise = (sigma_px > 0.0).then(|| Normal::new(0.0, sigma_px).expect("sigma is finite"));
        Self {
            camera,
            points,
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed),
            busy: SensorBusy::default(),
            occluder: None,
            solid: None,
        }
    }

    /// With the solid that carries the points: a point it hides is lost as occluded,
    /// in every view.
    pub fn with_solid(mut self, solid: Option<Solid>) -> Self {
        self.solid = solid;
        self
    }

    /// With an occluder crossing the view during the run (not in the off-line views).
    pub fn with_occluder(mut self, occluder: Option<Occluder>) -> Self {
        self.occluder = occluder.map(|o| (o, None));
        self
    }

    /// The noise-free pixel of every point, or the first point that cannot be seen.
    pub fn project_exact(
        &self,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<Vec<Vector2<f64>>, FeatureLost> {
        let camera_from_target = target_from_camera.inverse();
        let eye = Point3::from(target_from_camera.translation.vector);
        self.points
            .iter()
            .enumerate()
            .map(|(j, p)| {
                let pc = camera_from_target * p;
                let px = self.camera.project(&pc).ok_or(FeatureLost {
                    feature: j,
                    reason: LossReason::BehindCamera,
                })?;
                if !self.camera.contains(px) {
                    return Err(FeatureLost {
                        feature: j,
                        reason: LossReason::OutOfView,
                    });
                }
                if self.solid.as_ref().is_some_and(|s| s.hides(&eye, p)) {
                    return Err(FeatureLost {
                        feature: j,
                        reason: LossReason::Occluded,
                    });
                }
                Ok(px)
            })
            .collect()
    }
}

impl Sensor for ProjectedSensor {
    fn measure(
        &mut self,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<Vec<Vector2<f64>>, SensingError> {
        let start = std::time::Instant::now();
        if let Some((o, Some(t))) = &self.occluder {
            let eye = nalgebra::Point3::from(target_from_camera.translation.vector);
            if let Some(j) = self.points.iter().position(|p| o.hides(&eye, p, *t)) {
                self.busy.frames += 1;
                return Err(FeatureLost {
                    feature: j,
                    reason: LossReason::Occluded,
                }
                .into());
            }
        }
        let px = self.project_exact(target_from_camera).map(|mut px| {
            if let Some(noise) = &self.noise {
                for p in &mut px {
                    p.x += noise.sample(&mut self.rng);
                    p.y += noise.sample(&mut self.rng);
                }
            }
            px
        });
        self.busy.frames += 1;
        self.busy.measure_s += start.elapsed().as_secs_f64();
        Ok(px?)
    }

    fn busy(&self) -> SensorBusy {
        self.busy
    }

    fn set_time(&mut self, t_s: f64) {
        if let Some((_, t)) = &mut self.occluder {
            *t = Some(t_s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Intrinsics;
    use nalgebra::Translation3;

    fn cam() -> Camera {
        Camera::vga(Intrinsics::THESIS_6_1)
    }

    #[test]
    fn projects_and_reports_loss() {
        let pts = vec![Point3::new(0.0, 0.0, 0.0), Point3::new(5.0, 0.0, 0.0)];
        let s = ProjectedSensor::new(cam(), pts, 0.0, 1);
        let pose = Isometry3::from_parts(Translation3::new(0.0, 0.0, -1.0), Default::default());
        let err = s.project_exact(&pose).unwrap_err();
        assert_eq!(
            err,
            FeatureLost {
                feature: 1,
                reason: LossReason::OutOfView
            }
        );
        let behind = Isometry3::from_parts(Translation3::new(0.0, 0.0, 1.0), Default::default());
        assert_eq!(
            s.project_exact(&behind).unwrap_err().reason,
            LossReason::BehindCamera
        );
    }

    #[test]
    fn noise_is_seeded() {
        let pts = vec![Point3::new(0.0, 0.0, 0.0)];
        let pose = Isometry3::from_parts(Translation3::new(0.0, 0.0, -1.0), Default::default());
        let mut a = ProjectedSensor::new(cam(), pts.clone(), 0.5, 7);
        let mut b = ProjectedSensor::new(cam(), pts, 0.5, 7);
        let (pa, pb) = (a.measure(&pose).unwrap(), b.measure(&pose).unwrap());
        assert_eq!(pa, pb);
        assert!((pa[0] - Vector2::new(323.0, 237.0)).norm() > 0.0);
    }
}
