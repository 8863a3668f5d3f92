//! Tracking (thesis §4.1.1, "feature tracking"): the identity of every feature is kept
//! from frame to frame by searching a window around its predicted position and
//! re-detecting the dot there.
//!
//! **Prediction.** With a planned image trajectory, a feature is predicted at its last
//! measurement moved by the planned motion since the last frame (`x_d(t_k) − x_d(t_{k−1})`
//! in pixels); without one, by its last motion (constant velocity).
//!
//! **Search.** A square window of half-size `max(min_half_window_px, window_radii · r +
//! |predicted motion|)` around the prediction (`r` the dot's radius), thresholded with
//! its own Otsu level; the dot nearest the prediction whose area is within
//! `[min_area_ratio, max_area_ratio]` of the last one is taken (on the first frame,
//! whose areas come from the detection's windows, the nearest dot). A dot cut by the window
//! is searched again in a window twice as large.
//!
//! **Loss.** A feature is lost, with its index and the frame, when its prediction or its
//! dot reaches the image border (`out_of_view`), when nothing dot-like is found in its
//! window (`occluded`), or when its dot is shared with another feature or has grown over
//! another feature's prediction (`merged`). The caller then ends the run with status
//! `features_lost` and brings the platform to rest.

use image::GrayImage;
use nalgebra::{Vector2, Vector3};

use super::components::Window;
use super::dots::{Dot, DotDetector, DotSettings};
use super::loss::{FeatureLost, LossReason};
use super::perspective::imaged_circle_centre;

/// Settings of the tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerSettings {
    pub dots: DotSettings,
    /// Least half-size of a search window (pixels).
    pub min_half_window_px: f64,
    /// Half-size of a search window in dot radii (plus the predicted motion).
    pub window_radii: f64,
    /// Accepted change of a dot's area between two frames.
    pub min_area_ratio: f64,
    pub max_area_ratio: f64,
    /// Margin (pixels) around a found dot's bounding box of the window it is measured in
    /// (see [`Tracker::track`]).
    pub refine_margin_px: u32,
}

impl Default for TrackerSettings {
    fn default() -> Self {
        Self {
            dots: DotSettings::default(),
            min_half_window_px: 8.0,
            window_radii: 2.5,
            min_area_ratio: 0.4,
            max_area_ratio: 2.5,
            refine_margin_px: 8,
        }
    }
}

/// What the tracker knows of the current frame besides the image.
#[derive(Debug, Clone, Copy, Default)]
pub struct Prior<'a> {
    /// The planned motion of every feature since the last frame (pixels), if planned.
    pub planned_motion: Option<&'a [Vector2<f64>]>,
    /// The target plane's vanishing line (homogeneous pixels, e.g. from the previous
    /// pose estimate): when given, each centroid is corrected to the image of the dot's
    /// centre ([`super::perspective`]).
    pub vanishing_line: Option<Vector3<f64>>,
}

/// A feature lost at a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("frame {frame}: point {} {}", lost.feature, lost.reason.describe())]
pub struct TrackingLost {
    pub frame: u64,
    pub lost: FeatureLost,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Track {
    last: Vector2<f64>,
    prev: Vector2<f64>,
    area: f64,
    radius: f64,
}

/// The tracker: one track per target feature, in the target's point order.
#[derive(Debug, Clone)]
pub struct Tracker {
    settings: TrackerSettings,
    detector: DotDetector,
    tracks: Vec<Track>,
    frame: u64,
    candidates: Vec<Dot>,
    chosen: Vec<Dot>,
    measured: Vec<Vector2<f64>>,
}

impl Tracker {
    /// Start tracking `dots` (already in the target's point order, e.g. from
    /// [`super::PlanarLayout::order`] on the first frame, which is frame 0).
    pub fn new(settings: TrackerSettings, dots: &[Dot]) -> Self {
        let tracks = dots
            .iter()
            .map(|d| Track {
                last: d.centre,
                prev: d.centre,
                area: d.area_px,
                radius: d.radius_px(),
            })
            .collect();
        Self {
            settings,
            detector: DotDetector::new(settings.dots),
            tracks,
            frame: 0,
            candidates: Vec::new(),
            chosen: Vec::with_capacity(dots.len()),
            measured: dots.iter().map(|d| d.centre).collect(),
        }
    }

    /// The index of the last frame processed.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// The dots matched in the last frame, in target order.
    pub fn dots(&self) -> &[Dot] {
        &self.chosen
    }

    /// The dot `d` measured again in a window of its own: its bounding box padded by
    /// `refine_margin_px`. The measurement (threshold, coverage weights) then depends
    /// on the image around the dot only, not on where the search window was put, so a
    /// view measured as a new view and the same view reached by tracking give the same
    /// pixels (otherwise the servo can stall on the inconsistency). `d` itself when the
    /// refined window finds nothing comparable.
    fn refine(
        detector: &mut DotDetector,
        candidates: &mut Vec<Dot>,
        win: &Window,
        image: &GrayImage,
        d: Dot,
    ) -> Dot {
        candidates.clear();
        detector.detect(image, win, candidates);
        candidates
            .iter()
            .filter(|c| !c.clipped || c.at_image_border)
            .min_by(|a, b| {
                (a.centre - d.centre)
                    .norm_squared()
                    .total_cmp(&(b.centre - d.centre).norm_squared())
            })
            .filter(|c| (c.centre - d.centre).norm() < d.radius_px().max(1.0))
            .copied()
            .unwrap_or(d)
    }

    /// Where every feature is expected in the next frame.
    fn predictions(&self, prior: &Prior<'_>) -> Vec<Vector2<f64>> {
        self.tracks
            .iter()
            .enumerate()
            .map(|(j, t)| match prior.planned_motion {
                Some(m) => t.last + m[j],
                None => t.last + (t.last - t.prev),
            })
            .collect()
    }

    /// Half-size of the first search window of track `t` predicted at `pred`.
    fn half_window(&self, t: &Track, pred: Vector2<f64>) -> f64 {
        let motion = (pred - t.last).norm();
        (self.settings.window_radii * t.radius + motion).max(self.settings.min_half_window_px)
    }

    /// The pixels the next [`Self::track`] with `prior` reads, one rectangle per
    /// feature in target order: the first search window around its prediction grown by
    /// `refine_margin_px` (the dot found there is re-measured within that margin of its
    /// box). A camera that reads out only these regions of interest
    /// ([`crate::render::Renderer::render_regions`]) serves [`Self::track_within`];
    /// `None` when a prediction leaves the image (the frame must be whole to report
    /// it).
    pub fn regions(&self, prior: &Prior<'_>, width: u32, height: u32) -> Option<Vec<Window>> {
        let m = self.settings.refine_margin_px as f64;
        self.predictions(prior)
            .iter()
            .zip(&self.tracks)
            .map(|(&p, t)| {
                let inside = p.x >= 0.0
                    && p.y >= 0.0
                    && p.x <= (width - 1) as f64
                    && p.y <= (height - 1) as f64;
                if !inside {
                    return None;
                }
                Window::around(p.x, p.y, self.half_window(t, p) + m, width, height)
            })
            .collect()
    }

    /// Track the next frame: the measured pixel of every feature, in target order.
    pub fn track(
        &mut self,
        image: &GrayImage,
        prior: &Prior<'_>,
    ) -> Result<&[Vector2<f64>], TrackingLost> {
        let tracked = self.track_within(image, prior, None)?;
        Ok(tracked.expect("a whole frame holds every window"))
    }

    /// [`Self::track`] on a frame of which only the rectangles `rendered` (from
    /// [`Self::regions`] with the same prior) are valid. `Ok(None)`, with the tracker
    /// unchanged, when a search must leave them (a dot cut by its window is searched in
    /// a larger one): track the whole frame then.
    pub fn track_within(
        &mut self,
        image: &GrayImage,
        prior: &Prior<'_>,
        rendered: Option<&[Window]>,
    ) -> Result<Option<&[Vector2<f64>]>, TrackingLost> {
        let tracked = self.track_frame(image, prior, rendered);
        if matches!(tracked, Ok(false)) {
            return Ok(None);
        }
        tracked.map(|_| Some(self.measured.as_slice()))
    }

    /// One frame of tracking: `Ok(false)` (nothing changed) when a window leaves
    /// `rendered`.
    fn track_frame(
        &mut self,
        image: &GrayImage,
        prior: &Prior<'_>,
        rendered: Option<&[Window]>,
    ) -> Result<bool, TrackingLost> {
        let frame = self.frame + 1;
        let lost = |feature: usize, reason: LossReason| TrackingLost {
            frame,
            lost: FeatureLost { feature, reason },
        };
        let (w, h) = (image.width(), image.height());
        let inside = |p: Vector2<f64>| {
            p.x >= 0.0 && p.y >= 0.0 && p.x <= (w - 1) as f64 && p.y <= (h - 1) as f64
        };
        let predictions = self.predictions(prior);
        // The first frame measures each dot in its own window for the first time: the
        // area it was detected with (another window's threshold) is not compared.
        let first = self.frame == 0;
        self.chosen.clear();
        for (j, t) in self.tracks.iter().enumerate() {
            let pred = predictions[j];
            if !inside(pred) {
                return Err(lost(j, LossReason::OutOfView));
            }
            let mut half = self.half_window(t, pred);
            let mut found = None;
            for _attempt in 0..2 {
                let Some(win) = Window::around(pred.x, pred.y, half, w, h) else {
                    return Err(lost(j, LossReason::OutOfView));
                };
                if rendered.is_some_and(|r| !r[j].contains(&win)) {
                    return Ok(false);
                }
                self.candidates.clear();
                self.detector.detect(image, &win, &mut self.candidates);
                let best = self
                    .candidates
                    .iter()
                    .filter(|d| {
                        let r = d.area_px / t.area;
                        first || r >= self.settings.min_area_ratio
                    })
                    .min_by(|a, b| {
                        (a.centre - pred)
                            .norm_squared()
                            .total_cmp(&(b.centre - pred).norm_squared())
                    })
                    .copied();
                match best {
                    Some(d) if d.clipped && !d.at_image_border => half *= 2.0,
                    other => {
                        found = other;
                        break;
                    }
                }
            }
            let Some(d) = found else {
                let cut = self.candidates.iter().any(|d| d.at_image_border);
                return Err(lost(
                    j,
                    if cut {
                        LossReason::OutOfView
                    } else {
                        LossReason::Occluded
                    },
                ));
            };
            if d.at_image_border {
                return Err(lost(j, LossReason::OutOfView));
            }
            if !first && d.area_px > self.settings.max_area_ratio * t.area {
                let (x0, y0, x1, y1) = d.bbox;
                let covers_other = predictions.iter().enumerate().any(|(k, p)| {
                    k != j
                        && p.x >= x0 as f64 - 0.5
                        && p.x <= x1 as f64 - 0.5
                        && p.y >= y0 as f64 - 0.5
                        && p.y <= y1 as f64 - 0.5
                });
                return Err(lost(
                    j,
                    if covers_other {
                        LossReason::Merged
                    } else {
                        LossReason::Occluded
                    },
                ));
            }
            if self
                .chosen
                .iter()
                .any(|c| (c.centre - d.centre).norm() < 1e-9)
            {
                return Err(lost(j, LossReason::Merged));
            }
            let (x0, y0, x1, y1) = d.bbox;
            let m = self.settings.refine_margin_px;
            let refine_window = Window { x0, y0, x1, y1 }.padded(m, &Window::full(image));
            if rendered.is_some_and(|r| !r[j].contains(&refine_window)) {
                return Ok(false);
            }
            let d = Self::refine(
                &mut self.detector,
                &mut self.candidates,
                &refine_window,
                image,
                d,
            );
            self.chosen.push(d);
        }
        for (j, (t, d)) in self.tracks.iter_mut().zip(&self.chosen).enumerate() {
            t.prev = t.last;
            t.last = d.centre;
            t.area = d.area_px;
            t.radius = d.radius_px();
            self.measured[j] = match prior.vanishing_line {
                Some(l) => {
                    imaged_circle_centre(&d.moment_ellipse().conic(), &l).unwrap_or(d.centre)
                }
                None => d.centre,
            };
        }
        self.frame = frame;
        Ok(true)
    }
}
