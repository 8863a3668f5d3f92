//! Dot detection (thesis §4.1.1, "features extraction"): Otsu's threshold of the
//! window, connected components, filters on area and shape, and the sub-pixel
//! intensity-weighted centroid of each dot.
//!
//! The centroid weighs every pixel of the dot's neighbourhood by its coverage
//! `w = (light − I)/(light − dark)` clamped to `[0, 1]` (the class modes of
//! [`super::threshold::otsu`]), so anti-aliased rim pixels count by the fraction of the
//! pixel the dot covers: the result is the centroid of the imaged disc, i.e. the centre
//! of its image ellipse. That is *not* the image of the circle's centre under
//! perspective; [`super::perspective`] quantifies and corrects the difference.
//!
//! A dot with a hole (a ring) is a *marker* (see [`super::correspondence`]); its
//! centroid is that of the filled outer disc (hole pixels weigh 1).

use image::GrayImage;
use nalgebra::{Matrix2, Vector2};
use serde::Serialize;

use super::components::{Labeller, Polarity, Window};
use super::threshold::{histogram, otsu, otsu_below, Levels};
use crate::geometry::conic::Ellipse;

/// Filters and options of the detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DotSettings {
    pub polarity: Polarity,
    /// Bounds on the (filled) area of a dot, in pixels.
    pub min_area_px: f64,
    pub max_area_px: f64,
    /// Bounds on `area / (4π √det Σ)`, which is 1 for a filled ellipse.
    pub min_fill: f64,
    pub max_fill: f64,
    /// Largest ratio of the moment ellipse's axes.
    pub max_aspect: f64,
    /// Least contrast between the two Otsu classes of a window (grey levels).
    pub min_contrast: u8,
    /// Pixels around a component's bounding box that contribute to its centroid.
    pub pad_px: u32,
    /// The box is grown beyond `pad_px`, up to this, while its border carries weight.
    pub max_pad_px: u32,
    /// Least hole area (pixels) that makes a dot a marker.
    pub min_hole_px: u32,
    /// Hysteresis: pixels covered at least this much (`w` below) belong to a dot when
    /// they connect to pixels past Otsu's threshold
    /// ([`Labeller::label_hysteresis`]), so that a sliver thinner than a pixel is not
    /// cut into pieces where its coverage dips under one half. `None`: Otsu's
    /// threshold alone.
    pub weak_coverage: Option<f64>,
    /// Search the window's dark class again at its own Otsu split
    /// ([`super::threshold::otsu_below`]): dots on a shaded face next to a brighter one
    /// (a solid's edge in the window), which the first split merges with their face.
    pub nested_levels: bool,
}

impl Default for DotSettings {
    fn default() -> Self {
        Self {
            polarity: Polarity::DarkOnLight,
            min_area_px: 5.0,
            max_area_px: 40_000.0,
            min_fill: 0.8,
            max_fill: 1.2,
            max_aspect: 10.0,
            min_contrast: 24,
            pad_px: 2,
            max_pad_px: 5,
            min_hole_px: 2,
            weak_coverage: None,
            nested_levels: false,
        }
    }
}

/// A detected dot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Dot {
    /// Intensity-weighted centroid (pixels): the centre of the imaged disc.
    pub centre: Vector2<f64>,
    /// Coverage-weighted area (pixels²).
    pub area_px: f64,
    /// Coverage-weighted second central moments (pixels²), with the pixel-box term
    /// `1/12` added so that a filled ellipse of semi-axes `a, b` gives `diag(a², b²)/4`.
    pub covariance: Matrix2<f64>,
    /// The dot has a hole: a ring marker.
    pub marker: bool,
    /// The dot reaches the image border (it is cut: its centroid is biased).
    pub at_image_border: bool,
    /// The dot reaches the border of the searched window (it may extend beyond it).
    pub clipped: bool,
    /// Bounding box of the thresholded component (filled).
    pub bbox: (u32, u32, u32, u32),
}

impl Dot {
    /// A nominal dot at `centre` (a disc of radius 3 px): what a labelling rule sees of
    /// an exact projection.
    pub fn at(centre: Vector2<f64>, marker: bool) -> Self {
        let r2 = 9.0;
        Self {
            centre,
            area_px: std::f64::consts::PI * r2,
            covariance: Matrix2::identity() * (r2 / 4.0),
            marker,
            at_image_border: false,
            clipped: false,
            bbox: (0, 0, 0, 0),
        }
    }

    /// The ellipse with the same area-normalized second moments (semi-axes `2√λ`): the
    /// image ellipse itself for an ideal filled disc.
    pub fn moment_ellipse(&self) -> Ellipse {
        Ellipse::from_moments(self.centre, &self.covariance)
    }

    /// Whether `other` is this dot measured again (by another window or threshold): its
    /// centre within half the smaller of the two radii (at least half a pixel). A blob
    /// holding the dot (its face) has its centre elsewhere.
    pub fn same_place(&self, other: &Dot) -> bool {
        let r = self.radius_px().min(other.radius_px()).max(1.0);
        (self.centre - other.centre).norm() < 0.5 * r
    }

    /// Radius (pixels) of the disc of the same area.
    pub fn radius_px(&self) -> f64 {
        (self.area_px / std::f64::consts::PI).sqrt()
    }
}

/// The detector with its reusable buffers.
#[derive(Debug, Clone, Default)]
pub struct DotDetector {
    pub settings: DotSettings,
    labeller: Labeller,
    filled: Vec<[f64; 6]>,
}

impl DotDetector {
    pub fn new(settings: DotSettings) -> Self {
        Self {
            settings,
            ..Default::default()
        }
    }

    /// Detect the dots of `window` and append them to `out` (raster order of their first
    /// pixel). Returns the window's Otsu levels, or `None` when the window has too little
    /// contrast to hold a dot (nothing is appended then).
    pub fn detect(
        &mut self,
        image: &GrayImage,
        window: &Window,
        out: &mut Vec<Dot>,
    ) -> Option<Levels> {
        let s = self.settings;
        let hist = histogram(image, window);
        let levels = otsu(&hist)?;
        if levels.contrast() < s.min_contrast {
            return None;
        }
        let first = out.len();
        self.detect_at(image, window, &levels, out);
        if s.nested_levels {
            if let Some(sub) = otsu_below(&hist, &levels).filter(|l| l.contrast() >= s.min_contrast)
            {
                let mut nested = Vec::new();
                self.detect_at(image, window, &sub, &mut nested);
                for d in nested {
                    // The split's light level is its middle population's (a face, or the
                    // background); the dot's coverage is measured against its own
                    // surround.
                    let d = self.remeasure(image, window, &sub, &d).unwrap_or(d);
                    if out[first..].iter().any(|o| o.same_place(&d)) {
                        continue;
                    }
                    // A blob of the first split holding this dot is its face, not a dot.
                    let holds = |o: &Dot| {
                        let (x0, y0, x1, y1) = o.bbox;
                        d.centre.x >= x0 as f64
                            && d.centre.x < x1 as f64
                            && d.centre.y >= y0 as f64
                            && d.centre.y < y1 as f64
                    };
                    let mut k = first;
                    while k < out.len() {
                        if holds(&out[k]) {
                            out.remove(k);
                        } else {
                            k += 1;
                        }
                    }
                    out.push(d);
                }
            }
        }
        Some(levels)
    }

    /// `dot` (found at the split `levels`) measured again with the light level of its
    /// own surround: the most frequent level above the threshold around its box.
    fn remeasure(
        &mut self,
        image: &GrayImage,
        window: &Window,
        levels: &Levels,
        dot: &Dot,
    ) -> Option<Dot> {
        let (x0, y0, x1, y1) = dot.bbox;
        let around = Window { x0, y0, x1, y1 }.padded(self.settings.max_pad_px + 1, window);
        let hist = histogram(image, &around);
        let t = levels.threshold as usize;
        let light = (t + 1..256).max_by_key(|&i| (hist[i], std::cmp::Reverse(i)))?;
        if hist[light] == 0 {
            return None;
        }
        let own = Levels {
            light: light as u8,
            ..*levels
        };
        let mut found = Vec::new();
        self.detect_at(image, &around, &own, &mut found);
        found
            .into_iter()
            .filter(|f| !f.clipped || f.at_image_border == dot.at_image_border && !dot.clipped)
            .min_by(|a, b| {
                (a.centre - dot.centre)
                    .norm_squared()
                    .total_cmp(&(b.centre - dot.centre).norm_squared())
            })
            .filter(|f| (f.centre - dot.centre).norm() < dot.radius_px().max(1.0))
    }

    /// The dots of `window` at the split `levels` (threshold and class levels).
    fn detect_at(
        &mut self,
        image: &GrayImage,
        window: &Window,
        levels: &Levels,
        out: &mut Vec<Dot>,
    ) {
        let s = self.settings;
        let levels = *levels;
        let weak = match s.weak_coverage {
            None => levels.threshold,
            Some(c) => {
                let (light, dark) = (levels.light as f64, levels.dark as f64);
                match s.polarity {
                    Polarity::DarkOnLight => {
                        ((light - c * (light - dark)).floor() as u8).max(levels.threshold)
                    }
                    Polarity::LightOnDark => {
                        ((dark + c * (light - dark)).ceil() as u8).min(levels.threshold)
                    }
                }
            }
        };
        self.labeller
            .label_hysteresis(image, window, weak, levels.threshold, s.polarity);
        let regions = self.labeller.regions();
        // Filled binary moments: each foreground region plus its holes.
        self.filled.clear();
        self.filled.resize(regions.len(), [0.0; 6]);
        for (i, r) in regions.iter().enumerate() {
            let target = match (r.foreground, r.enclosing) {
                (true, _) => i,
                (false, Some(o)) => o as usize,
                _ => continue,
            };
            let f = &mut self.filled[target];
            f[0] += r.area as f64;
            for k in 0..5 {
                f[k + 1] += r.moments[k];
            }
        }
        let full = Window::full(image);
        let (light, dark) = (levels.light as f64, levels.dark as f64);
        let raw = image.as_raw();
        let iw = image.width() as usize;
        for (idx, r) in regions.iter().enumerate() {
            if !r.foreground || !r.strong {
                continue;
            }
            let f = self.filled[idx];
            let n = f[0];
            if n < s.min_area_px || n > s.max_area_px {
                continue;
            }
            let (mx, my) = (f[1] / n, f[2] / n);
            let (sxx, sxy, syy) = (
                f[3] / n - mx * mx + 1.0 / 12.0,
                f[4] / n - mx * my,
                f[5] / n - my * my + 1.0 / 12.0,
            );
            let det = sxx * syy - sxy * sxy;
            if det <= 0.0 {
                continue;
            }
            let fill = n / (4.0 * std::f64::consts::PI * det.sqrt());
            if fill < s.min_fill || fill > s.max_fill {
                continue;
            }
            let tr = sxx + syy;
            let disc = ((tr * tr / 4.0) - det).max(0.0).sqrt();
            let (l1, l2) = (tr / 2.0 + disc, tr / 2.0 - disc);
            if l2 <= 0.0 || (l1 / l2).sqrt() > s.max_aspect {
                continue;
            }
            let marker = r.holes > 0 && r.hole_area >= s.min_hole_px;
            // Intensity-weighted moments over the padded bounding box (within the
            // searched window: pixels outside it are not labelled).
            let labeller = &self.labeller;
            let coverage = |x: u32, y: u32| -> Option<f64> {
                let own = labeller.region_at(x, y).unwrap_or(u32::MAX);
                let oreg = regions.get(own as usize);
                let mut w = match oreg {
                    // Another dot's pixels (a faint weak-only region weighs as background).
                    Some(o) if o.foreground && o.strong && own as usize != idx => return None,
                    Some(o) if !o.foreground && o.enclosing == Some(idx as u32) => 1.0,
                    _ => {
                        let v = raw[y as usize * iw + x as usize] as f64;
                        let c = match s.polarity {
                            Polarity::DarkOnLight => (light - v) / (light - dark),
                            Polarity::LightOnDark => (v - dark) / (light - dark),
                        };
                        c.clamp(0.0, 1.0)
                    }
                };
                if marker && own as usize == idx && w < 1.0 {
                    // Rim pixels of the hole belong to the filled disc.
                    let hole_next =
                        [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
                            .iter()
                            .any(|(dx, dy)| {
                                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                                nx >= 0
                                    && ny >= 0
                                    && labeller
                                        .region_at(nx as u32, ny as u32)
                                        .and_then(|q| regions.get(q as usize))
                                        .is_some_and(|q| q.enclosing == Some(idx as u32))
                            });
                    if hole_next {
                        w = 1.0;
                    }
                }
                Some(w)
            };
            // The box is grown (up to `max_pad_px`) while its border carries weight, so
            // that the centroid is a continuous function of the pixel values: a faint rim
            // pixel that crosses the threshold between two frames then moves no pixel
            // into or out of the sum. A box that reaches the searched window's border
            // makes the dot `clipped` (the tracker searches a larger window).
            let border_weighs = |b: &Window| {
                let rows = [b.y0, b.y1 - 1];
                let cols = [b.x0, b.x1 - 1];
                let weighs = |x: u32, y: u32| coverage(x, y).is_some_and(|w| w > 0.0);
                rows.iter().any(|&y| (b.x0..b.x1).any(|x| weighs(x, y)))
                    || cols.iter().any(|&x| (b.y0..b.y1).any(|y| weighs(x, y)))
            };
            let mut pad = s.pad_px;
            let mut bw = r.bbox.padded(pad, window);
            let mut padded_clipped = false;
            loop {
                let wanted = r.bbox.padded(pad, &full);
                if wanted != bw {
                    // Cut by the window (not by the image).
                    padded_clipped = true;
                    break;
                }
                if pad >= s.max_pad_px || !border_weighs(&bw) {
                    break;
                }
                pad += 1;
                bw = r.bbox.padded(pad, window);
            }
            let mut acc = [0.0f64; 6];
            for y in bw.y0..bw.y1 {
                for x in bw.x0..bw.x1 {
                    let Some(w) = coverage(x, y) else { continue };
                    if w > 0.0 {
                        let (fx, fy) = (x as f64, y as f64);
                        acc[0] += w;
                        acc[1] += w * fx;
                        acc[2] += w * fy;
                        acc[3] += w * fx * fx;
                        acc[4] += w * fx * fy;
                        acc[5] += w * fy * fy;
                    }
                }
            }
            if acc[0] <= 0.0 {
                continue;
            }
            let c = Vector2::new(acc[1] / acc[0], acc[2] / acc[0]);
            let cov = Matrix2::new(
                acc[3] / acc[0] - c.x * c.x + 1.0 / 12.0,
                acc[4] / acc[0] - c.x * c.y,
                acc[4] / acc[0] - c.x * c.y,
                acc[5] / acc[0] - c.y * c.y + 1.0 / 12.0,
            );
            let b = r.bbox;
            out.push(Dot {
                centre: c,
                area_px: acc[0],
                covariance: cov,
                marker,
                at_image_border: b.x0 == full.x0
                    || b.y0 == full.y0
                    || b.x1 == full.x1
                    || b.y1 == full.y1,
                clipped: r.touches_window || padded_clipped,
                bbox: (b.x0, b.y0, b.x1, b.y1),
            });
        }
    }

    /// Every dot of the whole image.
    pub fn detect_all(&mut self, image: &GrayImage) -> Vec<Dot> {
        let mut out = Vec::new();
        self.detect(image, &Window::full(image), &mut out);
        out
    }
}
