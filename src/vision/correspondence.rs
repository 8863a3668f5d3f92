//! Correspondence between views (thesis §4.1.1, "feature matching", done by mouse in
//! the thesis): an automatic rule that labels the detected dots with the target's
//! point indices, identically in every view of the target's front face.
//!
//! **The rule.** One dot of the target, the *marker*, is a ring (a dot with a
//! concentric hole): having a hole is a topological property that no camera pose can
//! change. The other dots are plain. Then:
//!
//! 1. the convex hull of the dot centres is taken, in the image and in the target
//!    plane (x, y of T). A homography that keeps all the points in front of the camera
//!    maps the hull to the hull, and for a camera on the −z side of T (it looks along
//!    +z, ARCHITECTURE.md) it preserves orientation: `det H = det K · (r₃ · t) > 0` for the
//!    plane → image homography `H = K [r₁ r₂ t]`. So the cyclic order of the hull's
//!    vertices, started at the marker, labels them in every view;
//! 2. at most one point may lie inside the hull (the non-convex quadrangle of thesis
//!    §6.2.3.2): it is the one dot left.
//!
//! With four plain dots on a square no rule can work (the square's symmetries map the
//! target onto itself), and for any four points in general position there is no
//! projective invariant to tell them apart: a distinguishable dot is necessary.
//! [`PlanarLayout::new`] refuses layouts where the rule cannot decide (the marker
//! inside the hull, two or more interior points, nearly collinear hull vertices);
//! [`PlanarLayout::order`] refuses images where it cannot (no marker or several, a
//! wrong number of dots, a hull of the wrong size, a dot within
//! [`PlanarLayout::min_margin_px`] of a hull edge through two other dots).

use nalgebra::{Point3, Vector2};

use super::dots::Dot;

/// Why the dots could not be labelled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CorrespondenceError {
    #[error("target layout: {0}")]
    Layout(String),
    #[error("expected {expected} dots, found {found}")]
    Count { expected: usize, found: usize },
    #[error("expected exactly one marker dot (a ring), found {0}")]
    Markers(usize),
    #[error("the convex hull of the dots has {found} vertices, the target's has {expected}")]
    Hull { expected: usize, found: usize },
    #[error("dot at ({u:.1}, {v:.1}) px is {margin:.2} px from a hull edge: too close to decide whether it is a hull vertex")]
    Ambiguous { u: f64, v: f64, margin: f64 },
}

/// The target's layout as the labelling rule sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarLayout {
    /// Target points (x, y in T).
    points: Vec<Vector2<f64>>,
    /// Index of the marker.
    pub marker: usize,
    /// Hull vertices of the layout, counter-clockwise in (x, y), starting at the marker.
    hull: Vec<usize>,
    /// The point inside the hull, if any.
    interior: Option<usize>,
    /// Least distance (pixels) of a dot from a hull line through two others.
    pub min_margin_px: f64,
}

/// Indices of the convex hull of `p`, counter-clockwise (in the coordinates' own
/// orientation: positive cross products), collinear points excluded (monotone chain).
pub fn convex_hull(p: &[Vector2<f64>]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_by(|&a, &b| p[a].x.total_cmp(&p[b].x).then(p[a].y.total_cmp(&p[b].y)));
    if idx.len() < 3 {
        return idx;
    }
    let cross = |o: usize, a: usize, b: usize| {
        let (u, v) = (p[a] - p[o], p[b] - p[o]);
        u.x * v.y - u.y * v.x
    };
    let mut hull: Vec<usize> = Vec::with_capacity(2 * idx.len());
    for pass in 0..2 {
        let start = hull.len();
        let seq: Vec<usize> = if pass == 0 {
            idx.clone()
        } else {
            idx.iter().rev().copied().collect()
        };
        for &i in &seq {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], i) <= 0.0
            {
                hull.pop();
            }
            hull.push(i);
        }
        hull.pop();
    }
    hull
}

/// Distance from `p` to the line through `a` and `b`.
fn line_distance(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    let d = b - a;
    let q = p - a;
    (d.x * q.y - d.y * q.x).abs() / d.norm()
}

/// The smallest distance of any point from a line through two other points.
fn collinearity_margin(p: &[Vector2<f64>]) -> f64 {
    let mut m = f64::INFINITY;
    for i in 0..p.len() {
        for j in 0..p.len() {
            for k in j + 1..p.len() {
                if i != j && i != k {
                    m = m.min(line_distance(p[i], p[j], p[k]));
                }
            }
        }
    }
    m
}

fn rotate_to(hull: &mut [usize], first: usize) -> bool {
    match hull.iter().position(|&i| i == first) {
        Some(k) => {
            hull.rotate_left(k);
            true
        }
        None => false,
    }
}

impl PlanarLayout {
    /// The layout of planar target points (z = 0 in T) with the marker at `marker`.
    pub fn new(points: &[Point3<f64>], marker: usize) -> Result<Self, CorrespondenceError> {
        let err = |s: String| Err(CorrespondenceError::Layout(s));
        if points.len() < 3 {
            return err(format!("needs at least 3 points, got {}", points.len()));
        }
        if marker >= points.len() {
            return err(format!(
                "marker {marker} is not one of the {} points",
                points.len()
            ));
        }
        let p: Vec<_> = points.iter().map(|q| q.xy().coords).collect();
        let size = p
            .iter()
            .flat_map(|a| p.iter().map(move |b| (a - b).norm()))
            .fold(0.0, f64::max);
        if collinearity_margin(&p) < 1e-3 * size {
            return err("three points are (nearly) collinear: the hull is ambiguous".into());
        }
        let mut hull = convex_hull(&p);
        let inside: Vec<usize> = (0..p.len()).filter(|i| !hull.contains(i)).collect();
        if inside.len() > 1 {
            return err(format!(
                "{} points lie inside the convex hull (points {inside:?}); the rule can place at most one",
                inside.len()
            ));
        }
        if !rotate_to(&mut hull, marker) {
            return err(format!(
                "the marker (point {marker}) lies inside the convex hull; choose a hull vertex"
            ));
        }
        Ok(Self {
            points: p,
            marker,
            hull,
            interior: inside.first().copied(),
            min_margin_px: 1.5,
        })
    }

    /// The target points' coordinates in their plane (x, y of T).
    pub fn points(&self) -> &[Vector2<f64>] {
        &self.points
    }

    /// Number of target points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// `order[j]` = index in `dots` of target point `j`.
    pub fn order(&self, dots: &[Dot]) -> Result<Vec<usize>, CorrespondenceError> {
        if dots.len() != self.points.len() {
            return Err(CorrespondenceError::Count {
                expected: self.points.len(),
                found: dots.len(),
            });
        }
        let markers: Vec<usize> = (0..dots.len()).filter(|&i| dots[i].marker).collect();
        if markers.len() != 1 {
            return Err(CorrespondenceError::Markers(markers.len()));
        }
        let c: Vec<_> = dots.iter().map(|d| d.centre).collect();
        // Every dot must be clearly on or off the hull.
        for i in 0..c.len() {
            for j in 0..c.len() {
                for k in j + 1..c.len() {
                    if i != j && i != k {
                        let m = line_distance(c[i], c[j], c[k]);
                        if m < self.min_margin_px {
                            return Err(CorrespondenceError::Ambiguous {
                                u: c[i].x,
                                v: c[i].y,
                                margin: m,
                            });
                        }
                    }
                }
            }
        }
        let mut hull = convex_hull(&c);
        if hull.len() != self.hull.len() || !rotate_to(&mut hull, markers[0]) {
            return Err(CorrespondenceError::Hull {
                expected: self.hull.len(),
                found: hull.len(),
            });
        }
        let mut order = vec![usize::MAX; self.points.len()];
        for (&model, &dot) in self.hull.iter().zip(&hull) {
            order[model] = dot;
        }
        if let Some(j) = self.interior {
            order[j] = (0..dots.len())
                .find(|i| !hull.contains(i))
                .expect("one dot left");
        }
        Ok(order)
    }
}
