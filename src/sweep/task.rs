//! Seeded random tasks: the initial camera pose drawn about the goal (the convergence
//! basin's tasks). A draw is `goal_from_initial = (R, p − R p + t)`: the rotation `R`
//! by an angle in the rotation bin about an axis (the goal's optical axis, or a
//! direction uniform on the sphere) through the pivot `p`, the point of the goal's
//! optical axis at the target origin's depth, so that the target stays about the
//! image centre; then the translation `t`, its direction uniform on the sphere and its
//! magnitude uniform in the translation bin. Every number comes from
//! `stream_seed(task_seed, 2 + k)` (streams 0 and 1 are the run's noise).

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use super::file::AxisKind;
use crate::outcome::stream_seed;

/// One bin of a task dimension: `[lo, hi)` (the last bin `[lo, hi]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bin {
    pub lo: f64,
    pub hi: f64,
}

impl Bin {
    /// The column text, `lo..hi`.
    pub fn text(&self) -> String {
        format!("{}..{}", self.lo, self.hi)
    }

    /// The bins between consecutive `edges`.
    pub fn from_edges(edges: &[f64]) -> Vec<Bin> {
        edges
            .windows(2)
            .map(|w| Bin { lo: w[0], hi: w[1] })
            .collect()
    }
}

/// The number a bin column's text stands for on a plot's axis: a number, or the
/// middle of a `lo..hi` bin.
pub fn column_number(text: &str) -> Option<f64> {
    if let Ok(x) = text.parse::<f64>() {
        return Some(x);
    }
    let (lo, hi) = text.split_once("..")?;
    Some(0.5 * (lo.parse::<f64>().ok()? + hi.parse::<f64>().ok()?))
}

/// Uniform numbers in [0, 1) from one seed's streams.
struct Draws {
    seed: u64,
    next: u64,
}

impl Draws {
    fn uniform(&mut self) -> f64 {
        let u = stream_seed(self.seed, self.next);
        self.next += 1;
        (u >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    fn unit_vector(&mut self) -> Vector3<f64> {
        let z = 2.0 * self.uniform() - 1.0;
        let phi = std::f64::consts::TAU * self.uniform();
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vector3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

/// One drawn task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskDraw {
    /// The initial camera w.r.t. the goal camera.
    pub goal_from_initial: Isometry3<f64>,
    pub rotation_deg: f64,
    pub translation_m: f64,
}

/// Draw number `attempt` (0, 1, …) of the task of seed `seed`, with the target origin
/// at `target_in_goal` in the goal camera's frame.
pub fn draw(
    seed: u64,
    attempt: usize,
    axis: AxisKind,
    rotation: Bin,
    translation: Bin,
    target_in_goal: &Point3<f64>,
) -> TaskDraw {
    let mut d = Draws {
        seed: stream_seed(seed, 2 + attempt as u64),
        next: 0,
    };
    let angle = rotation.lo + (rotation.hi - rotation.lo) * d.uniform();
    let axis = match axis {
        AxisKind::Optical => Vector3::z(),
        AxisKind::Random => d.unit_vector(),
    };
    let magnitude = translation.lo + (translation.hi - translation.lo) * d.uniform();
    let t = d.unit_vector() * magnitude;
    let r = UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), angle.to_radians());
    let pivot = Vector3::new(0.0, 0.0, target_in_goal.z);
    let goal_from_initial = Isometry3::from_parts(Translation3::from(pivot - r * pivot + t), r);
    TaskDraw {
        goal_from_initial,
        rotation_deg: angle,
        translation_m: magnitude,
    }
}

/// The `[poses.initial]` table of a camera pose w.r.t. the target (`zyz` angles).
pub fn pose_table(target_from_camera: &Isometry3<f64>) -> toml::Value {
    let r = target_from_camera
        .rotation
        .to_rotation_matrix()
        .into_inner();
    let a = crate::geometry::EulerConvention::Zyz.from_matrix(&r);
    let p = target_from_camera.translation.vector;
    let floats =
        |v: [f64; 3]| toml::Value::Array(v.iter().map(|x| toml::Value::Float(*x)).collect());
    let mut t = toml::Table::new();
    t.insert("position_m".into(), floats([p.x, p.y, p.z]));
    t.insert("euler".into(), toml::Value::String("zyz".into()));
    t.insert("angles_deg".into(), floats(a.map(f64::to_degrees)));
    toml::Value::Table(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_stay_in_their_bins_and_turn_about_the_pivot() {
        let target = Point3::new(0.0, 0.0, 1.2);
        for attempt in 0..200 {
            let rot = Bin { lo: 30.0, hi: 60.0 };
            let tr = Bin { lo: 0.1, hi: 0.2 };
            let d = draw(7, attempt, AxisKind::Random, rot, tr, &target);
            assert!((30.0..60.0).contains(&d.rotation_deg));
            assert!((0.1..0.2).contains(&d.translation_m));
            let angle = d.goal_from_initial.rotation.angle().to_degrees();
            assert!(
                (angle - d.rotation_deg).abs() < 1e-9,
                "{angle} {}",
                d.rotation_deg
            );
            // Without the translation, the pivot is where the initial camera sees it.
            let no_t = draw(
                7,
                attempt,
                AxisKind::Random,
                rot,
                Bin { lo: 0.0, hi: 0.0 },
                &target,
            );
            let pivot_in_initial = no_t.goal_from_initial.inverse() * target;
            assert!((pivot_in_initial - target).norm() < 1e-12);
            // About the optical axis the camera does not move.
            let o = draw(
                7,
                attempt,
                AxisKind::Optical,
                rot,
                Bin { lo: 0.0, hi: 0.0 },
                &target,
            );
            assert!(o.goal_from_initial.translation.vector.norm() < 1e-12);
            let axis = o.goal_from_initial.rotation.axis().unwrap();
            assert!(axis.z.abs() > 1.0 - 1e-12);
        }
        // The same seed and attempt draw the same task; another attempt another.
        let b = Bin { lo: 0.0, hi: 180.0 };
        let a0 = draw(3, 0, AxisKind::Random, b, b, &target);
        assert_eq!(a0, draw(3, 0, AxisKind::Random, b, b, &target));
        assert_ne!(a0, draw(3, 1, AxisKind::Random, b, b, &target));
    }

    #[test]
    fn the_pose_table_is_the_pose() {
        let p = Isometry3::from_parts(
            Translation3::new(0.1, -0.2, -1.1),
            UnitQuaternion::from_euler_angles(0.3, -0.2, 2.5),
        );
        let spec: crate::scenario::PoseSpec = pose_table(&p).try_into().unwrap();
        let back = crate::scenario::pose_of(&spec);
        assert!((back.translation.vector - p.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&p.rotation) < 1e-9);
    }

    #[test]
    fn bin_columns_read_as_numbers() {
        assert_eq!(column_number("0.5"), Some(0.5));
        assert_eq!(column_number("30..60"), Some(45.0));
        assert_eq!(column_number("random"), None);
        assert_eq!(Bin { lo: 0.0, hi: 0.1 }.text(), "0..0.1");
    }
}
