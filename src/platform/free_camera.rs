//! The ideal free-flying camera of thesis §6.1: the commanded twist is held for one
//! control period and integrated exactly on SE(3).

use nalgebra::Isometry3;

use super::{Platform, PlatformFault};
use crate::geometry::{twist_exp, Twist};

/// A camera that moves exactly as commanded.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeCamera {
    target_from_camera: Isometry3<f64>,
}

impl FreeCamera {
    pub fn new(target_from_camera: Isometry3<f64>) -> Self {
        Self { target_from_camera }
    }
}

impl Platform for FreeCamera {
    fn target_from_camera(&self) -> Isometry3<f64> {
        self.target_from_camera
    }

    /// `target_from_camera ← target_from_camera · exp(dt ŵ)` (body twist).
    fn apply_twist(&mut self, w: &Twist, dt: f64) -> Result<Isometry3<f64>, PlatformFault> {
        let step = twist_exp(w, dt);
        self.target_from_camera *= step;
        Ok(step)
    }

    fn stop(&mut self) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn moves_along_its_own_axes() {
        let mut c = FreeCamera::new(Isometry3::rotation(Vector3::new(
            0.0,
            std::f64::consts::FRAC_PI_2,
            0.0,
        )));
        // camera z (optical axis) is target x after a +90° turn about y
        c.apply_twist(&Twist::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0), 0.5)
            .unwrap();
        assert!(
            (c.target_from_camera().translation.vector - Vector3::new(0.5, 0.0, 0.0)).norm()
                < 1e-12
        );
    }
}
