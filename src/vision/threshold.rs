//! Otsu's threshold (IEEE SMC 1979) on the grey-level histogram of an image window:
//! the level that maximizes the between-class variance. Computed per search window,
//! it adapts to the local lighting, so a global change of illumination or a gradient
//! across the board does not move the dot boundaries.

use image::GrayImage;

use super::components::Window;

/// The two classes that Otsu's threshold separates, with each class' histogram mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Levels {
    /// Pixels `≤ threshold` are the dark class.
    pub threshold: u8,
    /// The dark class's level: its 1st percentile (see [`otsu`]).
    pub dark: u8,
    /// The most frequent level of the light class.
    pub light: u8,
}

impl Levels {
    /// `light − dark`, the contrast of the two classes.
    pub fn contrast(&self) -> u8 {
        self.light.saturating_sub(self.dark)
    }
}

/// The grey-level histogram of `window` in `image`.
pub fn histogram(image: &GrayImage, window: &Window) -> [u32; 256] {
    let mut h = [0u32; 256];
    let w = image.width() as usize;
    let raw = image.as_raw();
    for y in window.y0..window.y1 {
        let row = &raw[y as usize * w..];
        for &v in &row[window.x0 as usize..window.x1 as usize] {
            h[v as usize] += 1;
        }
    }
    h
}

/// Otsu's threshold of a histogram, with the levels of both classes (the light class's
/// mode, the dark class's 1st percentile). `None` for an
/// empty or single-level histogram (nothing to separate).
pub fn otsu(hist: &[u32; 256]) -> Option<Levels> {
    let total: f64 = hist.iter().map(|&c| c as f64).sum();
    if total == 0.0 {
        return None;
    }
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    let (mut w0, mut sum0) = (0.0, 0.0);
    let mut best: Option<(f64, usize)> = None;
    for (t, &c) in hist.iter().enumerate().take(255) {
        w0 += c as f64;
        sum0 += t as f64 * c as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let d = sum0 / w0 - (sum_all - sum0) / w1;
        let between = w0 * w1 * d * d;
        if best.is_none_or(|(b, _)| between > b) {
            best = Some((between, t));
        }
    }
    let (_, t) = best?;
    let mode = |r: std::ops::Range<usize>| r.max_by_key(|&i| (hist[i], std::cmp::Reverse(i)));
    // The dark level is the 1st percentile of the dark class, not its mode: a dot imaged
    // thinner than a pixel (a grazing view) has no fully covered pixel, so its most
    // frequent level is some partial coverage, while its darkest pixels are nearly
    // fully covered. For a resolved dot without noise both are the dot's level; with
    // noise the percentile sits about 2.3 σ darker, which scales every coverage weight
    // alike (centroids unchanged, areas a few % smaller, consistently).
    let dark_count: u32 = hist[..=t].iter().sum();
    let rank = (dark_count / 100).max(1);
    let mut seen = 0;
    let dark = (0..=t).find(|&i| {
        seen += hist[i];
        seen >= rank
    })?;
    mode(0..t + 1)?;
    Some(Levels {
        threshold: t as u8,
        dark: dark as u8,
        light: mode(t + 1..256)? as u8,
    })
}

/// Otsu's split of the dark class of `levels` alone (the histogram up to its threshold):
/// where a window holds three populations (dots on a face turned from the light, next to
/// a face lit more), the first split separates the faces and this one the dots from
/// their own face. `None` when the dark class holds a single level.
pub fn otsu_below(hist: &[u32; 256], levels: &Levels) -> Option<Levels> {
    let mut dark = [0u32; 256];
    let t = levels.threshold as usize;
    dark[..=t].copy_from_slice(&hist[..=t]);
    otsu(&dark)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separates_two_levels_under_any_lighting() {
        for (dark, light) in [(20u8, 200u8), (5, 60), (120, 250)] {
            let mut img = GrayImage::from_pixel(40, 30, image::Luma([light]));
            for y in 10..20 {
                for x in 5..15 {
                    img.put_pixel(x, y, image::Luma([dark]));
                }
            }
            let l = otsu(&histogram(&img, &Window::full(&img))).unwrap();
            assert!(l.threshold >= dark && l.threshold < light, "{l:?}");
            assert_eq!((l.dark, l.light), (dark, light));
        }
        // Three populations: the faces split first, then the dots from their face.
        let mut img = GrayImage::from_pixel(60, 30, image::Luma([210]));
        for y in 0..30 {
            for x in 30..60 {
                img.put_pixel(x, y, image::Luma([130]));
            }
        }
        for y in 12..16 {
            for x in 40..44 {
                img.put_pixel(x, y, image::Luma([8]));
            }
        }
        let h = histogram(&img, &Window::full(&img));
        let l = otsu(&h).unwrap();
        assert!(l.threshold >= 130 && l.threshold < 210, "{l:?}");
        let sub = otsu_below(&h, &l).unwrap();
        assert!(sub.threshold >= 8 && sub.threshold < 130, "{sub:?}");
        assert_eq!(sub.light, 130);
        let flat = GrayImage::from_pixel(8, 8, image::Luma([90]));
        assert!(otsu(&histogram(&flat, &Window::full(&flat))).is_none());
    }
}
