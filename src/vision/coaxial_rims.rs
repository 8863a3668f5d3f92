//! The two circles and the reference point of a rendered coaxial target (thesis §5.1.1,
//! drawn by [`crate::scenario::coaxial_lathe`]): the upper circle is the edge of a dark
//! disc on a light lid, seen whole from above; the lower circle is the lower edge of a
//! dark strip on the lateral surface, seen along its arc facing the camera; `P_r` is
//! the outer end of a lighter stripe on the disc, along the radius through it.
//!
//! 1. Levels: the background is the image's commonest grey level, the paint the
//!    darkest level held by [`RimSettings::dark_count`] pixels; paint is below their
//!    midpoint.
//! 2. The two largest paint components are the disc and the strip; the disc is the one
//!    that fills its moment ellipse.
//! 3. Upper circle: along the normals of the disc's moment ellipse, the dark→light
//!    edge ([`edge_offset`]) with paint inside and light outside; a robust fit, then the
//!    same search about that fit, the normals now the conic's own, each point then
//!    placed from the pixels of the edge's transition themselves ([`EdgeRamp`]: the
//!    bilinear profile's pattern error of ±0.1 px drops to thousandths).
//! 4. `p_r`: the stripe's pixels inside the disc, weighted by how much lighter than the
//!    paint they are; their principal axis is the image of the stripe's centre line (a
//!    line of the lid's plane), which meets the upper conic in `p_r` (the root nearer
//!    the stripe). Rim points within the stripe's width of `p_r` are dropped.
//! 5. Lower circle: the strip's darkness-weighted direct fit follows its centre line;
//!    along its normals where it runs in the strip, the outward dark→light edge with
//!    the lip's level beyond it (rays that end on the background meet the silhouette,
//!    not the circle); a robust fit, then the search about that fit, placed on the
//!    ramp as in 3.
//!
//! Every point is an image of a point of its circle, so the fits are the circles'
//! images (2.6) up to the edge location error (on the renderer's analytic coverage, a
//! few thousandths of a pixel: 0.003 px mean, 0.016 px at worst over 60 random views),
//! and the points feed the maximum-likelihood refinement as they
//! are.

use image::GrayImage;
use nalgebra::{Matrix2, Vector2, Vector3};

use super::components::{Labeller, Polarity, Region, Window};
use super::edges::{bilinear, edge_offset, EdgeRamp};
use super::robust_fit::{fit_ellipse_robust, RobustFit};
use super::threshold::histogram;
use crate::geometry::conic::{
    intersect_line, normal, Conic, ConicFitError, Ellipse, LineConicIntersection,
};

/// Settings of [`CoaxialRimDetector`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RimSettings {
    /// The paint level is the lowest grey level below which this many pixels lie.
    pub dark_count: u32,
    /// Smallest paint component (pixels) taken for the disc or the strip.
    pub min_area_px: u32,
    /// Normals searched around each circle.
    pub rays: usize,
    /// Half-length (px) of the first search about a rough guess.
    pub search_px: f64,
    /// Half-length (px) of the second search about the first fit.
    pub refine_px: f64,
    /// Sampling step (px) along a normal.
    pub step_px: f64,
    /// Inlier distance (px) of the robust fits.
    pub inlier_px: f64,
    /// RANSAC draws of the robust fits: the edge points are nearly all inliers (a
    /// draw of 6 is clean with probability 0.95⁶ ≈ 0.74 at 5 % outliers).
    pub ransac_iterations: usize,
    /// Fewest edge points kept on a circle.
    pub min_points: usize,
}

impl Default for RimSettings {
    fn default() -> Self {
        Self {
            dark_count: 20,
            min_area_px: 20,
            rays: 720,
            search_px: 4.0,
            refine_px: 2.0,
            step_px: 0.25,
            inlier_px: 0.5,
            ransac_iterations: 40,
            min_points: 12,
        }
    }
}

/// One circle's image: its edge points, their weights in the fit (tapered towards
/// the ends of the arcs) and the fit.
#[derive(Debug, Clone, PartialEq)]
pub struct RimArc {
    pub conic: Conic,
    pub points: Vec<Vector2<f64>>,
    pub weights: Vec<f64>,
}

/// What [`CoaxialRimDetector::detect`] measures.
#[derive(Debug, Clone, PartialEq)]
pub struct CoaxialRims {
    /// The circle on the lid (the higher one on the axis).
    pub upper: RimArc,
    /// The circle above the lip (the lower one).
    pub lower: RimArc,
    /// `p_r` on the upper circle.
    pub reference: Vector2<f64>,
}

/// Why the rims could not be measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RimError {
    #[error("no paint in the image: the darkest level {dark} is within 16 of the background {background}")]
    NoPaint { dark: u8, background: u8 },
    #[error("{found} paint regions of at least {min_area} px where the disc and the strip make 2")]
    Regions { found: usize, min_area: u32 },
    #[error("the {circle} circle: {points} edge points (at least {min} needed)")]
    TooFewPoints {
        circle: &'static str,
        points: usize,
        min: usize,
    },
    #[error("the {circle} circle: {0}", .source)]
    Fit {
        circle: &'static str,
        source: ConicFitError,
    },
    #[error("the reference stripe is not seen on the disc")]
    Stripe,
}

/// The detector with its reusable buffers.
#[derive(Debug, Clone, Default)]
pub struct CoaxialRimDetector {
    pub settings: RimSettings,
    labeller: Labeller,
}

/// Grey levels of an image of the target.
#[derive(Debug, Clone, Copy)]
struct Levels {
    paint: f64,
    background: f64,
    /// Paint is at or below.
    threshold: u8,
}

impl CoaxialRimDetector {
    pub fn new(settings: RimSettings) -> Self {
        Self {
            settings,
            labeller: Labeller::new(),
        }
    }

    /// Measure the two circles and `p_r` in `image`.
    pub fn detect(&mut self, image: &GrayImage) -> Result<CoaxialRims, RimError> {
        let s = self.settings;
        let levels = levels(image, s.dark_count)?;
        let window = Window::full(image);
        let regions: Vec<(u32, Region)> = self
            .labeller
            .label(image, &window, levels.threshold, Polarity::DarkOnLight)
            .iter()
            .enumerate()
            .filter(|(_, r)| r.foreground && r.area >= s.min_area_px)
            .map(|(i, r)| (i as u32, *r))
            .collect();
        let mut largest = regions;
        largest.sort_by_key(|(_, r)| std::cmp::Reverse(r.area));
        let [a, b] = match largest.as_slice() {
            [a, b, ..] => [*a, *b],
            _ => {
                return Err(RimError::Regions {
                    found: largest.len(),
                    min_area: s.min_area_px,
                })
            }
        };
        let (disc, strip) = if fill(&a.1) >= fill(&b.1) {
            (a, b)
        } else {
            (b, a)
        };

        // 3. The upper circle, about the disc's moment ellipse, then about its fit.
        let (centre, cov) = moments(&disc.1);
        let guess = Ellipse::from_moments(centre, &cov);
        let (mut points, ramp) = self.two_searches(image, &guess, &levels, None, "upper")?;

        // 4. p_r on the stripe's line, its pixels weighted from the disc's paint level.
        let fit = robust(&points, &s, "upper")?;
        let paint = ramp.map_or(levels.paint, |r| r.inner);
        let (reference, half_width) = stripe_reference(image, &disc.1, &fit, &levels, paint)?;
        points.retain(|(_, p)| (p - reference).norm() > half_width + 1.5);
        let upper_arc = arc(points, &s, "upper")?;

        // 5. The lower circle, about the strip's centre line, then about its fit.
        let centre_line = strip_centre_line(image, &strip.1, strip.0, &self.labeller, &levels)
            .map_err(|source| RimError::Fit {
                circle: "lower",
                source,
            })?;
        let (points, _) =
            self.two_searches(image, &centre_line, &levels, Some(strip.0), "lower")?;
        let lower_arc = arc(points, &s, "lower")?;
        Ok(CoaxialRims {
            upper: upper_arc,
            lower: lower_arc,
            reference,
        })
    }

    /// The edge points of a circle: [`Self::edge_points`] within `search_px` of `guess`,
    /// a robust fit, then within `refine_px` of that fit (its normals the conic's own),
    /// placed on their ramps ([`on_ramps`]); with the step's levels there.
    fn two_searches(
        &self,
        image: &GrayImage,
        guess: &Ellipse,
        levels: &Levels,
        strip: Option<u32>,
        circle: &'static str,
    ) -> Result<(RimPoints, Option<EdgeRamp>), RimError> {
        let s = &self.settings;
        let mut points = Vec::new();
        self.edge_points(image, guess, s.search_px, levels, strip, &mut points);
        let first = robust(&points, s, circle)?;
        let guess = first.ellipse().ok_or(RimError::Fit {
            circle,
            source: ConicFitError::Degenerate {
                reason: "the first fit is not a real ellipse",
            },
        })?;
        points.clear();
        self.edge_points(image, &guess, s.refine_px, levels, strip, &mut points);
        let mut placed = Vec::with_capacity(points.len());
        let ramp = on_ramps(image, &guess, points, &mut placed);
        Ok((placed, ramp))
    }

    /// The outward dark→light edges along the normals of `guess`, within `half` px,
    /// with paint one pixel inside and light (not paint, and for the strip's lower edge
    /// the lip rather than the background) beyond. With `strip`, only the normals that
    /// start in that component, and only edges whose inner side is in it.
    fn edge_points(
        &self,
        image: &GrayImage,
        guess: &Ellipse,
        half: f64,
        levels: &Levels,
        strip: Option<u32>,
        out: &mut Vec<(usize, Vector2<f64>)>,
    ) {
        let s = &self.settings;
        let n = ((2.0 * half / s.step_px).round() as usize + 1).min(257);
        let mut profile = [0.0f64; 257];
        let in_region = |p: Vector2<f64>, label: u32| {
            let (x, y) = (p.x.round(), p.y.round());
            x >= 0.0 && y >= 0.0 && self.labeller.region_at(x as u32, y as u32) == Some(label)
        };
        let paint_max = levels.threshold as f64;
        // Beyond the strip's lower edge: the lip, lighter than the background's
        // midpoint with the paint's threshold; beyond the disc: the lid, lighter still.
        let light_min = match strip {
            Some(_) => (0.5 * (levels.background + paint_max)).max(paint_max + 8.0),
            None => paint_max + 0.5 * (levels.background - levels.paint),
        };
        let mut found = Vec::with_capacity(s.rays);
        'rays: for k in 0..s.rays {
            let t = k as f64 * std::f64::consts::TAU / s.rays as f64;
            let p0 = guess.point(t);
            if let Some(label) = strip {
                if !in_region(p0, label) && !in_region(p0 - guess.normal(t), label) {
                    continue;
                }
            }
            let nrm = guess.normal(t);
            for (i, v) in profile.iter_mut().enumerate().take(n) {
                match bilinear(image, p0 + nrm * (-half + i as f64 * s.step_px)) {
                    Some(x) => *v = x,
                    None => continue 'rays,
                }
            }
            let Some((offset, _)) = edge_offset(&profile[..n], -half, s.step_px, 1.0) else {
                continue;
            };
            let p = p0 + nrm * offset;
            let (Some(inner), Some(outer)) = (
                bilinear(image, p - nrm * 1.25),
                bilinear(image, p + nrm * 2.0),
            ) else {
                continue;
            };
            if inner > paint_max || outer < light_min {
                continue;
            }
            if let Some(label) = strip {
                if !in_region(p - nrm * 1.25, label) {
                    continue;
                }
            }
            found.push((k, p, outer));
        }
        if strip.is_some() && found.len() >= 4 {
            // The lip's level is the median beyond the edges (most rays end on the lip);
            // a ray ending on the background (at the silhouette) sees less.
            let mut outer: Vec<f64> = found.iter().map(|(_, _, o)| *o).collect();
            outer.sort_by(f64::total_cmp);
            let lip = outer[outer.len() / 2];
            if lip - levels.background > 8.0 {
                let min = 0.5 * (lip + levels.background);
                found.retain(|(_, _, o)| *o >= min);
            }
        }
        out.extend(found.into_iter().map(|(k, p, _)| (k, p)));
    }
}

/// `points` (ray index, point) of one circle moved onto the edge its pixels show
/// ([`EdgeRamp`]): the step's levels are the modes beside `guess`; each ray's ramp
/// pixels and their own slope (the regression of `c` on `s`, which does not depend on
/// how far `guess` is from the edge there); the common slope is the median over the
/// rays; a ray whose pixels rise at another slope (or fall) does not see this step
/// alone — another edge or the silhouette is within its box — and is dropped, as is
/// one without ramp pixels. Where no step is seen at all (no levels, no slope), the
/// points stay as the profile placed them. Returns the step's levels, if seen.
fn on_ramps(
    image: &GrayImage,
    guess: &Ellipse,
    points: Vec<(usize, Vector2<f64>)>,
    out: &mut Vec<(usize, Vector2<f64>)>,
) -> Option<EdgeRamp> {
    let conic = guess.conic();
    let Some(r) = EdgeRamp::from_modes(image, &conic, points.iter().map(|(_, p)| *p)) else {
        out.extend(points);
        return None;
    };
    // Every ray's ramp pixels in one buffer, each ray holding its range of it.
    let mut pixels: Vec<(f64, f64)> = Vec::with_capacity(8 * points.len());
    let rays: Vec<RayRamp> = points
        .iter()
        .map(|&(k, p)| {
            let nrm = conic.outward_normal(p);
            let start = pixels.len();
            r.samples(image, &conic, p, nrm, |d, c| pixels.push((d, c)));
            (k, p, nrm, start..pixels.len())
        })
        .collect();
    let slopes: Vec<Option<f64>> = rays
        .iter()
        .map(|(_, _, _, range)| ray_slope(&pixels[range.clone()]))
        .collect();
    let mut known: Vec<f64> = slopes.iter().flatten().copied().collect();
    known.sort_by(f64::total_cmp);
    let slope = known.get(known.len() / 2).copied().unwrap_or(0.0);
    if slope <= 0.0 {
        out.extend(points);
        return Some(r);
    }
    for ((k, p, nrm, range), own) in rays.into_iter().zip(slopes) {
        let px = &pixels[range];
        if px.is_empty() || own.is_some_and(|o| (o / slope - 1.0).abs() > RAMP_SLOPE_TOLERANCE) {
            continue;
        }
        let d = px.iter().map(|(s, c)| s - (c - 0.5) / slope).sum::<f64>() / px.len() as f64;
        // From p, the edge is d − (p's own distance from `guess`) along the normal.
        out.push((k, p + nrm * (d - conic.signed_distance(p))));
    }
    Some(r)
}

/// Grey levels above the disc's paint level below which a pixel does not count for the
/// stripe (quantization and noise of the paint itself).
const STRIPE_FLOOR: f64 = 3.0;

/// Edge points with the index of the ray that found each.
type RimPoints = Vec<(usize, Vector2<f64>)>;

/// A ray's index, its point, the normal there and the range of its ramp pixels `(s, c)`
/// in the pass's buffer.
type RayRamp = (usize, Vector2<f64>, Vector2<f64>, std::ops::Range<usize>);

/// A ray's own ramp slope may differ from the common one by this share.
const RAMP_SLOPE_TOLERANCE: f64 = 0.3;

/// The slope of the level `c` against the distance `s` over one ray's ramp pixels (the
/// regression's), when their distances spread enough (Σ(s − s̄)² > 0.05 px²).
fn ray_slope(px: &[(f64, f64)]) -> Option<f64> {
    let n = px.len() as f64;
    if px.len() < 2 {
        return None;
    }
    let (ms, mc) = px
        .iter()
        .fold((0.0, 0.0), |(a, b), (s, c)| (a + s / n, b + c / n));
    let (mut scs, mut sss) = (0.0, 0.0);
    for (s, c) in px {
        scs += (s - ms) * (c - mc);
        sss += (s - ms) * (s - ms);
    }
    (sss > 0.05).then(|| scs / sss)
}

/// Background (the commonest level), paint (the darkest level held by `dark_count`
/// pixels) and the threshold between them.
fn levels(image: &GrayImage, dark_count: u32) -> Result<Levels, RimError> {
    let hist = histogram(image, &Window::full(image));
    let background = (0..256).max_by_key(|&v| (hist[v], v)).unwrap_or(0) as u8;
    let mut total = 0;
    let mut paint = 0u8;
    for (v, &h) in hist.iter().enumerate() {
        total += h;
        if total >= dark_count {
            paint = v as u8;
            break;
        }
    }
    if background.saturating_sub(paint) < 16 {
        return Err(RimError::NoPaint {
            dark: paint,
            background,
        });
    }
    Ok(Levels {
        paint: paint as f64,
        background: background as f64,
        threshold: ((paint as u16 + background as u16) / 2) as u8,
    })
}

/// Centroid and central second moments (with the pixel-box term) of a region.
fn moments(r: &Region) -> (Vector2<f64>, Matrix2<f64>) {
    let n = r.area.max(1) as f64;
    let [sx, sy, sxx, sxy, syy] = r.moments;
    let c = Vector2::new(sx / n, sy / n);
    let cov = Matrix2::new(
        sxx / n - c.x * c.x + 1.0 / 12.0,
        sxy / n - c.x * c.y,
        sxy / n - c.x * c.y,
        syy / n - c.y * c.y + 1.0 / 12.0,
    );
    (c, cov)
}

/// The share of its moment ellipse a region fills: 1 for a filled ellipse, small for
/// a thin arc.
fn fill(r: &Region) -> f64 {
    let (c, cov) = moments(r);
    let e = Ellipse::from_moments(c, &cov);
    r.area as f64 / (std::f64::consts::PI * e.semi_major * e.semi_minor).max(1e-9)
}

fn robust(
    points: &[(usize, Vector2<f64>)],
    s: &RimSettings,
    circle: &'static str,
) -> Result<Conic, RimError> {
    let points: Vec<Vector2<f64>> = points.iter().map(|(_, p)| *p).collect();
    if points.len() < s.min_points {
        return Err(RimError::TooFewPoints {
            circle,
            points: points.len(),
            min: s.min_points,
        });
    }
    let settings = RobustFit {
        inlier_px: 2.0 * s.inlier_px,
        iterations: s.ransac_iterations,
        ..RobustFit::default()
    };
    fit_ellipse_robust(&points, &settings)
        .map(|r| r.conic)
        .map_err(|source| RimError::Fit { circle, source })
}

/// The final arc: the inliers of a robust fit of `points` (with their ray indices),
/// refitted with weights that taper over [`TAPER_RAYS`] rays towards the ends of each
/// run of consecutive rays. A point where an arc ends (the silhouette, the stripe)
/// appears or vanishes from one frame to the next as the view moves; the taper lets it
/// do so with a weight near zero instead of one, so that the fit (whose ends have the
/// most leverage on a partial arc) follows the motion smoothly.
fn arc(
    points: Vec<(usize, Vector2<f64>)>,
    s: &RimSettings,
    circle: &'static str,
) -> Result<RimArc, RimError> {
    let too_few = |n: usize| RimError::TooFewPoints {
        circle,
        points: n,
        min: s.min_points,
    };
    if points.len() < s.min_points {
        return Err(too_few(points.len()));
    }
    let settings = RobustFit {
        inlier_px: s.inlier_px,
        iterations: s.ransac_iterations,
        ..RobustFit::default()
    };
    let xy: Vec<Vector2<f64>> = points.iter().map(|(_, p)| *p).collect();
    let fit =
        fit_ellipse_robust(&xy, &settings).map_err(|source| RimError::Fit { circle, source })?;
    let kept: Vec<(usize, Vector2<f64>)> = points
        .into_iter()
        .zip(&fit.inliers)
        .filter_map(|(p, &ok)| ok.then_some(p))
        .collect();
    if kept.len() < s.min_points {
        return Err(too_few(kept.len()));
    }
    let rays: Vec<usize> = kept.iter().map(|(k, _)| *k).collect();
    let weights = run_taper(&rays, s.rays);
    let points: Vec<Vector2<f64>> = kept.into_iter().map(|(_, p)| p).collect();
    let conic =
        Conic::fit(&points, Some(&weights)).map_err(|source| RimError::Fit { circle, source })?;
    Ok(RimArc {
        conic,
        points,
        weights,
    })
}

/// Rays over which an arc's weights rise from its ends (of 720 about the ellipse).
pub const TAPER_RAYS: usize = 12;

/// Gaps of at most this many rays do not end a run.
const RUN_GAP: usize = 3;

/// The taper weight of each of `rays` (increasing ray indices of `total` about the
/// ellipse): `(d + 1) / (TAPER_RAYS + 1)`, at most 1, with `d` the number of rays to
/// the nearer end of its run (runs wrap around; gaps of up to [`RUN_GAP`] rays are
/// bridged).
fn run_taper(rays: &[usize], total: usize) -> Vec<f64> {
    let n = rays.len();
    let gap = |a: usize, b: usize| (b + total - a) % total; // rays from a to b
                                                            // A run boundary before index i when the step from i − 1 to i is a gap.
    let starts: Vec<bool> = (0..n)
        .map(|i| gap(rays[(i + n - 1) % n], rays[i]) > RUN_GAP + 1 || n == 1)
        .collect();
    if !starts.iter().any(|&b| b) {
        return vec![1.0; n]; // one closed run: the whole ellipse
    }
    let mut to_start = vec![0usize; n];
    let mut to_end = vec![0usize; n];
    let first = starts.iter().position(|&b| b).expect("a run starts");
    for step in 0..n {
        let i = (first + step) % n;
        let prev = (i + n - 1) % n;
        to_start[i] = if starts[i] {
            0
        } else {
            to_start[prev] + gap(rays[prev], rays[i])
        };
    }
    let last = (first + n - 1) % n;
    for step in 0..n {
        let i = (last + n - step) % n;
        let next = (i + 1) % n;
        to_end[i] = if starts[next] {
            0
        } else {
            to_end[next] + gap(rays[i], rays[next])
        };
    }
    (0..n)
        .map(|i| ((to_start[i].min(to_end[i]) + 1) as f64 / (TAPER_RAYS + 1) as f64).min(1.0))
        .collect()
}

/// `p_r` and the stripe's half-width (px): the axis of the disc's pixels lighter than
/// the paint (1–2 px inside the upper conic), intersected with the conic. A first axis
/// is their principal axis; a stripe seen obliquely is a sheared strip, whose
/// principal axis turns towards its diagonal, so the final one joins the midpoints of
/// its cross-sections parallel to the conic's tangent at the first estimate (under the
/// locally affine projection those midpoints stay on the stripe's centre line, and the
/// conic cuts no such cross-section obliquely).
fn stripe_reference(
    image: &GrayImage,
    disc: &Region,
    conic: &Conic,
    levels: &Levels,
    paint: f64,
) -> Result<(Vector2<f64>, f64), RimError> {
    // Pixels enter the stripe's sums over one pixel from 1 px inside the conic (the
    // rim's coverage ramp is half a pixel wide): a pixel crossing that margin as the
    // view moves changes the line a little, not by a step.
    let inside = |p: Vector2<f64>| {
        if conic.inside(p) {
            (conic.sampson_distance(p) - 1.0).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    let centre = conic.ellipse().ok_or(RimError::Stripe)?.centre;
    let (m, d, half_width) = stripe_axis(image, disc, levels, paint, centre, inside)?;
    let mut p = line_meets_conic(conic, m, d).ok_or(RimError::Stripe)?;
    // The cross-sections are taken parallel to the tangent at the last estimate; a
    // first estimate far off (the principal axis of a sheared stripe that meets the
    // rim obliquely: 12 px in one of 60 random views) gets a second pass.
    for _ in 0..STRIPE_PASSES {
        let normal = normal(&conic.0, &p);
        let Some((m2, d2)) = stripe_centre_line(image, disc, paint, m, normal, inside) else {
            break;
        };
        let Some(next) = line_meets_conic(conic, m2, d2) else {
            break;
        };
        let moved = (next - p).norm();
        p = next;
        if moved < 0.01 {
            break;
        }
    }
    Ok((p, half_width))
}

/// Passes of the cross-section line of [`stripe_reference`] (each about the last `p_r`).
const STRIPE_PASSES: usize = 3;

/// The least variance (px²) of the stripe's pixels along the rim's normal for a
/// cross-section line: a stripe that meets a thin ellipse's rim almost along its
/// tangent spans little of the normal. At 1 px² such stripes kept the sheared
/// principal axis, 5.8 and 6.8 px off in two of 60 random views; at 0.1 px² their
/// cross-sections take `p_r` to 0.2 and 0.4 px, and no view moves the other way.
const STRIPE_MIN_SPREAD_PX2: f64 = 0.1;

/// The point where the line through `m` along `d` meets `conic` ([`intersect_line`]),
/// nearer to `m`. `None` when the line misses it.
fn line_meets_conic(conic: &Conic, m: Vector2<f64>, d: Vector2<f64>) -> Option<Vector2<f64>> {
    let (mh, dh) = (Vector3::new(m.x, m.y, 1.0), Vector3::new(d.x, d.y, 0.0));
    let LineConicIntersection::Real(pts) = intersect_line(&conic.0, &mh.cross(&dh)) else {
        return None;
    };
    pts.iter()
        .filter(|x| x.z.abs() > f64::EPSILON * x.norm())
        .map(|x| x.xy() / x.z)
        .min_by(|a, b| (a - m).norm_squared().total_cmp(&(b - m).norm_squared()))
}

/// The stripe's centre line through the midpoints of its cross-sections
/// perpendicular to `normal`: the weighted regression of the pixels' offsets along the
/// tangent on their positions along `normal`.
fn stripe_centre_line(
    image: &GrayImage,
    disc: &Region,
    paint: f64,
    m: Vector2<f64>,
    normal: Vector2<f64>,
    keep: impl Fn(Vector2<f64>) -> f64,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let tangent = Vector2::new(-normal.y, normal.x);
    let (mut sw, mut sv, mut su, mut svv, mut svu) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (p, w) in stripe_pixels(image, disc, paint, keep) {
        let (v, u) = (normal.dot(&(p - m)), tangent.dot(&(p - m)));
        sw += w;
        sv += w * v;
        su += w * u;
        svv += w * v * v;
        svu += w * v * u;
    }
    let var = svv / sw - (sv / sw).powi(2);
    if !(sw > 0.0 && var > STRIPE_MIN_SPREAD_PX2) {
        return None;
    }
    let slope = (svu / sw - sv * su / (sw * sw)) / var;
    let offset = su / sw - slope * sv / sw;
    Some((m + tangent * offset, (normal + tangent * slope).normalize()))
}

/// The pixels of `disc`'s box with their weights: how much lighter than the disc's
/// `paint` level (beyond [`STRIPE_FLOOR`]) they are, times `keep` (zero weights left
/// out). Linear in the stripe's coverage of a pixel, so that the cross-sections'
/// centroids do not move with the stripe's sub-pixel phase (measured from the paint
/// threshold, half-way to the background, only the pixels more than about two thirds
/// covered counted: `p_r` was 0.03–0.21 px off in the views of
/// `scenarios/coaxial_rendered.toml`, now 0.07–0.08 px).
fn stripe_pixels<'a>(
    image: &'a GrayImage,
    disc: &Region,
    paint: f64,
    keep: impl Fn(Vector2<f64>) -> f64 + 'a,
) -> impl Iterator<Item = (Vector2<f64>, f64)> + 'a {
    let b = disc.bbox;
    (b.y0..b.y1)
        .flat_map(move |y| (b.x0..b.x1).map(move |x| (x, y)))
        .filter_map(move |(x, y)| {
            let p = Vector2::new(x as f64, y as f64);
            let lighter = image.get_pixel(x, y).0[0] as f64 - paint - STRIPE_FLOOR;
            let w = lighter.max(0.0) * keep(p);
            (w > 0.0).then_some((p, w))
        })
}

/// Centroid, direction and half-width (px) of the stripe's pixels ([`stripe_pixels`]).
fn stripe_axis(
    image: &GrayImage,
    disc: &Region,
    levels: &Levels,
    paint: f64,
    centre: Vector2<f64>,
    keep: impl Fn(Vector2<f64>) -> f64,
) -> Result<(Vector2<f64>, Vector2<f64>, f64), RimError> {
    let (mut sw, mut s1, mut s2) = (0.0, Vector2::zeros(), Matrix2::zeros());
    for (p, w) in stripe_pixels(image, disc, paint, keep) {
        sw += w;
        s1 += p * w;
        s2 += p * p.transpose() * w;
    }
    if sw < 2.0 * (levels.background - levels.paint) {
        return Err(RimError::Stripe);
    }
    let m = s1 / sw;
    let cov = s2 / sw - m * m.transpose();
    let eig = nalgebra::SymmetricEigen::new(cov);
    // The stripe runs along a radius of the disc: of the two principal axes, the one
    // nearer the direction from the disc's centre. Not simply the longer one: seen from
    // low with the radius pointing at the camera, the stripe is shorter than it is wide.
    let radial = (m - centre).normalize();
    let along = |i: usize| eig.eigenvectors.column(i).dot(&radial).abs();
    let (major, minor) = if along(0) >= along(1) { (0, 1) } else { (1, 0) };
    let d = eig.eigenvectors.column(major).into_owned();
    // A uniform strip of width W has variance W²/12 across it.
    let half_width = 0.5 * (12.0 * eig.eigenvalues[minor].max(0.0)).sqrt();
    Ok((m, d, half_width))
}

/// The strip's centre line: the direct fit of its pixels weighted by their darkness.
fn strip_centre_line(
    image: &GrayImage,
    strip: &Region,
    label: u32,
    labeller: &Labeller,
    levels: &Levels,
) -> Result<Ellipse, ConicFitError> {
    let b = strip.bbox;
    let mut pts = Vec::with_capacity(strip.area as usize);
    let mut w = Vec::with_capacity(strip.area as usize);
    for y in b.y0..b.y1 {
        for x in b.x0..b.x1 {
            if labeller.region_at(x, y) == Some(label) {
                pts.push(Vector2::new(x as f64, y as f64));
                w.push(levels.threshold as f64 + 1.0 - image.get_pixel(x, y).0[0] as f64);
            }
        }
    }
    Conic::fit(&pts, Some(&w))?
        .ellipse()
        .ok_or(ConicFitError::Degenerate {
            reason: "the strip's centre line is not a real ellipse",
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(rays: &[usize], total: usize) -> Vec<f64> {
        run_taper(rays, total)
    }

    #[test]
    fn a_whole_ellipse_has_no_ends() {
        let rays: Vec<usize> = (0..720).collect();
        assert!(w(&rays, 720).iter().all(|&x| x == 1.0));
        // Gaps of up to RUN_GAP rays are bridged.
        let rays: Vec<usize> = (0..720).filter(|k| k % 3 != 0).collect();
        assert!(w(&rays, 720).iter().all(|&x| x == 1.0));
    }

    #[test]
    fn weights_rise_from_both_ends_of_an_arc() {
        let rays: Vec<usize> = (100..200).collect();
        let ws = w(&rays, 720);
        let step = 1.0 / (TAPER_RAYS + 1) as f64;
        assert!((ws[0] - step).abs() < 1e-12 && (ws[99] - step).abs() < 1e-12);
        assert!((ws[1] - 2.0 * step).abs() < 1e-12);
        assert!(ws[50] == 1.0);
        // Symmetric about the middle.
        for i in 0..100 {
            assert!((ws[i] - ws[99 - i]).abs() < 1e-12);
        }
    }

    #[test]
    fn runs_wrap_around_and_a_gap_splits_them() {
        // One run from 700 through 719 and 0 to 30, then a second one from 300 to 340.
        let mut rays: Vec<usize> = (0..=30).collect();
        rays.extend(300..=340);
        rays.extend(700..720);
        let ws = w(&rays, 720);
        let at = |ray: usize| ws[rays.iter().position(|&r| r == ray).unwrap()];
        let step = 1.0 / (TAPER_RAYS + 1) as f64;
        assert!((at(700) - step).abs() < 1e-12, "{}", at(700));
        assert!((at(30) - step).abs() < 1e-12);
        assert_eq!(at(0), 1.0, "ray 0 is in the middle of the wrapped run");
        assert!((at(300) - step).abs() < 1e-12 && (at(340) - step).abs() < 1e-12);
        assert_eq!(at(320), 1.0);
    }
}
