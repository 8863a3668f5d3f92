//! A view of an invalid scenario (`servocell render`), marked with what is wrong: a red
//! frame round the image and the validation's messages written over its top, wrapped to
//! its width, on a dark band so that they read over any scene.

use image::{DynamicImage, Rgb, RgbImage};
use plotters::prelude::*;

/// Width (px) of the red frame.
const FRAME_PX: u32 = 4;
/// Text size (px) and line height.
const TEXT_PX: u32 = 13;
const LINE_PX: u32 = 16;

/// `image` in colour with `problems` marked on it (nothing marked when there are none).
pub fn mark_problems(image: &DynamicImage, problems: &[String]) -> RgbImage {
    let mut rgb = image.to_rgb8();
    if problems.is_empty() {
        return rgb;
    }
    let (w, h) = rgb.dimensions();
    let red = Rgb([230, 30, 30]);
    for (x, y, p) in rgb.enumerate_pixels_mut() {
        if x < FRAME_PX || y < FRAME_PX || x + FRAME_PX >= w || y + FRAME_PX >= h {
            *p = red;
        }
    }
    let lines = wrap(
        problems,
        ((w.saturating_sub(2 * FRAME_PX + 8)) / 7).max(10) as usize,
    );
    let band = (lines.len() as u32 * LINE_PX + 8).min(h.saturating_sub(2 * FRAME_PX));
    for y in FRAME_PX..FRAME_PX + band {
        for x in FRAME_PX..w.saturating_sub(FRAME_PX) {
            let p = rgb.get_pixel_mut(x, y);
            *p = Rgb(p.0.map(|c| c / 4));
        }
    }
    super::figure::register_font();
    let mut raw = rgb.into_raw();
    {
        let root = BitMapBackend::with_buffer(&mut raw, (w, h)).into_drawing_area();
        let style = ("sans-serif", TEXT_PX)
            .into_font()
            .color(&RGBColor(255, 120, 120));
        for (k, line) in lines.iter().enumerate() {
            let y = (FRAME_PX + 4 + k as u32 * LINE_PX) as i32;
            if y as u32 + LINE_PX > FRAME_PX + band {
                break;
            }
            // A failed glyph leaves the band and frame, which already mark the image.
            let _ = root.draw_text(line, &style, (FRAME_PX as i32 + 4, y));
        }
        let _ = root.present();
    }
    RgbImage::from_raw(w, h, raw).expect("the buffer keeps its size")
}

/// The messages as lines of at most `width` characters, broken at spaces.
fn wrap(problems: &[String], width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    for p in problems {
        let mut line = String::new();
        for word in p.split_whitespace() {
            if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
                lines.push(std::mem::take(&mut line));
                line.push_str("  ");
            }
            if !line.is_empty() && !line.ends_with("  ") {
                line.push(' ');
            }
            line.push_str(word);
        }
        lines.push(line);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frame_is_red_the_band_dark_and_the_text_written() {
        let img =
            DynamicImage::ImageLuma8(image::GrayImage::from_pixel(320, 240, image::Luma([200])));
        let marked = mark_problems(
            &img,
            &["field `poses.goal`: point 2 is 31.0 px past the right edge".into()],
        );
        assert_eq!(marked.get_pixel(1, 120), &Rgb([230, 30, 30]));
        assert_eq!(marked.get_pixel(160, 239), &Rgb([230, 30, 30]));
        // Below the band the image is untouched.
        assert_eq!(marked.get_pixel(160, 200), &Rgb([200, 200, 200]));
        // The band is dark, with lighter (reddish) glyph pixels on it.
        let band: Vec<&Rgb<u8>> = (4..316).map(|x| marked.get_pixel(x, 12)).collect();
        assert!(band.iter().any(|p| p.0 == [50, 50, 50]));
        let glyphs = (0..24)
            .flat_map(|y| (4..316).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let p = marked.get_pixel(x, y).0;
                p[0] > 100 && p[1] < 100 && x > 4 && y > 4
            })
            .count();
        assert!(glyphs > 20, "{glyphs} text pixels");
        // No problems, no marks.
        assert_eq!(
            mark_problems(&img, &[]).get_pixel(1, 120),
            &Rgb([200, 200, 200])
        );
    }

    #[test]
    fn long_messages_wrap_at_spaces() {
        let lines = wrap(&["aaa bbb ccc ddd".into(), "e".into()], 8);
        assert_eq!(lines, vec!["aaa bbb", "  ccc", "  ddd", "e"]);
    }
}
