//! Projected sensing of a coaxial target (thesis §6.1.2): sample each rim at evenly
//! spaced azimuths, keep the points that the object does not hide (see
//! [`super::target`]) and that fall inside the image, project them, add zero-mean
//! Gaussian pixel noise and fit an ellipse to each rim ([`fit_conic_direct`],
//! unweighted); the reference point is projected and perturbed likewise.

use nalgebra::{Isometry3, Matrix3, Vector2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::target::CoaxialTarget;
use crate::geometry::conic::fit_conic_direct;
use crate::geometry::Camera;

/// Fewest visible points accepted on a rim.
pub const MIN_RIM_POINTS: usize = 10;

/// One measurement: the ellipses `C₁`, `C₂` (pixels) and the reference point `p_r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoaxialMeasurement {
    pub conics: [Matrix3<f64>; 2],
    pub reference_px: Vector2<f64>,
}

/// Why a view could not be measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoaxialLost {
    #[error("rim {rim}: only {visible} of its sample points are visible and in the image (at least {MIN_RIM_POINTS} needed)")]
    Rim { rim: usize, visible: usize },
    #[error("the reference point is hidden by the object, behind the camera or outside the image")]
    Reference,
    #[error("rim {rim}: ellipse fit failed: {reason}")]
    Fit { rim: usize, reason: String },
    /// The rims or the reference point were not found in the rendered image.
    #[error("rendered view: {0}")]
    Image(String),
    /// The camera image could not be rendered.
    #[error("rendering the camera image failed: {0}")]
    Render(String),
}

/// A sensor of a coaxial target: the ellipses and `p_r` of the view from a pose.
pub trait CoaxialSensing {
    /// The measurement and the rim points its ellipses were fitted to (the off-line
    /// views keep them for the maximum-likelihood refinement of [`super::refine`]).
    fn measure_with_points(
        &mut self,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<(CoaxialMeasurement, RimPoints), CoaxialLost>;

    /// The image of the last measurement, when the sensor makes one (recorders show it).
    fn image(&self) -> Option<&image::GrayImage> {
        None
    }

    /// Time spent rendering and measuring so far, for sensors that keep it (the
    /// caller times the others).
    fn busy(&self) -> Option<crate::sensing::SensorBusy> {
        None
    }

    /// The measurement alone (the loop's frames).
    fn measure(
        &mut self,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<CoaxialMeasurement, CoaxialLost> {
        self.measure_with_points(target_from_camera).map(|(m, _)| m)
    }
}

/// The projected sensor of a coaxial target.
#[derive(Debug, Clone)]
pub struct CoaxialSensor {
    pub camera: Camera,
    pub target: CoaxialTarget,
    /// Sample points per rim (before occlusion).
    pub points_per_rim: usize,
    noise: Option<Normal<f64>>,
    rng: ChaCha8Rng,
    buffers: RimPoints,
    /// `(cos φ_j, sin φ_j)` of the `points_per_rim` sample azimuths (rebuilt when
    /// `points_per_rim` changes): the per-frame path evaluates no trigonometry.
    azimuths: Vec<(f64, f64)>,
}

/// The measured (noisy) pixel points of `C₁` and `C₂`.
pub type RimPoints = [Vec<Vector2<f64>>; 2];

impl CoaxialSensor {
    pub fn new(
        camera: Camera,
        target: CoaxialTarget,
        points_per_rim: usize,
        sigma_px: f64,
        seed: u64,
    ) -> Self {
        Self {
            camera,
            target,
            points_per_rim,
            noise: (sigma_px > 0.0).then(|| Normal::new(0.0, sigma_px).expect("finite sigma")),
            rng: ChaCha8Rng::seed_from_u64(seed),
            buffers: Default::default(),
            azimuths: Vec::new(),
        }
    }

    fn noisy(&mut self, mut p: Vector2<f64>) -> Vector2<f64> {
        if let Some(n) = &self.noise {
            p.x += n.sample(&mut self.rng);
            p.y += n.sample(&mut self.rng);
        }
        p
    }

    /// Measure into `rims` (reused buffers: the per-frame path does not allocate).
    fn measure_into(
        &mut self,
        target_from_camera: &Isometry3<f64>,
        rims: &mut RimPoints,
    ) -> Result<CoaxialMeasurement, CoaxialLost> {
        let cft = target_from_camera.inverse();
        let c = nalgebra::Point3::from(target_from_camera.translation.vector);
        let mut conics = [Matrix3::zeros(); 2];
        let n = self.points_per_rim;
        if self.azimuths.len() != n {
            self.azimuths = (0..n)
                .map(|j| {
                    let phi = std::f64::consts::TAU * j as f64 / n as f64;
                    (phi.cos(), phi.sin())
                })
                .collect();
        }
        for (rim, conic) in conics.iter_mut().enumerate() {
            let pts = &mut rims[rim];
            pts.clear();
            for &(cos, sin) in &self.azimuths {
                if !self.target.rim_point_visible_cs(rim, cos, sin, &c) {
                    continue;
                }
                let x = self.target.circles[rim].point_cs(cos, sin);
                if let Some(px) = self
                    .camera
                    .project(&(cft * x))
                    .filter(|px| self.camera.contains(*px))
                {
                    pts.push(px);
                }
            }
            if pts.len() < MIN_RIM_POINTS {
                return Err(CoaxialLost::Rim {
                    rim,
                    visible: pts.len(),
                });
            }
            if let Some(noise) = &self.noise {
                for p in pts.iter_mut() {
                    p.x += noise.sample(&mut self.rng);
                    p.y += noise.sample(&mut self.rng);
                }
            }
            *conic = fit_conic_direct(pts, None).map_err(|e| CoaxialLost::Fit {
                rim,
                reason: e.to_string(),
            })?;
        }
        let phi = self.target.reference_azimuth;
        if !self.target.rim_point_visible(0, phi, &c) {
            return Err(CoaxialLost::Reference);
        }
        let px = self
            .camera
            .project(&(cft * self.target.reference_point()))
            .filter(|px| self.camera.contains(*px))
            .ok_or(CoaxialLost::Reference)?;
        let reference_px = self.noisy(px);
        Ok(CoaxialMeasurement {
            conics,
            reference_px,
        })
    }
}

impl CoaxialSensing for CoaxialSensor {
    fn measure(
        &mut self,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<CoaxialMeasurement, CoaxialLost> {
        let mut rims = std::mem::take(&mut self.buffers);
        let out = self.measure_into(target_from_camera, &mut rims);
        self.buffers = rims;
        out
    }

    fn measure_with_points(
        &mut self,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<(CoaxialMeasurement, RimPoints), CoaxialLost> {
        let mut rims: RimPoints = Default::default();
        let m = self.measure_into(target_from_camera, &mut rims)?;
        Ok((m, rims))
    }
}
