//! One-shot detection of a whole image, as `servocell detect` prints it: every dot
//! with its centroid and rim ellipse, the markers, and the dots' labelling order.

use image::{GrayImage, RgbImage};
use nalgebra::Vector2;
use serde::Serialize;

use super::colour::{mark_colour_markers, MIN_MARKER_EXCESS};
use super::correspondence::convex_hull;
use super::dots::{Dot, DotDetector, DotSettings};
use super::edges::{rim_points, RimSearch};
use super::robust_fit::{fit_ellipse_robust, RobustFit};
use crate::geometry::conic::{Conic, Ellipse};

/// What the image is expected to show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetKind {
    /// Dots on a plane, one of them a ring marker.
    Planar,
    /// The solid of revolution as the renderer draws it: the two circles and `p_r`
    /// ([`super::coaxial_rims`]).
    Coaxial,
}

/// One circle of a coaxial target: its ellipse, its conic `C` of (2.6) and how many
/// edge points it was fitted to.
#[derive(Debug, Clone, Serialize)]
pub struct DetectedCircle {
    pub ellipse: Option<Ellipse>,
    pub conic: [[f64; 3]; 3],
    pub edge_points: usize,
}

/// The coaxial target's measurement ([`super::coaxial_rims::CoaxialRims`]).
#[derive(Debug, Clone, Serialize)]
pub struct CoaxialDetection {
    /// The circle on the lid (the higher one).
    pub upper: DetectedCircle,
    /// The circle above the lip (the lower one, its arc facing the camera).
    pub lower: DetectedCircle,
    /// `p_r` on the upper circle.
    pub reference: Vector2<f64>,
}

/// One detected dot, with its rim ellipse when enough rim points were found.
#[derive(Debug, Clone, Serialize)]
pub struct DetectedDot {
    pub centre: Vector2<f64>,
    pub area_px: f64,
    pub radius_px: f64,
    pub marker: bool,
    pub at_image_border: bool,
    /// Robust direct fit on the sub-pixel rim points.
    pub ellipse: Option<Ellipse>,
    /// The conic matrix `C` of (2.6) of `ellipse`, row-major.
    pub conic: Option<[[f64; 3]; 3]>,
    pub rim_points: usize,
}

/// The result of [`detect_image`].
#[derive(Debug, Clone, Serialize)]
pub struct Detection {
    pub target: TargetKind,
    pub width: u32,
    pub height: u32,
    /// Otsu threshold of the whole image.
    pub threshold: Option<u8>,
    pub dots: Vec<DetectedDot>,
    /// Planar: indices into `dots` in labelling order (the convex hull from the marker,
    /// with positive orientation in (u, v) (clockwise on screen, v pointing down), then an interior dot), when exactly one marker is seen.
    pub order: Option<Vec<usize>>,
    /// Coaxial: the two circles and `p_r`.
    pub coaxial: Option<CoaxialDetection>,
    /// Why `order` (planar) or `rims` (coaxial) is missing.
    pub note: Option<String>,
}

fn fit_rim(image: &GrayImage, dot: &Dot) -> (Option<Conic>, usize) {
    let guess = dot.moment_ellipse();
    let mut pts = Vec::new();
    let rays = ((guess.semi_major * 4.0) as usize).clamp(16, 256);
    rim_points(
        image,
        &guess,
        &RimSearch {
            rays,
            ..Default::default()
        },
        &mut pts,
    );
    let n = pts.len();
    let fit = (n >= 6)
        .then(|| {
            fit_ellipse_robust(
                &pts,
                &RobustFit {
                    inlier_px: 0.5,
                    ..Default::default()
                },
            )
            .ok()
        })
        .flatten()
        .map(|r| r.conic);
    (fit, n)
}

/// `servocell detect`: [`detect_image`] on an image file (PNG), its grey levels the
/// Rec. 709 luminance; a colour image's marker is told by its colour.
pub fn detect_file(
    path: &std::path::Path,
    target: TargetKind,
    settings: DotSettings,
) -> Result<Detection, image::ImageError> {
    let rgb = image::open(path)?.to_rgb8();
    let mut grey = GrayImage::new(rgb.width(), rgb.height());
    super::colour::luminance(&rgb, &mut grey);
    let colour = super::colour::has_colour(&rgb, 2).then_some(&rgb);
    Ok(detect_image(&grey, colour, target, settings))
}

/// The images `servocell detect` is given: each argument a PNG file, or a folder
/// whose `*.png` files (by name) are taken. An argument that does not exist, or a
/// folder without a PNG, is an error naming it.
pub fn image_list(args: &[std::path::PathBuf]) -> Result<Vec<std::path::PathBuf>, String> {
    let mut out = Vec::new();
    for a in args {
        if a.is_dir() {
            let entries =
                std::fs::read_dir(a).map_err(|e| format!("{}: cannot list: {e}", a.display()))?;
            let mut pngs: Vec<std::path::PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.is_file() && p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png"))
                })
                .collect();
            if pngs.is_empty() {
                return Err(format!("{}: the folder has no PNG image", a.display()));
            }
            pngs.sort();
            out.extend(pngs);
        } else if a.exists() {
            out.push(a.clone());
        } else {
            return Err(format!("{}: no such file or folder", a.display()));
        }
    }
    if out.is_empty() {
        return Err("no image given".to_owned());
    }
    Ok(out)
}

/// One image of a batch: its detection (or why it failed) and the time it took.
#[derive(Debug, Clone, Serialize)]
pub struct BatchItem {
    pub image: std::path::PathBuf,
    /// Wall time to read and measure the image (ms).
    pub time_ms: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detection: Option<Detection>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// [`detect_file`] on each of `images` in turn (one process, one detector set-up);
/// an image that cannot be read gives an item with its `error`, the others are still
/// measured.
pub fn detect_files<'a>(
    images: &'a [std::path::PathBuf],
    target: TargetKind,
    settings: DotSettings,
) -> impl Iterator<Item = BatchItem> + 'a {
    images.iter().map(move |path| {
        let start = std::time::Instant::now();
        let r = detect_file(path, target, settings);
        let time_ms = start.elapsed().as_secs_f64() * 1e3;
        let (detection, error) = match r {
            Ok(d) => (Some(d), None),
            Err(e) => (
                None,
                Some(format!("{}: cannot read the image: {e}", path.display())),
            ),
        };
        BatchItem {
            image: path.clone(),
            time_ms,
            detection,
            error,
        }
    })
}

/// Detect every dot of `image` and fit its rim. With `colour` (the same image in
/// colour, when it has any), planar markers are told by their colour
/// ([`super::colour`]) instead of their hole.
pub fn detect_image(
    image: &GrayImage,
    colour: Option<&RgbImage>,
    target: TargetKind,
    settings: DotSettings,
) -> Detection {
    let mut detector = DotDetector::new(settings);
    let mut dots = Vec::new();
    let levels = detector.detect(image, &super::Window::full(image), &mut dots);
    if let (Some(rgb), Some(l), TargetKind::Planar) = (colour, &levels, target) {
        mark_colour_markers(rgb, image, l, &mut dots, MIN_MARKER_EXCESS, settings.pad_px);
    }
    let detected: Vec<DetectedDot> = dots
        .iter()
        .map(|d| {
            let (conic, n) = fit_rim(image, d);
            DetectedDot {
                centre: d.centre,
                area_px: d.area_px,
                radius_px: d.radius_px(),
                marker: d.marker,
                at_image_border: d.at_image_border,
                ellipse: conic.and_then(|c| c.ellipse()),
                conic: conic.map(|c| std::array::from_fn(|i| std::array::from_fn(|j| c.0[(i, j)]))),
                rim_points: n,
            }
        })
        .collect();
    let mut out = Detection {
        target,
        width: image.width(),
        height: image.height(),
        threshold: levels.map(|l| l.threshold),
        dots: detected,
        order: None,
        coaxial: None,
        note: None,
    };
    match target {
        TargetKind::Planar => {
            let markers: Vec<usize> = (0..dots.len()).filter(|&i| dots[i].marker).collect();
            if markers.len() != 1 {
                out.note = Some(format!(
                    "no labelling order: {} marker dots ({}) found, the rule needs exactly one",
                    markers.len(),
                    if colour.is_some() {
                        "coloured"
                    } else {
                        "rings"
                    }
                ));
            } else {
                let c: Vec<_> = dots.iter().map(|d| d.centre).collect();
                let mut hull = convex_hull(&c);
                let k = hull.iter().position(|&i| i == markers[0]);
                match k {
                    Some(k) => {
                        hull.rotate_left(k);
                        let rest: Vec<usize> =
                            (0..dots.len()).filter(|i| !hull.contains(i)).collect();
                        hull.extend(rest);
                        out.order = Some(hull);
                    }
                    None => out.note = Some("the marker is not on the convex hull".into()),
                }
            }
        }
        TargetKind::Coaxial => {
            let circle = |arc: &super::coaxial_rims::RimArc| DetectedCircle {
                ellipse: arc.conic.ellipse(),
                conic: std::array::from_fn(|i| std::array::from_fn(|j| arc.conic.0[(i, j)])),
                edge_points: arc.points.len(),
            };
            match super::coaxial_rims::CoaxialRimDetector::default().detect(image) {
                Ok(r) => {
                    out.coaxial = Some(CoaxialDetection {
                        upper: circle(&r.upper),
                        lower: circle(&r.lower),
                        reference: r.reference,
                    })
                }
                Err(e) => out.note = Some(format!("no coaxial target: {e}")),
            }
        }
    }
    out
}

impl Detection {
    /// A human-readable table of the detection.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}×{} image, threshold {}, {} dots",
            self.width,
            self.height,
            self.threshold.map_or("-".into(), |t| t.to_string()),
            self.dots.len()
        );
        let _ = writeln!(
            s,
            "{:>3} {:>10} {:>10} {:>9} {:>7}  {:<6} ellipse (centre u, v; semi-axes; angle°)",
            "#", "u px", "v px", "area px²", "r px", "kind"
        );
        for (i, d) in self.dots.iter().enumerate() {
            let kind = match (d.marker, d.at_image_border) {
                (_, true) => "cut",
                (true, _) => "marker",
                _ => "dot",
            };
            let e = d.ellipse.map_or("-".into(), |e| {
                format!(
                    "{:.3}, {:.3}; {:.3}, {:.3}; {:.2} ({} rim pts)",
                    e.centre.x,
                    e.centre.y,
                    e.semi_major,
                    e.semi_minor,
                    e.angle.to_degrees(),
                    d.rim_points
                )
            });
            let _ = writeln!(
                s,
                "{i:>3} {:>10.3} {:>10.3} {:>9.1} {:>7.2}  {kind:<6} {e}",
                d.centre.x, d.centre.y, d.area_px, d.radius_px
            );
        }
        if let Some(o) = &self.order {
            let _ = writeln!(s, "labelling order (marker first): {o:?}");
        }
        if let Some(c) = &self.coaxial {
            for (name, d) in [("upper", &c.upper), ("lower", &c.lower)] {
                let e = d.ellipse.map_or("-".into(), |e| {
                    format!(
                        "{:.3}, {:.3}; {:.3}, {:.3}; {:.2}",
                        e.centre.x,
                        e.centre.y,
                        e.semi_major,
                        e.semi_minor,
                        e.angle.to_degrees()
                    )
                });
                let _ = writeln!(s, "{name} circle: {e} ({} edge points)", d.edge_points);
            }
            let _ = writeln!(
                s,
                "reference point p_r: {:.3}, {:.3}",
                c.reference.x, c.reference.y
            );
        }
        if let Some(n) = &self.note {
            let _ = writeln!(s, "note: {n}");
        }
        s.trim_end().to_string()
    }
}
