//! The loop's reference `t ↦ (x_d(t), ẋ_d(t))`: the planned image trajectories (4.43)
//! of a front-end's plan, or the goal features without planning (`x_d = x_f`,
//! `ẋ_d = 0`).

use nalgebra::{Isometry3, Vector2};

use crate::geometry::Camera;
use crate::observe::PlannedPaths;
use crate::planning::{HomographyPath, ImagePlan, QuinticTimeLaw};

/// A plan of any path of the features' plane, as the reference uses it.
trait Plan: std::fmt::Debug + Send + Sync {
    fn features(&self, t: f64) -> Vec<Vector2<f64>>;
    fn feature_velocities(&self, t: f64) -> Vec<Vector2<f64>>;
    fn time_law(&self) -> &QuinticTimeLaw;
    fn scaled_pose(&self, s: f64) -> Isometry3<f64>;
    fn depth_ratios(&self, t: f64) -> Vec<f64>;
    fn point_count(&self) -> usize;
}

impl<P: HomographyPath + std::fmt::Debug + Send + Sync> Plan for ImagePlan<P> {
    fn features(&self, t: f64) -> Vec<Vector2<f64>> {
        ImagePlan::features(self, t)
    }
    fn feature_velocities(&self, t: f64) -> Vec<Vector2<f64>> {
        ImagePlan::feature_velocities(self, t)
    }
    fn time_law(&self) -> &QuinticTimeLaw {
        &self.time_law
    }
    fn scaled_pose(&self, s: f64) -> Isometry3<f64> {
        self.path.scaled_pose(s)
    }
    fn depth_ratios(&self, t: f64) -> Vec<f64> {
        ImagePlan::depth_ratios(self, t)
    }
    fn point_count(&self) -> usize {
        ImagePlan::point_count(self)
    }
}

/// Where the planned camera path is drawn: the true initial camera pose and the true
/// `d_i` that scale the plan's path (thesis Figs. 6.2, 6.73; for display only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathScale {
    pub target_from_initial: Isometry3<f64>,
    pub d_i: f64,
}

/// The reference of the loop.
#[derive(Debug)]
pub struct Reference {
    plan: Option<Box<dyn Plan>>,
    /// `δ_i`, `δ_f`: the sensor's own initial and goal features minus the plan's ends;
    /// the reference is then `x_d(t) = x_plan(t) + (1 − s) δ_i + s δ_f` (a front-end
    /// whose features are built from the image with an estimated model, so that the
    /// loop converges where its sensor sees the goal).
    offsets: Option<[Vec<Vector2<f64>>; 2]>,
    /// `x_f`: the goal features.
    goal: Vec<Vector2<f64>>,
    /// The controller's camera model: the planned pixels `p_d` of `x_d`.
    camera: Camera,
    scale: PathScale,
}

impl Reference {
    /// No planning: `x_d = x_f`, `ẋ_d = 0`.
    pub fn goal(goal: Vec<Vector2<f64>>, camera: Camera, scale: PathScale) -> Self {
        Self {
            plan: None,
            offsets: None,
            goal,
            camera,
            scale,
        }
    }

    /// The planned trajectories of `plan` (4.43).
    pub fn planned<P: HomographyPath + std::fmt::Debug + Send + Sync + 'static>(
        plan: ImagePlan<P>,
        goal: Vec<Vector2<f64>>,
        camera: Camera,
        scale: PathScale,
    ) -> Self {
        Self {
            plan: Some(Box::new(plan)),
            offsets: None,
            goal,
            camera,
            scale,
        }
    }

    /// The plan shifted by `δ_i` at the start and `δ_f` at the end (see the field).
    pub fn with_offsets(mut self, offsets: [Vec<Vector2<f64>>; 2]) -> Self {
        self.offsets = Some(offsets);
        self
    }

    /// Whether there is a plan.
    pub fn is_planned(&self) -> bool {
        self.plan.is_some()
    }

    /// The planned duration `t_f` (0 without a plan).
    pub fn duration(&self) -> f64 {
        self.plan
            .as_ref()
            .map(|p| p.time_law().duration())
            .unwrap_or(0.0)
    }

    /// `x_f`.
    pub fn goal_features(&self) -> &[Vector2<f64>] {
        &self.goal
    }

    /// The controller's camera model.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// `x_d(t)` alone.
    pub fn features(&self, t: f64) -> Vec<Vector2<f64>> {
        match &self.plan {
            Some(p) => {
                let mut x = p.features(t);
                if let Some([di, df]) = &self.offsets {
                    let s = p.time_law().s(t);
                    for j in 0..x.len() {
                        x[j] += di[j] * (1.0 - s) + df[j] * s;
                    }
                }
                x
            }
            None => self.goal.clone(),
        }
    }

    /// `(x_d(t), ẋ_d(t), s(t))`; `s = 1` without a plan.
    pub fn at(&self, t: f64) -> (Vec<Vector2<f64>>, Vec<Vector2<f64>>, f64) {
        match &self.plan {
            Some(p) => {
                let law = p.time_law();
                let s = law.s(t);
                let mut x = p.features(t);
                let mut v = p.feature_velocities(t);
                if let Some([di, df]) = &self.offsets {
                    let s_dot = law.s_dot(t);
                    for j in 0..x.len() {
                        x[j] += di[j] * (1.0 - s) + df[j] * s;
                        v[j] += (df[j] - di[j]) * s_dot;
                    }
                }
                (x, v, s)
            }
            None => (
                self.goal.clone(),
                vec![Vector2::zeros(); self.goal.len()],
                1.0,
            ),
        }
    }

    /// `s(t)` (1 without a plan).
    pub fn progress(&self, t: f64) -> f64 {
        self.plan.as_ref().map(|p| p.time_law().s(t)).unwrap_or(1.0)
    }

    /// The planned depths over the initial ones, `Z_d / Z_i` (all 1 without a plan).
    pub fn depth_ratios(&self, t: f64) -> Vec<f64> {
        match &self.plan {
            Some(p) => p.depth_ratios(t),
            None => vec![1.0; self.goal.len()],
        }
    }

    /// The planned camera pose at `s` as `initial_from_planned`, in units of `d_i`
    /// (the identity without a plan).
    pub fn scaled_pose(&self, s: f64) -> Isometry3<f64> {
        match &self.plan {
            Some(p) => p.scaled_pose(s),
            None => Isometry3::identity(),
        }
    }

    /// The planned pixels `p_d` of normalized features.
    pub fn pixels(&self, x_d: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
        x_d.iter()
            .map(|m| self.camera.normalized_to_pixel(*m))
            .collect()
    }

    /// The recorders' view of the plan, when there is one.
    pub fn planned_paths(&self) -> Option<&dyn PlannedPaths> {
        self.plan.as_ref().map(|_| self as &dyn PlannedPaths)
    }
}

impl PlannedPaths for Reference {
    fn duration(&self) -> f64 {
        Reference::duration(self)
    }
    fn point_count(&self) -> usize {
        self.plan
            .as_ref()
            .map(|p| p.point_count())
            .unwrap_or(self.goal.len())
    }
    fn pixels(&self, t: f64) -> Vec<Vector2<f64>> {
        Reference::pixels(self, &self.features(t))
    }
    fn target_from_planned_camera(&self, s: f64) -> Isometry3<f64> {
        let mut q = self.scaled_pose(s);
        q.translation.vector *= self.scale.d_i;
        self.scale.target_from_initial * q
    }
}
