//! Drawing on camera images: the synthetic camera view (when no renderer supplies an
//! image) and the overlay of features and planned paths in the GIF. Pixel coordinates
//! as everywhere in servocell: `(u, v)`, centre of the top-left pixel at `(0, 0)`.
//! Everything outside the image is clipped.

use image::GenericImage;

/// Set one pixel if inside the image.
fn put<I: GenericImage>(img: &mut I, x: i64, y: i64, c: I::Pixel) {
    if x >= 0 && y >= 0 && (x as u64) < img.width() as u64 && (y as u64) < img.height() as u64 {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A filled disk of radius `r` (px) centred at `p`.
pub fn fill_disk<I: GenericImage>(img: &mut I, p: [f64; 2], r: f64, c: I::Pixel) {
    if !(p[0].is_finite() && p[1].is_finite()) {
        return;
    }
    let (x0, x1) = ((p[0] - r).floor() as i64, (p[0] + r).ceil() as i64);
    let (y0, y1) = ((p[1] - r).floor() as i64, (p[1] + r).ceil() as i64);
    for y in y0.max(-1)..=y1.min(img.height() as i64) {
        for x in x0.max(-1)..=x1.min(img.width() as i64) {
            let (dx, dy) = (x as f64 - p[0], y as f64 - p[1]);
            if dx * dx + dy * dy <= r * r {
                put(img, x, y, c);
            }
        }
    }
}

/// A circle outline of radius `r` (px).
pub fn draw_circle<I: GenericImage>(img: &mut I, p: [f64; 2], r: f64, c: I::Pixel) {
    let n = ((std::f64::consts::TAU * r).ceil() as usize).max(8);
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            [p[0] + r * a.cos(), p[1] + r * a.sin()]
        })
        .collect();
    draw_polyline(img, &pts, true, c);
}

/// A one-pixel line from `a` to `b` (DDA).
pub fn draw_line<I: GenericImage>(img: &mut I, a: [f64; 2], b: [f64; 2], c: I::Pixel) {
    if !(a.iter().chain(&b).all(|v| v.is_finite())) {
        return;
    }
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let n = dx.abs().max(dy.abs()).ceil().min(1e5) as usize;
    for i in 0..=n {
        let t = if n == 0 { 0.0 } else { i as f64 / n as f64 };
        put(
            img,
            (a[0] + t * dx).round() as i64,
            (a[1] + t * dy).round() as i64,
            c,
        );
    }
}

/// A polyline through `pts` (closed: back to the first point).
pub fn draw_polyline<I: GenericImage>(img: &mut I, pts: &[[f64; 2]], closed: bool, c: I::Pixel) {
    for w in pts.windows(2) {
        draw_line(img, w[0], w[1], c);
    }
    if closed && pts.len() > 2 {
        draw_line(img, pts[pts.len() - 1], pts[0], c);
    }
}

/// Fill the convex hull of `pts` on a grey image (scanline, pixel centres inside the
/// hull; one slice fill per row).
pub fn fill_convex_hull(img: &mut image::GrayImage, pts: &[[f64; 2]], level: u8) {
    let (w, h) = (img.width(), img.height());
    let raw: &mut [u8] = img;
    hull_spans(w, h, pts, |y, x0, x1| {
        raw[(y * w + x0) as usize..=(y * w + x1) as usize].fill(level);
    });
}

/// The pixel spans `(y, x0, x1)` (inclusive, inside a `w × h` image) covered by the
/// convex hull of `pts`.
fn hull_spans(w: u32, h: u32, pts: &[[f64; 2]], mut span: impl FnMut(u32, u32, u32)) {
    let hull = convex_hull(pts);
    if hull.len() < 3 || w == 0 || h == 0 {
        return;
    }
    let ymin = hull.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let ymax = hull.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    let y0 = ymin.ceil().max(0.0) as i64;
    let y1 = ymax.floor().min(h as f64 - 1.0) as i64;
    for y in y0..=y1 {
        let yf = y as f64;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..hull.len() {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            if (a[1] <= yf && yf <= b[1]) || (b[1] <= yf && yf <= a[1]) {
                let x = if (b[1] - a[1]).abs() < 1e-12 {
                    lo = lo.min(a[0].min(b[0]));
                    a[0].max(b[0])
                } else {
                    a[0] + (yf - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
                };
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
        let x0 = lo.ceil().max(0.0);
        let x1 = hi.floor().min(w as f64 - 1.0);
        if x0.is_finite() && x1.is_finite() && x0 <= x1 {
            span(y as u32, x0 as u32, x1 as u32);
        }
    }
}

/// Andrew's monotone chain; finite points only.
fn convex_hull(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = pts
        .iter()
        .copied()
        .filter(|q| q[0].is_finite() && q[1].is_finite())
        .collect();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Rgb, RgbImage};

    #[test]
    fn hull_fill_covers_the_square_and_nothing_else() {
        let mut img = image::GrayImage::new(20, 20);
        // Corners given out of order, plus an interior point.
        fill_convex_hull(
            &mut img,
            &[
                [5.0, 5.0],
                [14.0, 14.0],
                [14.0, 5.0],
                [9.0, 9.0],
                [5.0, 14.0],
            ],
            255,
        );
        let inside = img.pixels().filter(|p| p.0[0] == 255).count();
        assert_eq!(inside, 100);
        assert_eq!(img.get_pixel(5, 5).0[0], 255);
        assert_eq!(img.get_pixel(14, 14).0[0], 255);
        assert_eq!(img.get_pixel(4, 5).0[0], 0);
    }

    #[test]
    fn disks_and_lines_clip_at_the_border() {
        let mut img = RgbImage::new(10, 10);
        let c = Rgb([1, 2, 3]);
        fill_disk(&mut img, [0.0, 0.0], 2.0, c);
        draw_line(&mut img, [-50.0, 5.0], [50.0, 5.0], c);
        draw_circle(&mut img, [5.0, 5.0], 100.0, c);
        assert_eq!(*img.get_pixel(0, 0), c);
        assert_eq!(*img.get_pixel(9, 5), c);
        assert_eq!(*img.get_pixel(9, 9), Rgb([0, 0, 0]));
    }
}
