//! Pyramidal Lucas–Kanade tracking of corner features (thesis §4.1.1: "optical flow …
//! Lucas–Kanade"; Bouguet's pyramidal formulation): each feature's window in the
//! previous frame is matched in the next by Gauss–Newton steps on the brightness
//! difference, `G ν = Σ δI ∇I` with `G = Σ ∇I ∇Iᵀ` of the previous window, from the
//! coarsest level of an image pyramid to the finest, starting from a guess (the
//! planned image motion). A track is kept when it stays in the image, its window is
//! textured (the smaller eigenvalue of `G`), its final residual is small and tracking
//! back from it lands on the start (the forward–backward check) and it ends near its
//! guess.

use image::GrayImage;
use nalgebra::{Matrix2, Vector2};

/// One level of an image pyramid: grey levels as `f32`, row-major.
#[derive(Debug, Clone)]
pub struct Level {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl Level {
    fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// Bilinear value at `(x, y)` (pixel centres at integers); `None` outside.
    fn sample(&self, x: f64, y: f64) -> Option<f32> {
        if !(x >= 0.0 && y >= 0.0 && x <= (self.width - 1) as f64 && y <= (self.height - 1) as f64)
        {
            return None;
        }
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let a = self.at(x0, y0) + fx * (self.at(x1, y0) - self.at(x0, y0));
        let b = self.at(x0, y1) + fx * (self.at(x1, y1) - self.at(x0, y1));
        Some(a + fy * (b - a))
    }

    /// Bilinear value at `(x, y)` clamped into the level (its edge extended).
    fn sample_clamped(&self, x: f64, y: f64) -> f32 {
        let x = x.clamp(0.0, (self.width - 1) as f64);
        let y = y.clamp(0.0, (self.height - 1) as f64);
        self.sample(x, y).unwrap_or(0.0)
    }

    /// Bilinear value at `(x, y)`: on the finest level only inside it (`None` outside),
    /// on the coarser ones with the edge extended (a window near the border spans more
    /// of the image at a coarse level than the finest one needs).
    fn sample_at(&self, level: usize, x: f64, y: f64) -> Option<f32> {
        if level == 0 {
            self.sample(x, y)
        } else {
            Some(self.sample_clamped(x, y))
        }
    }

    /// The next level: smoothed by the binomial [1 4 6 4 1]/16 in both directions
    /// (edges clamped), then every second pixel (pixel `i` at the level's `2 i`).
    fn half(&self) -> Level {
        let (w, h) = (self.width, self.height);
        let k = [1.0f32, 4.0, 6.0, 4.0, 1.0];
        let mut rows = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut s = 0.0;
                for (t, kv) in k.iter().enumerate() {
                    let xx = (x as i64 + t as i64 - 2).clamp(0, w as i64 - 1) as usize;
                    s += kv * self.data[y * w + xx];
                }
                rows[y * w + x] = s / 16.0;
            }
        }
        let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
        let mut data = vec![0.0f32; nw * nh];
        for y in 0..nh {
            for x in 0..nw {
                let mut s = 0.0;
                for (t, kv) in k.iter().enumerate() {
                    let yy = (2 * y as i64 + t as i64 - 2).clamp(0, h as i64 - 1) as usize;
                    s += kv * rows[yy * w + 2 * x];
                }
                data[y * nw + x] = s / 16.0;
            }
        }
        Level {
            width: nw,
            height: nh,
            data,
        }
    }
}

/// An image pyramid, level 0 the image.
#[derive(Debug, Clone)]
pub struct Pyramid {
    pub levels: Vec<Level>,
}

impl Pyramid {
    /// `levels` levels (at least 1; fewer when the image gets smaller than 16 px).
    pub fn new(image: &GrayImage, levels: usize) -> Pyramid {
        let base = Level {
            width: image.width() as usize,
            height: image.height() as usize,
            data: image.as_raw().iter().map(|&v| v as f32).collect(),
        };
        let mut all = vec![base];
        while all.len() < levels.max(1) {
            let last = all.last().expect("one level");
            if last.width < 32 || last.height < 32 {
                break;
            }
            all.push(last.half());
        }
        Pyramid { levels: all }
    }
}

/// How features are tracked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KltSettings {
    /// Half size of the window (px): a `2 h + 1` square.
    pub half_window: i32,
    /// Pyramid levels.
    pub levels: usize,
    /// Gauss–Newton steps per level at most.
    pub iterations: usize,
    /// A level stops when its step is shorter (px).
    pub epsilon_px: f64,
    /// The smallest eigenvalue of `G / window area` of a trackable window (levels²/px²).
    pub min_eigenvalue: f64,
    /// The largest mean absolute brightness difference of a kept track (grey levels).
    pub max_residual: f64,
    /// The farthest tracking back may land from the start (px).
    pub max_forward_backward_px: f64,
    /// The farthest a track may end from its guess (px): the planned image motion
    /// seeds it, so a track far from it has slid onto a look-alike.
    pub max_correction_px: f64,
}

impl Default for KltSettings {
    fn default() -> Self {
        KltSettings {
            half_window: 7,
            levels: 3,
            iterations: 20,
            epsilon_px: 0.01,
            min_eigenvalue: 1.0,
            max_residual: 12.0,
            max_forward_backward_px: 0.3,
            max_correction_px: 8.0,
        }
    }
}

/// Why a feature was not tracked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KltLoss {
    /// Its window left the image.
    OutOfView,
    /// Its window has no texture to track (the smaller eigenvalue of `G`).
    Untextured(f64),
    /// The windows differ too much after tracking (mean |δI|, levels): occluded,
    /// changed by a highlight, or mistracked.
    Residual(f64),
    /// Tracking back landed this far (px) from the start.
    ForwardBackward(f64),
    /// The track ended this far (px) from its guess.
    Strayed(f64),
}

impl std::fmt::Display for KltLoss {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            KltLoss::OutOfView => write!(f, "its window left the image"),
            KltLoss::Untextured(e) => write!(f, "its window is untextured (λ_min {e:.2})"),
            KltLoss::Residual(r) => write!(f, "tracking residual {r:.1} grey levels"),
            KltLoss::ForwardBackward(d) => write!(f, "forward–backward error {d:.2} px"),
            KltLoss::Strayed(d) => write!(f, "it ended {d:.1} px from its prediction"),
        }
    }
}

/// A tracked feature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KltTrack {
    /// In the next frame (px).
    pub position: Vector2<f64>,
    /// Mean absolute brightness difference of the windows (grey levels).
    pub residual: f64,
    /// Distance from the start of tracking back (px).
    pub forward_backward_px: f64,
}

/// Track the feature at `from` of `prev` into `next`, starting from the guess `guess`
/// (its expected position in `next`), with the forward–backward check.
pub fn track(
    prev: &Pyramid,
    next: &Pyramid,
    from: Vector2<f64>,
    guess: Vector2<f64>,
    s: &KltSettings,
) -> Result<KltTrack, KltLoss> {
    let (to, residual) = track_one_way(prev, next, from, guess, s)?;
    let strayed = (to - guess).norm();
    if strayed > s.max_correction_px {
        return Err(KltLoss::Strayed(strayed));
    }
    if residual > s.max_residual {
        return Err(KltLoss::Residual(residual));
    }
    let (back, _) = track_one_way(next, prev, to, from, s)?;
    let fb = (back - from).norm();
    if fb > s.max_forward_backward_px {
        return Err(KltLoss::ForwardBackward(fb));
    }
    Ok(KltTrack {
        position: to,
        residual,
        forward_backward_px: fb,
    })
}

/// Pyramidal Lucas–Kanade from `prev` at `from` into `next` (guess `guess`): the
/// position and the final mean absolute residual.
fn track_one_way(
    prev: &Pyramid,
    next: &Pyramid,
    from: Vector2<f64>,
    guess: Vector2<f64>,
    s: &KltSettings,
) -> Result<(Vector2<f64>, f64), KltLoss> {
    let top = prev.levels.len().min(next.levels.len());
    let h = s.half_window;
    let area = ((2 * h + 1) * (2 * h + 1)) as f64;
    let n = (2 * h + 1) as usize;
    let mut template = vec![0.0f32; n * n];
    let mut grads = vec![[0.0f32; 2]; n * n];
    // The displacement, in the current level's pixels.
    let mut d = (guess - from) / (1u32 << (top - 1)) as f64;
    let mut residual = 0.0;
    for level in (0..top).rev() {
        let scale = (1u32 << level) as f64;
        let (li, lj) = (&prev.levels[level], &next.levels[level]);
        let p = from / scale;
        // The previous window, its gradients (central differences of the bilinear
        // image) and G.
        let mut g = Matrix2::zeros();
        for (k, (dy, dx)) in (-h..=h)
            .flat_map(|dy| (-h..=h).map(move |dx| (dy, dx)))
            .enumerate()
        {
            let (x, y) = (p.x + dx as f64, p.y + dy as f64);
            let at = |x, y| li.sample_at(level, x, y).ok_or(KltLoss::OutOfView);
            let v = at(x, y)?;
            let gx = 0.5 * (at(x + 1.0, y)? - at(x - 1.0, y)?);
            let gy = 0.5 * (at(x, y + 1.0)? - at(x, y - 1.0)?);
            template[k] = v;
            grads[k] = [gx, gy];
            let gv = Vector2::new(gx as f64, gy as f64);
            g += gv * gv.transpose();
        }
        let tr = g.trace() / area;
        let det = g.determinant() / (area * area);
        let lambda_min = 0.5 * tr - (0.25 * tr * tr - det).max(0.0).sqrt();
        if lambda_min < s.min_eigenvalue {
            return Err(KltLoss::Untextured(lambda_min));
        }
        let g_inv = g.try_inverse().ok_or(KltLoss::Untextured(lambda_min))?;
        for _ in 0..s.iterations {
            let q = p + d;
            let mut b = Vector2::zeros();
            let mut abs = 0.0;
            for (k, (dy, dx)) in (-h..=h)
                .flat_map(|dy| (-h..=h).map(move |dx| (dy, dx)))
                .enumerate()
            {
                let j = lj
                    .sample_at(level, q.x + dx as f64, q.y + dy as f64)
                    .ok_or(KltLoss::OutOfView)?;
                let diff = (template[k] - j) as f64;
                abs += diff.abs();
                b += Vector2::new(grads[k][0] as f64, grads[k][1] as f64) * diff;
            }
            residual = abs / area;
            let step = g_inv * b;
            d += step;
            if step.norm() < s.epsilon_px {
                break;
            }
        }
        if level > 0 {
            d *= 2.0;
        }
    }
    let to = from + d;
    let l0 = &next.levels[0];
    let m = h as f64;
    if !(to.x >= m
        && to.y >= m
        && to.x <= l0.width as f64 - 1.0 - m
        && to.y <= l0.height as f64 - 1.0 - m)
    {
        return Err(KltLoss::OutOfView);
    }
    Ok((to, residual))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth textured image, its value an analytic function of the position.
    fn pattern(shift: Vector2<f64>) -> GrayImage {
        GrayImage::from_fn(320, 240, |x, y| {
            let (u, v) = (x as f64 - shift.x, y as f64 - shift.y);
            let f = 128.0
                + 50.0 * (u / 9.0).sin() * (v / 7.0).cos()
                + 30.0 * ((u + 2.0 * v) / 13.0).sin()
                + 20.0 * ((u * v) / 900.0).cos();
            image::Luma([f.round().clamp(0.0, 255.0) as u8])
        })
    }

    #[test]
    fn a_subpixel_shift_is_recovered() {
        let shift = Vector2::new(3.37, -2.71);
        let (a, b) = (
            Pyramid::new(&pattern(Vector2::zeros()), 3),
            Pyramid::new(&pattern(shift), 3),
        );
        let s = KltSettings::default();
        for p in [
            [80.0, 60.0],
            [160.0, 120.0],
            [240.0, 170.0],
            [100.5, 180.25],
        ] {
            let from = Vector2::from(p);
            let t = track(&a, &b, from, from, &s).expect("tracked");
            let e = (t.position - from - shift).norm();
            assert!(e < 0.05, "{p:?}: {e:.3} px off");
        }
    }

    #[test]
    fn a_window_leaving_the_image_or_untextured_is_lost_with_its_reason() {
        let img = pattern(Vector2::zeros());
        let (a, b) = (Pyramid::new(&img, 3), Pyramid::new(&img, 3));
        let s = KltSettings::default();
        assert_eq!(
            track(
                &a,
                &b,
                Vector2::new(3.0, 100.0),
                Vector2::new(3.0, 100.0),
                &s
            ),
            Err(KltLoss::OutOfView)
        );
        let flat = Pyramid::new(&GrayImage::from_pixel(320, 240, image::Luma([100])), 3);
        assert!(matches!(
            track(
                &flat,
                &flat,
                Vector2::new(100.0, 100.0),
                Vector2::new(100.0, 100.0),
                &s
            ),
            Err(KltLoss::Untextured(_))
        ));
    }

    #[test]
    fn a_changed_window_is_lost_by_its_residual_or_the_check() {
        let a = Pyramid::new(&pattern(Vector2::zeros()), 3);
        let mut other = pattern(Vector2::zeros());
        // An occluder: a flat disc over the feature in the next frame.
        for (x, y, p) in other.enumerate_pixels_mut() {
            if (x as f64 - 160.0).powi(2) + (y as f64 - 120.0).powi(2) < 100.0 {
                p.0[0] = 250;
            }
        }
        let b = Pyramid::new(&other, 3);
        let from = Vector2::new(160.0, 120.0);
        let r = track(&a, &b, from, from, &KltSettings::default());
        assert!(
            matches!(
                r,
                Err(KltLoss::Residual(_) | KltLoss::ForwardBackward(_) | KltLoss::Strayed(_))
            ),
            "{r:?}"
        );
    }
}
