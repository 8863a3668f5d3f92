//! Connected-component labelling of a thresholded image window (two passes over the
//! rows' runs with a union–find table): the foreground (dots) with 8-connectivity, the
//! background with 4-connectivity — the dual pair, so that every background component
//! that does not reach the window's border is a *hole* of exactly one foreground
//! component. Working on runs (maximal horizontal spans of one polarity) rather than
//! pixels, the union–find and the statistics cost per run, not per pixel: a run's
//! moments have closed forms.
//!
//! [`Labeller`] keeps its label and region buffers between calls: labelling a frame
//! allocates nothing once the buffers have grown to the largest window seen.

use image::GrayImage;

/// A rectangle of pixels `[x0, x1) × [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Window {
    /// The whole image.
    pub fn full(image: &GrayImage) -> Self {
        Self {
            x0: 0,
            y0: 0,
            x1: image.width(),
            y1: image.height(),
        }
    }

    /// The square of half-size `half` (pixels) around `(u, v)`, clipped to the image;
    /// `None` when nothing of it is inside.
    pub fn around(u: f64, v: f64, half: f64, width: u32, height: u32) -> Option<Self> {
        let clip = |a: f64, n: u32| a.round().clamp(0.0, n as f64) as u32;
        let w = Self {
            x0: clip(u - half, width),
            y0: clip(v - half, height),
            x1: clip(u + half + 1.0, width),
            y1: clip(v + half + 1.0, height),
        };
        (w.x1 > w.x0 && w.y1 > w.y0).then_some(w)
    }

    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }

    /// Whether `other` lies inside this window.
    pub fn contains(&self, other: &Window) -> bool {
        other.x0 >= self.x0 && other.y0 >= self.y0 && other.x1 <= self.x1 && other.y1 <= self.y1
    }

    /// This window grown by `pad` pixels on every side, clipped to `outer`.
    pub fn padded(&self, pad: u32, outer: &Window) -> Self {
        Self {
            x0: self.x0.saturating_sub(pad).max(outer.x0),
            y0: self.y0.saturating_sub(pad).max(outer.y0),
            x1: (self.x1 + pad).min(outer.x1),
            y1: (self.y1 + pad).min(outer.y1),
        }
    }
}

/// One connected component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// True for a foreground (dark, for dark dots) component.
    pub foreground: bool,
    /// Number of pixels.
    pub area: u32,
    /// Bounding box in image pixels.
    pub bbox: Window,
    /// The component reaches the border of the labelled window.
    pub touches_window: bool,
    /// Some pixel passes the strong threshold of [`Labeller::label_hysteresis`] (for
    /// [`Labeller::label`]: every foreground region).
    pub strong: bool,
    /// For a hole (a background component inside the window): its foreground region.
    pub enclosing: Option<u32>,
    /// For a foreground component: number of holes and their total area.
    pub holes: u32,
    pub hole_area: u32,
    /// Sums of `x, y, x², xy, y²` over the pixels (binary moments).
    pub moments: [f64; 5],
}

impl Region {
    /// A region of no pixels yet, with the bounding box `bbox` to grow from.
    fn empty(foreground: bool, bbox: Window) -> Self {
        Self {
            foreground,
            area: 0,
            bbox,
            touches_window: false,
            strong: false,
            enclosing: None,
            holes: 0,
            hole_area: 0,
            moments: [0.0; 5],
        }
    }
}

/// Which pixels are foreground.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Polarity {
    /// Dark dots on a light board: foreground is `≤ threshold`.
    #[default]
    DarkOnLight,
    /// Light dots on a dark board: foreground is `> threshold`.
    LightOnDark,
}

impl Polarity {
    #[inline]
    pub fn is_foreground(self, value: u8, threshold: u8) -> bool {
        match self {
            Polarity::DarkOnLight => value <= threshold,
            Polarity::LightOnDark => value > threshold,
        }
    }
}

const NONE: u32 = u32::MAX;

/// A maximal horizontal span `[a, b)` of one polarity in row `y` of the window.
#[derive(Debug, Clone, Copy)]
struct Run {
    y: u32,
    a: u32,
    b: u32,
    fg: bool,
    strong: bool,
}

/// Reusable labelling buffers.
#[derive(Debug, Default, Clone)]
pub struct Labeller {
    /// Region index of every pixel of the last window (row-major in the window).
    labels: Vec<u32>,
    runs: Vec<Run>,
    /// Union–find over the runs (a run's provisional label is its index).
    parent: Vec<u32>,
    /// For each background run: the foreground run left of it (`NONE` at the window's
    /// left border).
    left_of: Vec<u32>,
    remap: Vec<u32>,
    regions: Vec<Region>,
    window: Option<Window>,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    // The smaller label (the first run in raster order) stays the root.
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi as usize] = lo;
}

/// `Σ_{x=0}^{m} x²` (0 for `m < 0`).
fn sum_squares(m: i64) -> i64 {
    if m < 0 {
        0
    } else {
        m * (m + 1) * (2 * m + 1) / 6
    }
}

impl Labeller {
    pub fn new() -> Self {
        Self::default()
    }

    /// Label `window` of `image`, foreground by `polarity` and `threshold`. Returns the
    /// regions (foreground and background) in the raster order of their first pixels;
    /// [`Self::region_at`] gives each pixel's.
    pub fn label(
        &mut self,
        image: &GrayImage,
        window: &Window,
        threshold: u8,
        polarity: Polarity,
    ) -> &[Region] {
        self.label_hysteresis(image, window, threshold, threshold, polarity)
    }

    /// [`Self::label`] with two thresholds: the foreground is every pixel past `weak`,
    /// and [`Region::strong`] tells the regions holding a pixel past `strong` (a
    /// hysteresis threshold, as in Canny's edge linking: a dot imaged as a sliver
    /// thinner than a pixel, whose partly covered pixels fall short of the strong
    /// threshold here and there, stays one region).
    pub fn label_hysteresis(
        &mut self,
        image: &GrayImage,
        window: &Window,
        weak: u8,
        strong: u8,
        polarity: Polarity,
    ) -> &[Region] {
        let (w, h) = (window.width() as usize, window.height() as usize);
        let iw = image.width() as usize;
        let raw = image.as_raw();
        self.runs.clear();
        self.parent.clear();
        self.left_of.clear();
        self.regions.clear();
        self.labels.clear();
        self.window = Some(*window);
        if w == 0 || h == 0 {
            return &self.regions;
        }
        // Pass 1: the runs of every row, joined to the overlapping runs of the row above
        // (foreground: 8-connected, also diagonally; background: 4-connected).
        let mut prev = 0..0;
        for y in 0..h {
            let row = &raw[(y + window.y0 as usize) * iw + window.x0 as usize..][..w];
            let first = self.runs.len();
            let mut a = 0;
            let mut fg = polarity.is_foreground(row[0], weak);
            let mut run_strong = polarity.is_foreground(row[0], strong);
            // `x = w` (no pixel) closes the last run.
            for x in 1..=w {
                let v = row.get(x).copied();
                let f = v.is_some_and(|v| polarity.is_foreground(v, weak));
                if let Some(v) = v.filter(|_| f == fg) {
                    run_strong |= f && polarity.is_foreground(v, strong);
                    continue;
                }
                let i = self.runs.len() as u32;
                self.runs.push(Run {
                    y: y as u32,
                    a: a as u32,
                    b: x as u32,
                    fg,
                    strong: fg && run_strong,
                });
                run_strong = v.is_some_and(|v| polarity.is_foreground(v, strong));
                self.parent.push(i);
                self.left_of.push(if !fg && a > 0 { i - 1 } else { NONE });
                a = x;
                fg = f;
            }
            let current = first..self.runs.len();
            // Two pointers over the row above.
            let mut k = prev.start;
            for i in current.clone() {
                let r = self.runs[i];
                let reach = u32::from(r.fg);
                // Skip the runs above that end before this one can touch them.
                while k < prev.end && self.runs[k].b + reach <= r.a {
                    k += 1;
                }
                let mut j = k;
                while j < prev.end && self.runs[j].a < r.b + reach {
                    if self.runs[j].fg == r.fg {
                        union(&mut self.parent, i as u32, j as u32);
                    }
                    j += 1;
                }
            }
            prev = current;
        }
        // Pass 2: compact region indices (first run in raster order first), statistics
        // from each run's closed-form sums, and every pixel's region.
        self.labels.resize(w * h, NONE);
        self.remap.clear();
        self.remap.resize(self.runs.len(), NONE);
        for i in 0..self.runs.len() {
            let run = self.runs[i];
            let root = find(&mut self.parent, i as u32);
            let mut r = self.remap[root as usize];
            let (x0, x1, py) = (run.a + window.x0, run.b + window.x0, run.y + window.y0);
            if r == NONE {
                r = self.regions.len() as u32;
                self.remap[root as usize] = r;
                self.regions.push(Region::empty(
                    run.fg,
                    Window {
                        x0,
                        y0: py,
                        x1,
                        y1: py + 1,
                    },
                ));
            }
            let start = run.y as usize * w;
            self.labels[start + run.a as usize..start + run.b as usize].fill(r);
            let reg = &mut self.regions[r as usize];
            let n = run.b - run.a;
            reg.area += n;
            reg.strong |= run.strong;
            reg.bbox.x0 = reg.bbox.x0.min(x0);
            reg.bbox.x1 = reg.bbox.x1.max(x1);
            reg.bbox.y0 = reg.bbox.y0.min(py);
            reg.bbox.y1 = reg.bbox.y1.max(py + 1);
            if run.a == 0 || run.b as usize == w || run.y == 0 || run.y as usize + 1 == h {
                reg.touches_window = true;
            }
            // Exact integer sums over the run's pixels x ∈ [x0, x1) of row py.
            let (n, x0, x1, py) = (n as i64, x0 as i64, x1 as i64, py as i64);
            let sx = n * (x0 + x1 - 1) / 2;
            let sxx = sum_squares(x1 - 1) - sum_squares(x0 - 1);
            let m = &mut reg.moments;
            m[0] += sx as f64;
            m[1] += (n * py) as f64;
            m[2] += sxx as f64;
            m[3] += (sx * py) as f64;
            m[4] += (n * py * py) as f64;
        }
        // Holes: the root of a background component is its first run in raster order,
        // whose left neighbour belongs to the enclosing foreground component.
        for root in 0..self.runs.len() {
            let r = self.remap[root];
            if r == NONE || self.parent[root] != root as u32 {
                continue;
            }
            let reg = self.regions[r as usize];
            if reg.foreground || reg.touches_window {
                continue;
            }
            let left = self.left_of[root];
            if left == NONE {
                continue;
            }
            let outer = self.remap[find(&mut self.parent, left) as usize];
            self.regions[r as usize].enclosing = Some(outer);
            let o = &mut self.regions[outer as usize];
            o.holes += 1;
            o.hole_area += reg.area;
        }
        self.window = Some(*window);
        &self.regions
    }

    /// The regions of the last call to [`Self::label`].
    pub fn regions(&self) -> &[Region] {
        &self.regions
    }

    /// The region index of the image pixel `(x, y)` in the last labelled window.
    #[inline]
    pub fn region_at(&self, x: u32, y: u32) -> Option<u32> {
        let w = self.window?;
        if x < w.x0 || x >= w.x1 || y < w.y0 || y >= w.y1 {
            return None;
        }
        Some(self.labels[((y - w.y0) * w.width() + (x - w.x0)) as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(rows: &[&str]) -> GrayImage {
        let h = rows.len() as u32;
        let w = rows[0].len() as u32;
        GrayImage::from_fn(w, h, |x, y| {
            image::Luma([if rows[y as usize].as_bytes()[x as usize] == b'#' {
                0
            } else {
                255
            }])
        })
    }

    #[test]
    fn components_holes_and_connectivity() {
        let im = img(&[
            "..........",
            ".###...#..",
            ".#.#..#...",
            ".###.#....",
            "..........",
            "......##..",
            "......##..",
        ]);
        let mut l = Labeller::new();
        let regs = l
            .label(&im, &Window::full(&im), 128, Polarity::DarkOnLight)
            .to_vec();
        let fg: Vec<_> = regs.iter().filter(|r| r.foreground).collect();
        // The ring, the 8-connected diagonal and the square.
        assert_eq!(fg.len(), 3, "{fg:?}");
        let ring = fg.iter().find(|r| r.area == 8).unwrap();
        assert_eq!(ring.holes, 1);
        assert_eq!(ring.hole_area, 1);
        assert!(fg.iter().any(|r| r.area == 3 && r.holes == 0));
        assert!(fg
            .iter()
            .any(|r| r.area == 4 && r.bbox.x0 == 6 && r.bbox.y0 == 5));
        // Two background components: the outside and the hole.
        assert_eq!(regs.iter().filter(|r| !r.foreground).count(), 2);
        let hole = l.region_at(2, 2).unwrap();
        assert_eq!(regs[hole as usize].enclosing, l.region_at(1, 1));
    }

    /// Pixel-by-pixel flood fill, the definition the run labeller must reproduce:
    /// regions in the raster order of their first pixel, foreground 8-connected,
    /// background 4-connected, a hole enclosed by the region left of its first pixel.
    fn flood_fill(
        im: &GrayImage,
        win: &Window,
        threshold: u8,
        strong: u8,
    ) -> (Vec<Region>, Vec<u32>) {
        let (w, h) = (win.width() as i64, win.height() as i64);
        let fg = |x: i64, y: i64| {
            im.get_pixel((x + win.x0 as i64) as u32, (y + win.y0 as i64) as u32)[0] <= threshold
        };
        let mut labels = vec![NONE; (w * h) as usize];
        let mut regions: Vec<Region> = Vec::new();
        let mut firsts = Vec::new();
        for y0 in 0..h {
            for x0 in 0..w {
                if labels[(y0 * w + x0) as usize] != NONE {
                    continue;
                }
                let r = regions.len() as u32;
                let f = fg(x0, y0);
                let mut reg = Region::empty(
                    f,
                    Window {
                        x0: u32::MAX,
                        y0: u32::MAX,
                        x1: 0,
                        y1: 0,
                    },
                );
                let mut stack = vec![(x0, y0)];
                labels[(y0 * w + x0) as usize] = r;
                while let Some((x, y)) = stack.pop() {
                    let (px, py) = ((x + win.x0 as i64) as u32, (y + win.y0 as i64) as u32);
                    reg.area += 1;
                    reg.strong |= f && im.get_pixel(px, py)[0] <= strong;
                    reg.bbox.x0 = reg.bbox.x0.min(px);
                    reg.bbox.y0 = reg.bbox.y0.min(py);
                    reg.bbox.x1 = reg.bbox.x1.max(px + 1);
                    reg.bbox.y1 = reg.bbox.y1.max(py + 1);
                    reg.touches_window |= x == 0 || y == 0 || x + 1 == w || y + 1 == h;
                    let (fx, fy) = (px as f64, py as f64);
                    for (m, v) in reg
                        .moments
                        .iter_mut()
                        .zip([fx, fy, fx * fx, fx * fy, fy * fy])
                    {
                        *m += v;
                    }
                    for (dx, dy) in [
                        (-1, 0),
                        (1, 0),
                        (0, -1),
                        (0, 1),
                        (-1, -1),
                        (1, -1),
                        (-1, 1),
                        (1, 1),
                    ] {
                        if !f && dx != 0 && dy != 0 {
                            continue;
                        }
                        let (nx, ny) = (x + dx, y + dy);
                        if nx < 0 || ny < 0 || nx >= w || ny >= h {
                            continue;
                        }
                        let k = (ny * w + nx) as usize;
                        if labels[k] == NONE && fg(nx, ny) == f {
                            labels[k] = r;
                            stack.push((nx, ny));
                        }
                    }
                }
                regions.push(reg);
                firsts.push((x0, y0));
            }
        }
        for r in 0..regions.len() {
            let (x, y) = firsts[r];
            if regions[r].foreground || regions[r].touches_window || x == 0 {
                continue;
            }
            let outer = labels[(y * w + x - 1) as usize];
            regions[r].enclosing = Some(outer);
            let area = regions[r].area;
            regions[outer as usize].holes += 1;
            regions[outer as usize].hole_area += area;
        }
        (regions, labels)
    }

    proptest::proptest! {
        #[test]
        fn runs_label_as_the_pixel_flood_fill(
            w in 1u32..24,
            h in 1u32..24,
            density in 0.05f64..0.95,
            seed in 0u64..u64::MAX,
            win in (0u32..6, 0u32..6, 0u32..6, 0u32..6),
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            // Three levels: strong foreground, weak foreground, background.
            let im = GrayImage::from_fn(w, h, |_, _| {
                image::Luma([if rng.random_bool(density) {
                    if rng.random_bool(0.5) { 0 } else { 100 }
                } else {
                    255
                }])
            });
            let window = Window {
                x0: win.0.min(w - 1),
                y0: win.1.min(h - 1),
                x1: w - win.2.min(w - 1 - win.0.min(w - 1)),
                y1: h - win.3.min(h - 1 - win.1.min(h - 1)),
            };
            let mut l = Labeller::new();
            let regions = l
                .label_hysteresis(&im, &window, 128, 50, Polarity::DarkOnLight)
                .to_vec();
            let (expected, labels) = flood_fill(&im, &window, 128, 50);
            proptest::prop_assert_eq!(&regions, &expected);
            for y in window.y0..window.y1 {
                for x in window.x0..window.x1 {
                    let k = ((y - window.y0) * window.width() + x - window.x0) as usize;
                    proptest::prop_assert_eq!(l.region_at(x, y), Some(labels[k]));
                }
            }
        }
    }
}
