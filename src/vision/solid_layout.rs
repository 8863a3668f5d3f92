//! Labelling the dots of a non-planar target (points on a 3D object, thesis §3.3.1.1)
//! by its known layout: the planar rule of [`super::correspondence`] has no analogue for
//! points in space (no order of a point set in space survives projection), but a pose
//! of the layout does.
//!
//! **The rule.** The marker dot (by its colour, [`super::colour`]) is the marker point.
//! For pairs of the dots nearest the marker and every ordered pair of the other model
//! points, the perspective-three-point poses ([`crate::geometry::p3p`]) of the triple
//! are hypotheses; each one projects the whole layout, with the points the target's
//! own solid hides ([`crate::geometry::Solid`]) and those outside the image set aside,
//! and each visible point takes the nearest dot within 0.4 of its distance to the next
//! predicted point (mutually exclusive). The hypothesis matching the most points (then
//! the smallest residual) wins, and is refined by the camera matrix fitted by DLT to its
//! matches (11 parameters: it absorbs an error of the intrinsics), re-matching until
//! the matches stop changing.
//!
//! The result names what it cannot label: a point hidden by the solid is reported as
//! hidden (not mis-matched to another dot), a visible point without a dot as missing;
//! and when two different labellings explain the dots about equally well (a symmetric
//! layout), neither is taken.

use nalgebra::{DMatrix, Isometry3, Matrix3, Matrix3x4, Point3, Unit, Vector2, Vector3, Vector4};

use super::dots::Dot;
use crate::geometry::p3p::p3p;
use crate::geometry::{Camera, Solid};

/// Why the dots could not be labelled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LabellingError {
    #[error("expected exactly one marker dot (by its colour), found {0}")]
    Markers(usize),
    #[error("no pose of the target's layout explains the dots: {matched} of {expected} points matched at best")]
    NoPose { matched: usize, expected: usize },
    #[error("points {points:?} are hidden by the target's own solid in this view")]
    Hidden { points: Vec<usize> },
    #[error("points {points:?} are outside the image in this view")]
    OutOfView { points: Vec<usize> },
    #[error("points {points:?} are in view but no dot was found at their predicted pixels")]
    Missing { points: Vec<usize> },
    #[error("two labellings explain the dots alike (residuals {best_px:.2} and {other_px:.2} px rms): the layout is too symmetric about its marker in this view")]
    Ambiguous { best_px: f64, other_px: f64 },
}

/// The known 3D layout of a target and what the labelling needs to project it.
#[derive(Debug, Clone, PartialEq)]
pub struct SolidLayout {
    points: Vec<Point3<f64>>,
    marker: usize,
    /// The camera model the vision believes (its intrinsics and distortion).
    camera: Camera,
    solid: Option<Solid>,
    /// How many dots nearest the marker pair up into the P3P triples.
    pub nearest: usize,
}

/// How a projection places one model point.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Placement {
    /// In view at this undistorted pixel.
    Visible(Vector2<f64>),
    Hidden,
    OutOfView,
}

/// One labelling hypothesis: the dot of each model point, and what is not matched.
#[derive(Debug, Clone, PartialEq)]
struct Hypothesis {
    assignment: Vec<Option<usize>>,
    hidden: Vec<usize>,
    out_of_view: Vec<usize>,
    missing: Vec<usize>,
    matched: usize,
    sum_sq: f64,
}

impl Hypothesis {
    fn rms(&self) -> f64 {
        if self.matched == 0 {
            f64::INFINITY
        } else {
            (self.sum_sq / self.matched as f64).sqrt()
        }
    }

    fn better_than(&self, other: &Hypothesis) -> bool {
        self.matched > other.matched
            || (self.matched == other.matched && self.sum_sq < other.sum_sq)
    }
}

/// Ratio of a predicted point's distance to its nearest predicted neighbour within
/// which a dot matches it.
const MATCH_FRACTION: f64 = 0.4;

impl SolidLayout {
    /// The layout of `points` (target frame) with its `marker`, seen through `camera`,
    /// its points hidden by `solid` where it does.
    pub fn new(
        points: Vec<Point3<f64>>,
        marker: usize,
        camera: Camera,
        solid: Option<Solid>,
    ) -> Self {
        Self {
            points,
            marker,
            camera,
            solid,
            nearest: 6,
        }
    }

    /// The index of the marker point.
    pub fn marker(&self) -> usize {
        self.marker
    }

    /// The target's points.
    pub fn points(&self) -> &[Point3<f64>] {
        &self.points
    }

    /// The dot of every target point (indices into `dots`, in the target's order).
    pub fn order(&self, dots: &[Dot]) -> Result<Vec<usize>, LabellingError> {
        let markers: Vec<usize> = (0..dots.len()).filter(|&i| dots[i].marker).collect();
        if markers.len() != 1 {
            return Err(LabellingError::Markers(markers.len()));
        }
        let mk = markers[0];
        let k = &self.camera.intrinsics;
        let normalized: Vec<Option<Vector2<f64>>> = dots
            .iter()
            .map(|d| self.camera.pixel_to_normalized(d.centre).ok())
            .collect();
        let pixels: Vec<Option<Vector2<f64>>> = normalized
            .iter()
            .map(|m| m.map(|m| k.normalized_to_pixel(m)))
            .collect();
        let bearing =
            |i: usize| normalized[i].map(|m| Unit::new_normalize(Vector3::new(m.x, m.y, 1.0)));
        let Some(b_marker) = bearing(mk) else {
            return Err(LabellingError::NoPose {
                matched: 0,
                expected: self.points.len(),
            });
        };
        let mut near: Vec<usize> = (0..dots.len())
            .filter(|&i| i != mk && normalized[i].is_some())
            .collect();
        near.sort_by(|&a, &b| {
            let da = (dots[a].centre - dots[mk].centre).norm_squared();
            let db = (dots[b].centre - dots[mk].centre).norm_squared();
            da.total_cmp(&db)
        });
        near.truncate(self.nearest.max(2));
        let others: Vec<usize> = (0..self.points.len())
            .filter(|&i| i != self.marker)
            .collect();
        let mut best: Option<Hypothesis> = None;
        let mut runner_up: Option<Hypothesis> = None;
        let mut consider = |h: Hypothesis| match &best {
            Some(b) if h.assignment == b.assignment => {
                if h.better_than(b) {
                    best = Some(h);
                }
            }
            Some(b) if h.better_than(b) => {
                runner_up = best.replace(h);
            }
            Some(_) => {
                if runner_up.as_ref().is_none_or(|r| h.better_than(r)) {
                    runner_up = Some(h);
                }
            }
            None => best = Some(h),
        };
        for (ia, &a) in near.iter().enumerate() {
            for &b in &near[ia + 1..] {
                let (Some(ba), Some(bb)) = (bearing(a), bearing(b)) else {
                    continue;
                };
                for &i in &others {
                    for &j in &others {
                        if i == j {
                            continue;
                        }
                        let model = [self.points[self.marker], self.points[i], self.points[j]];
                        for camera_from_target in p3p(&model, &[b_marker, ba, bb]) {
                            let place = self.placements_from_pose(&camera_from_target);
                            let h = self.match_dots(&place, &pixels, mk);
                            if h.matched >= 3 {
                                consider(h);
                            }
                        }
                    }
                }
            }
        }
        let Some(best) = best else {
            return Err(LabellingError::NoPose {
                matched: 0,
                expected: self.points.len(),
            });
        };
        let best = self.refine(best, &pixels, mk);
        let n = self.points.len();
        if best.matched == n {
            if let Some(other) = runner_up.map(|r| self.refine(r, &pixels, mk)) {
                if other.assignment != best.assignment
                    && other.matched == n
                    && other.rms() < 3.0 * best.rms() + 0.2
                {
                    return Err(LabellingError::Ambiguous {
                        best_px: best.rms(),
                        other_px: other.rms(),
                    });
                }
            }
            return Ok(best
                .assignment
                .iter()
                .map(|a| a.expect("all matched"))
                .collect());
        }
        if best.matched + best.hidden.len() + best.out_of_view.len() == n && best.matched >= 6 {
            if !best.hidden.is_empty() {
                return Err(LabellingError::Hidden {
                    points: best.hidden,
                });
            }
            return Err(LabellingError::OutOfView {
                points: best.out_of_view,
            });
        }
        if best.matched >= 6 {
            return Err(LabellingError::Missing {
                points: best.missing,
            });
        }
        Err(LabellingError::NoPose {
            matched: best.matched,
            expected: n,
        })
    }

    /// Where the pose `camera_from_target` puts every model point.
    fn placements_from_pose(&self, camera_from_target: &Isometry3<f64>) -> Vec<Placement> {
        let eye = Point3::from(camera_from_target.inverse().translation.vector);
        self.points
            .iter()
            .map(|p| {
                let c = camera_from_target * p;
                if c.z <= 0.0 {
                    return Placement::OutOfView;
                }
                let m = Vector2::new(c.x / c.z, c.y / c.z);
                self.place(m, &eye, p)
            })
            .collect()
    }

    /// Where the camera matrix `p` (target frame → undistorted pixels) puts every model
    /// point.
    fn placements_from_matrix(&self, p: &Matrix3x4<f64>) -> Vec<Placement> {
        let m3: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
        let det = m3.determinant();
        let Some(inv) = m3.try_inverse() else {
            return vec![Placement::OutOfView; self.points.len()];
        };
        let eye = Point3::from(-(inv * p.column(3)));
        let k_inv = self.camera.intrinsics.inverse();
        self.points
            .iter()
            .map(|x| {
                let h = p * Vector4::new(x.x, x.y, x.z, 1.0);
                if h.z * det.signum() <= 0.0 {
                    return Placement::OutOfView;
                }
                let px = Vector3::new(h.x / h.z, h.y / h.z, 1.0);
                let m = k_inv * px;
                self.place(Vector2::new(m.x / m.z, m.y / m.z), &eye, x)
            })
            .collect()
    }

    /// A point at the undistorted normalized `m`, seen from `eye` (target frame).
    fn place(&self, m: Vector2<f64>, eye: &Point3<f64>, point: &Point3<f64>) -> Placement {
        if !self.camera.contains(self.camera.normalized_to_pixel(m)) {
            return Placement::OutOfView;
        }
        if self.solid.as_ref().is_some_and(|s| s.hides(eye, point)) {
            return Placement::Hidden;
        }
        Placement::Visible(self.camera.intrinsics.normalized_to_pixel(m))
    }

    /// Match the visible points to the nearest dots (`pixels`: undistorted), the marker
    /// to the marker dot `mk` only.
    fn match_dots(
        &self,
        place: &[Placement],
        pixels: &[Option<Vector2<f64>>],
        mk: usize,
    ) -> Hypothesis {
        let n = self.points.len();
        let visible: Vec<(usize, Vector2<f64>)> = place
            .iter()
            .enumerate()
            .filter_map(|(i, p)| match p {
                Placement::Visible(q) => Some((i, *q)),
                _ => None,
            })
            .collect();
        let mut claim: Vec<Option<(usize, f64)>> = vec![None; n];
        for &(i, q) in &visible {
            let spacing = visible
                .iter()
                .filter(|(j, _)| *j != i)
                .map(|(_, r)| (r - q).norm())
                .fold(f64::INFINITY, f64::min);
            let tol = (MATCH_FRACTION * spacing).max(1.0);
            let candidate = if i == self.marker {
                pixels[mk].map(|p| (mk, (p - q).norm()))
            } else {
                pixels
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != mk)
                    .filter_map(|(j, p)| p.map(|p| (j, (p - q).norm())))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
            };
            claim[i] = candidate.filter(|(_, d)| *d < tol);
        }
        // A dot claimed by two points goes to the nearer one.
        let mut assignment = vec![None; n];
        for i in 0..n {
            if let Some((dot, d)) = claim[i] {
                let beaten = (0..n).any(|j| {
                    j != i
                        && claim[j]
                            .is_some_and(|(o, dj)| o == dot && (dj < d || (dj == d && j < i)))
                });
                if !beaten {
                    assignment[i] = Some((dot, d));
                }
            }
        }
        let mut h = Hypothesis {
            assignment: assignment.iter().map(|a| a.map(|(d, _)| d)).collect(),
            hidden: Vec::new(),
            out_of_view: Vec::new(),
            missing: Vec::new(),
            matched: 0,
            sum_sq: 0.0,
        };
        for (i, p) in place.iter().enumerate() {
            match (p, assignment[i]) {
                (_, Some((_, d))) => {
                    h.matched += 1;
                    h.sum_sq += d * d;
                }
                (Placement::Hidden, None) => h.hidden.push(i),
                (Placement::OutOfView, None) => h.out_of_view.push(i),
                (Placement::Visible(_), None) => h.missing.push(i),
            }
        }
        h
    }

    /// Refit the camera matrix to the matches of `h` and match again, until the matches
    /// stop changing (at most a few rounds); a refit that matches fewer points is not
    /// taken.
    fn refine(&self, mut h: Hypothesis, pixels: &[Option<Vector2<f64>>], mk: usize) -> Hypothesis {
        for _ in 0..4 {
            if h.matched < 6 {
                break;
            }
            let pairs: Vec<(Point3<f64>, Vector2<f64>)> = h
                .assignment
                .iter()
                .enumerate()
                .filter_map(|(i, a)| a.and_then(|d| pixels[d].map(|p| (self.points[i], p))))
                .collect();
            let Some(p) = camera_matrix_dlt(&pairs) else {
                break;
            };
            let next = self.match_dots(&self.placements_from_matrix(&p), pixels, mk);
            if next.matched < h.matched {
                break;
            }
            let same = next.assignment == h.assignment;
            h = next;
            if same {
                break;
            }
        }
        h
    }
}

/// The camera matrix `P` (3×4, up to scale) with `u ~ P X` for the pairs `(X, u)`, by
/// the normalized DLT (Hartley & Zisserman, Multiple View Geometry, §7.1); `None` for
/// fewer than six pairs or a degenerate (e.g. coplanar) configuration.
pub fn camera_matrix_dlt(pairs: &[(Point3<f64>, Vector2<f64>)]) -> Option<Matrix3x4<f64>> {
    let n = pairs.len();
    if n < 6 {
        return None;
    }
    let cx = pairs
        .iter()
        .fold(Vector3::zeros(), |s, (x, _)| s + x.coords)
        / n as f64;
    let cu = pairs.iter().fold(Vector2::zeros(), |s, (_, u)| s + u) / n as f64;
    let sx = pairs
        .iter()
        .map(|(x, _)| (x.coords - cx).norm())
        .sum::<f64>()
        / n as f64;
    let su = pairs.iter().map(|(_, u)| (u - cu).norm()).sum::<f64>() / n as f64;
    if sx <= 0.0 || su <= 0.0 {
        return None;
    }
    let (kx, ku) = (3f64.sqrt() / sx, 2f64.sqrt() / su);
    let mut a = DMatrix::zeros(2 * n, 12);
    for (r, (x, u)) in pairs.iter().enumerate() {
        let xn = (x.coords - cx) * kx;
        let un = (u - cu) * ku;
        let xh = [xn.x, xn.y, xn.z, 1.0];
        for c in 0..4 {
            a[(2 * r, 4 + c)] = -xh[c];
            a[(2 * r, 8 + c)] = un.y * xh[c];
            a[(2 * r + 1, c)] = xh[c];
            a[(2 * r + 1, 8 + c)] = -un.x * xh[c];
        }
    }
    let svd = a.svd(false, true);
    let v_t = svd.v_t?;
    let s = &svd.singular_values;
    let (imin, _) = s.argmin();
    // A second vanishing singular value: the fit is not unique (coplanar points).
    let mut sorted: Vec<f64> = s.iter().copied().collect();
    sorted.sort_by(f64::total_cmp);
    if sorted.len() < 2 || sorted[1] <= 1e-9 * sorted[sorted.len() - 1] {
        return None;
    }
    let row = v_t.row(imin);
    let pn = Matrix3x4::from_row_slice(&row.iter().copied().collect::<Vec<_>>());
    let t_u = Matrix3::new(ku, 0.0, -ku * cu.x, 0.0, ku, -ku * cu.y, 0.0, 0.0, 1.0);
    let mut t_x = nalgebra::Matrix4::identity() * kx;
    t_x[(3, 3)] = 1.0;
    for i in 0..3 {
        t_x[(i, 3)] = -kx * cx[i];
    }
    let p = t_u.try_inverse()? * pn * t_x;
    Some(p)
}

#[cfg(test)]
mod tests;
