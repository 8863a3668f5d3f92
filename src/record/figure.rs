//! A small description of a figure (panels of 2D or 3D line plots) and its rendering
//! with plotters to SVG and PNG. The thesis' figures ([`super::plots`]) are built as
//! [`Figure`]s so that both files come from the same drawing code.
//!
//! Text uses DejaVu Sans, embedded (`assets/fonts/`, Bitstream Vera licence) and
//! registered with plotters at first use: no system font is needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

pub(crate) fn register_font() {
    REGISTER.call_once(|| {
        // The embedded file is a valid TrueType font; failure would be a build defect.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Style {
    Line,
    Dashed,
    /// Circles of this radius (px) at the points.
    Markers(u32),
    /// Crosses of this size (px) at the points.
    Crosses(u32),
    /// A polyline through the points plus vertical bars of ± these half-widths.
    ErrorBars(Vec<f64>),
}

/// One series of a 2D panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label; empty for none.
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    pub color: RGBColor,
}

impl Series {
    pub fn new(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        style: Style,
        color: RGBColor,
    ) -> Self {
        Self {
            label: label.into(),
            points,
            style,
            color,
        }
    }
}

/// A 2D panel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Fixed ranges; `None`: fitted to the data with a margin.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Image convention: y grows downwards (the v axis of an image).
    pub y_down: bool,
    /// Logarithmic y axis (values ≤ 0 are left out).
    pub y_log: bool,
    /// Text labels at data coordinates.
    pub texts: Vec<Label>,
}

/// A text at a data position.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    pub at: (f64, f64),
    pub text: String,
    pub color: RGBColor,
}

/// One series of a 3D panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series3 {
    pub label: String,
    pub points: Vec<(f64, f64, f64)>,
    /// Drawn as a line, or as markers when false.
    pub line: bool,
    pub color: RGBColor,
}

/// A coloured 3D line segment.
pub type Segment3 = ([(f64, f64, f64); 2], RGBColor);

/// A 3D panel (axes x, y, z of one frame, equal scale).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel3 {
    pub title: String,
    /// The axes' names, written at their ends.
    pub labels: [String; 3],
    pub series: Vec<Series3>,
    /// Line segments (camera triads), each with its colour.
    pub segments: Vec<Segment3>,
    /// Texts at 3D positions.
    pub texts: Vec<((f64, f64, f64), String, RGBColor)>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum PanelKind {
    Plot(Panel),
    Plot3(Panel3),
}

/// A figure: panels laid out in `columns` columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem: `<name>.svg`, `<name>.png`.
    pub name: String,
    pub title: String,
    pub panels: Vec<PanelKind>,
    pub columns: usize,
    /// Size of one panel (px).
    pub panel_size: (u32, u32),
}

/// Colours for many series (tab10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

impl Figure {
    fn size(&self) -> (u32, u32) {
        let cols = self.columns.max(1).min(self.panels.len().max(1));
        let rows = self.panels.len().div_ceil(cols).max(1);
        let title = if self.title.is_empty() { 0 } else { 40 };
        (
            self.panel_size.0 * cols as u32,
            self.panel_size.1 * rows as u32 + title,
        )
    }

    /// Write `dir/<name>.svg` and `dir/<name>.png`.
    pub fn write(&self, dir: &Path) -> std::io::Result<[PathBuf; 2]> {
        register_font();
        std::fs::create_dir_all(dir)?;
        let size = self.size();
        let svg = dir.join(format!("{}.svg", self.name));
        {
            let root = SVGBackend::new(&svg, size).into_drawing_area();
            self.draw(&root)
                .map_err(|e| std::io::Error::other(e.to_string()))?;
            root.present()
                .map_err(|e| std::io::Error::other(e.to_string()))?;
        }
        let png = dir.join(format!("{}.png", self.name));
        let mut buf = vec![0u8; size.0 as usize * size.1 as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
            self.draw(&root)
                .map_err(|e| std::io::Error::other(e.to_string()))?;
            root.present()
                .map_err(|e| std::io::Error::other(e.to_string()))?;
        }
        let img = image::RgbImage::from_raw(size.0, size.1, buf)
            .ok_or_else(|| std::io::Error::other("plot buffer size"))?;
        img.save(&png).map_err(std::io::Error::other)?;
        Ok([svg, png])
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let area = if self.title.is_empty() {
            root.clone()
        } else {
            root.titled(&self.title, ("sans-serif", 24))?
        };
        let cols = self.columns.max(1).min(self.panels.len().max(1));
        let rows = self.panels.len().div_ceil(cols).max(1);
        let cells = area.split_evenly((rows, cols));
        for (panel, cell) in self.panels.iter().zip(cells.iter()) {
            match panel {
                PanelKind::Plot(p) => draw_panel(cell, p)?,
                PanelKind::Plot3(p) => draw_panel3(cell, p)?,
            }
        }
        Ok(())
    }
}

/// Range of values with a 5 % margin (and a minimum width).
fn fit(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let w = (hi - lo).max(1e-9 * (1.0 + lo.abs().max(hi.abs())));
    (lo - 0.05 * w, hi + 0.05 * w)
}

/// A tick label without float noise: a tick within 1e-6 of the axis span of zero is
/// "0"; others with at most 4 decimals (or in exponent form for very small or large
/// magnitudes).
pub fn tick_label(v: f64, span: f64) -> String {
    let v = if v.abs() <= 1e-6 * span.abs() { 0.0 } else { v } + 0.0;
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e5) {
        format!("{v:.1e}")
    } else {
        // Round to 4 significant decimals of the span, then print the shortest form.
        let digits = (4.0 - span.abs().max(1e-300).log10().floor()).clamp(0.0, 12.0) as i32;
        let scale = 10f64.powi(digits);
        format!("{}", (v * scale).round() / scale + 0.0)
    }
}

/// A tick label of a log10 axis: `1e<k>` at integer exponents, nothing in between
/// (but for a span under one decade, where the value is written).
pub fn log_tick_label(exponent: f64, span: f64) -> String {
    let k = exponent.round();
    if (exponent - k).abs() < 1e-6 {
        format!("1e{}", k as i64)
    } else if span < 1.0 {
        let v = 10f64.powf(exponent);
        format!("{v:.2e}")
    } else {
        String::new()
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let bars = |s: &Series| match &s.style {
        Style::ErrorBars(h) => h.clone(),
        _ => vec![0.0; s.points.len()],
    };
    // A log axis is drawn as log10 of the values on a linear axis, labelled 1e<k>.
    let ty = |v: f64| {
        if p.y_log {
            if v > 0.0 {
                v.log10()
            } else {
                f64::NAN
            }
        } else {
            v
        }
    };
    let x = p
        .x_range
        .unwrap_or_else(|| fit(p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0))));
    let y = match p.y_range {
        Some((a, b)) => (ty(a), ty(b)),
        None => fit(p.series.iter().flat_map(|s| {
            let h = bars(s);
            s.points
                .iter()
                .zip(h)
                .flat_map(|(q, h)| [ty(q.1 - h), ty(q.1 + h)])
                .collect::<Vec<_>>()
        })),
    };
    // y down: plot −y and label the ticks with y.
    let sign = if p.y_down { -1.0 } else { 1.0 };
    let (y0, y1) = if p.y_down { (-y.1, -y.0) } else { y };
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x.0..x.1, y0..y1)?;
    let x_span = x.1 - x.0;
    let y_span = y.1 - y.0;
    let x_fmt = |v: &f64| tick_label(*v, x_span);
    let y_fmt = |v: &f64| {
        let v = v * sign;
        if p.y_log {
            log_tick_label(v, y_span)
        } else {
            tick_label(v, y_span)
        }
    };
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for l in &p.texts {
        let at = (l.at.0, sign * ty(l.at.1));
        if at.0.is_finite() && at.1.is_finite() {
            chart.draw_series(std::iter::once(Text::new(
                l.text.clone(),
                at,
                ("sans-serif", 14).into_font().color(&l.color),
            )))?;
        }
    }
    let mut any_label = false;
    for s in &p.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .map(|q| (q.0, sign * ty(q.1)))
            .filter(|q| q.0.is_finite() && q.1.is_finite())
            .collect();
        let color = s.color;
        let style = color.stroke_width(2);
        let anno = match &s.style {
            Style::Line => chart.draw_series(LineSeries::new(pts, style))?,
            Style::Dashed => chart.draw_series(DashedLineSeries::new(pts, 6, 4, style))?,
            Style::Markers(r) => chart.draw_series(
                pts.iter()
                    .map(|q| Circle::new(*q, *r as i32, color.stroke_width(2))),
            )?,
            Style::Crosses(r) => chart.draw_series(
                pts.iter()
                    .map(|q| Cross::new(*q, *r as i32, color.stroke_width(2))),
            )?,
            Style::ErrorBars(h) => {
                // Vertical bars of ±h with short caps (plotters' `errorbar` feature is off).
                let cap = 0.01 * (x.1 - x.0);
                chart.draw_series(s.points.iter().zip(h).flat_map(|(q, h)| {
                    let (lo, hi) = (sign * (q.1 - h), sign * (q.1 + h));
                    [
                        PathElement::new(vec![(q.0, lo), (q.0, hi)], color.stroke_width(2)),
                        PathElement::new(
                            vec![(q.0 - cap, lo), (q.0 + cap, lo)],
                            color.stroke_width(2),
                        ),
                        PathElement::new(
                            vec![(q.0 - cap, hi), (q.0 + cap, hi)],
                            color.stroke_width(2),
                        ),
                    ]
                }))?;
                chart.draw_series(LineSeries::new(pts, style))?
            }
        };
        if !s.label.is_empty() {
            any_label = true;
            anno.label(s.label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
    }
    Ok(())
}

fn draw_panel3<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel3,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let all = || p.series.iter().flat_map(|s| s.points.iter());
    // Equal scale on the three axes, so the path keeps its shape.
    let ranges = [
        fit(all().map(|q| q.0)),
        fit(all().map(|q| q.1)),
        fit(all().map(|q| q.2)),
    ];
    let half = ranges.iter().map(|r| 0.5 * (r.1 - r.0)).fold(0.0, f64::max);
    let c: Vec<f64> = ranges.iter().map(|r| 0.5 * (r.0 + r.1)).collect();
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 18))
        .margin(10)
        .build_cartesian_3d(
            (c[0] - half)..(c[0] + half),
            (c[1] - half)..(c[1] + half),
            (c[2] - half)..(c[2] + half),
        )?;
    chart.with_projection(|mut pb| {
        pb.yaw = 0.6;
        pb.pitch = 0.35;
        pb.scale = 0.85;
        pb.into_matrix()
    });
    chart
        .configure_axes()
        .label_style(("sans-serif", 12))
        .light_grid_style(RGBColor(230, 230, 230))
        .max_light_lines(3)
        .draw()?;
    let (lo, hi) = (
        [c[0] - half, c[1] - half, c[2] - half],
        [c[0] + half, c[1] + half, c[2] + half],
    );
    let axis_font = ("sans-serif", 15).into_font().color(&BLACK);
    for (i, name) in p.labels.iter().enumerate() {
        let mut at = lo;
        at[i] = hi[i];
        chart.draw_series(std::iter::once(Text::new(
            name.clone(),
            (at[0], at[1], at[2]),
            axis_font.clone(),
        )))?;
    }
    for (seg, color) in &p.segments {
        chart.draw_series(std::iter::once(PathElement::new(
            seg.to_vec(),
            color.stroke_width(2),
        )))?;
    }
    for (at, text, color) in &p.texts {
        chart.draw_series(std::iter::once(Text::new(
            text.clone(),
            *at,
            ("sans-serif", 14).into_font().color(color),
        )))?;
    }
    let mut any_label = false;
    for s in &p.series {
        let color = s.color;
        let pts: Vec<(f64, f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|q| q.0.is_finite() && q.1.is_finite() && q.2.is_finite())
            .collect();
        let anno = if s.line {
            chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?
        } else {
            chart.draw_series(pts.into_iter().map(|q| Circle::new(q, 4, color.filled())))?
        };
        if !s.label.is_empty() {
            any_label = true;
            anno.label(s.label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_is_written_as_svg_and_png_with_text() {
        let dir = std::env::temp_dir().join(format!("servocell-figure-{}", std::process::id()));
        let fig = Figure {
            name: "test".into(),
            title: "Title".into(),
            columns: 2,
            panel_size: (300, 200),
            panels: vec![
                PanelKind::Plot(Panel {
                    title: "sine".into(),
                    x_label: "t [s]".into(),
                    y_label: "y".into(),
                    y_down: true,
                    series: vec![Series::new(
                        "sin",
                        (0..50)
                            .map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin()))
                            .collect(),
                        Style::Line,
                        PALETTE[0],
                    )],
                    ..Panel::default()
                }),
                PanelKind::Plot3(Panel3 {
                    title: "helix".into(),
                    labels: ["x".into(), "y".into(), "z".into()],
                    series: vec![Series3 {
                        label: "path".into(),
                        points: (0..50)
                            .map(|i| {
                                let a = i as f64 * 0.2;
                                (a.cos(), a.sin(), a * 0.1)
                            })
                            .collect(),
                        line: true,
                        color: PALETTE[1],
                    }],
                    ..Panel3::default()
                }),
            ],
        };
        let [svg, png] = fig.write(&dir).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg") && text.contains("sine") && text.contains("Title"));
        let img = image::open(&png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (600, 240));
        // Not blank: some dark pixels (axes, text, lines).
        let dark = img
            .pixels()
            .filter(|p| p.0.iter().all(|&c| c < 100))
            .count();
        assert!(dark > 500, "{dark} dark pixels");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn ticks_carry_no_float_noise() {
        assert_eq!(tick_label(-5.6e-17, 0.02), "0");
        assert_eq!(tick_label(0.1 + 0.2, 1.0), "0.3");
        assert_eq!(tick_label(-0.004, 0.02), "-0.004");
        assert_eq!(tick_label(2e-4, 1e-3), "2.0e-4");
        assert_eq!(tick_label(250.0, 600.0), "250");
        assert_eq!(log_tick_label(-4.0, 8.0), "1e-4");
        assert_eq!(log_tick_label(2.0 + 1e-12, 8.0), "1e2");
        assert_eq!(log_tick_label(-3.5, 8.0), "");
    }
}
