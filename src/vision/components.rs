//! Connected-component labelling of a thresholded image window (two passes with a
//! union–find table): the foreground (dots) with 8-connectivity, the background with
//! 4-connectivity — the dual pair, so that every background component that does not
//! reach the window's border is a *hole* of exactly one foreground component.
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
    /// For a hole (a background component inside the window): its foreground region.
    pub enclosing: Option<u32>,
    /// For a foreground component: number of holes and their total area.
    pub holes: u32,
    pub hole_area: u32,
    /// Sums of `x, y, x², xy, y²` over the pixels (binary moments).
    pub moments: [f64; 5],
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

/// Reusable labelling buffers.
#[derive(Debug, Default, Clone)]
pub struct Labeller {
    /// Region index of every pixel of the last window (row-major in the window).
    labels: Vec<u32>,
    parent: Vec<u32>,
    /// For each provisional background label: the provisional label of the foreground
    /// pixel left of its first pixel (`NONE` at the window's left border).
    left_of: Vec<u32>,
    remap: Vec<u32>,
    regions: Vec<Region>,
    window: Option<Window>,
    row_fg: Vec<bool>,
    prev_fg: Vec<bool>,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

fn union(parent: &mut [u32], a: u32, b: u32) -> u32 {
    let (ra, rb) = (find(parent, a), find(parent, b));
    // The smaller label (the first pixel in raster order) stays the root.
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi as usize] = lo;
    lo
}

impl Labeller {
    pub fn new() -> Self {
        Self::default()
    }

    /// Label `window` of `image`, foreground by `polarity` and `threshold`. Returns the
    /// regions (foreground and background); [`Self::region_at`] gives each pixel's.
    pub fn label(
        &mut self,
        image: &GrayImage,
        window: &Window,
        threshold: u8,
        polarity: Polarity,
    ) -> &[Region] {
        let (w, h) = (window.width() as usize, window.height() as usize);
        let iw = image.width() as usize;
        let raw = image.as_raw();
        self.labels.clear();
        self.labels.resize(w * h, NONE);
        self.parent.clear();
        self.left_of.clear();
        let fg = |x: usize, y: usize| {
            polarity.is_foreground(
                raw[(y + window.y0 as usize) * iw + x + window.x0 as usize],
                threshold,
            )
        };
        // Pass 1: provisional labels; foreground 8-connected, background 4-connected.
        let mut row_fg = std::mem::take(&mut self.row_fg);
        let mut prev_fg = std::mem::take(&mut self.prev_fg);
        row_fg.clear();
        row_fg.resize(w, false);
        prev_fg.clear();
        prev_fg.resize(w, false);
        for y in 0..h {
            for (x, f) in row_fg.iter_mut().enumerate() {
                *f = fg(x, y);
            }
            for x in 0..w {
                let f = row_fg[x];
                let mut label = NONE;
                let mut join = |l: u32, parent: &mut Vec<u32>| {
                    label = if label == NONE {
                        find(parent, l)
                    } else {
                        union(parent, label, l)
                    };
                };
                if x > 0 && row_fg[x - 1] == f {
                    join(self.labels[y * w + x - 1], &mut self.parent);
                }
                if y > 0 {
                    if prev_fg[x] == f {
                        join(self.labels[(y - 1) * w + x], &mut self.parent);
                    }
                    if f {
                        if x > 0 && prev_fg[x - 1] {
                            join(self.labels[(y - 1) * w + x - 1], &mut self.parent);
                        }
                        if x + 1 < w && prev_fg[x + 1] {
                            join(self.labels[(y - 1) * w + x + 1], &mut self.parent);
                        }
                    }
                }
                if label == NONE {
                    label = self.parent.len() as u32;
                    self.parent.push(label);
                    self.left_of.push(if !f && x > 0 {
                        self.labels[y * w + x - 1]
                    } else {
                        NONE
                    });
                }
                self.labels[y * w + x] = label;
            }
            std::mem::swap(&mut row_fg, &mut prev_fg);
        }
        self.row_fg = row_fg;
        self.prev_fg = prev_fg;
        // Pass 2: compact region indices and statistics.
        self.remap.clear();
        self.remap.resize(self.parent.len(), NONE);
        self.regions.clear();
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let root = find(&mut self.parent, self.labels[i]);
                let mut r = self.remap[root as usize];
                if r == NONE {
                    r = self.regions.len() as u32;
                    self.remap[root as usize] = r;
                    let (px, py) = (x as u32 + window.x0, y as u32 + window.y0);
                    self.regions.push(Region {
                        foreground: fg(x, y),
                        area: 0,
                        bbox: Window {
                            x0: px,
                            y0: py,
                            x1: px + 1,
                            y1: py + 1,
                        },
                        touches_window: false,
                        enclosing: None,
                        holes: 0,
                        hole_area: 0,
                        moments: [0.0; 5],
                    });
                }
                self.labels[i] = r;
                let reg = &mut self.regions[r as usize];
                let (px, py) = (x as u32 + window.x0, y as u32 + window.y0);
                reg.area += 1;
                reg.bbox.x0 = reg.bbox.x0.min(px);
                reg.bbox.x1 = reg.bbox.x1.max(px + 1);
                reg.bbox.y0 = reg.bbox.y0.min(py);
                reg.bbox.y1 = reg.bbox.y1.max(py + 1);
                if x == 0 || y == 0 || x + 1 == w || y + 1 == h {
                    reg.touches_window = true;
                }
                let (fx, fy) = (px as f64, py as f64);
                let m = &mut reg.moments;
                m[0] += fx;
                m[1] += fy;
                m[2] += fx * fx;
                m[3] += fx * fy;
                m[4] += fy * fy;
            }
        }
        // Holes: the root of a background component is its first pixel in raster
        // order, whose left neighbour belongs to the enclosing foreground component.
        for root in 0..self.parent.len() {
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
}
