//! Natural planar targets (`target.kind = "textured"`, thesis §6.2.3): an image file
//! (PNG, relative to the scenario file) laid on the plane z = 0 of T, centred at its
//! origin, `width_m` wide along x, as tall along y as the image's aspect ratio makes it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use image::RgbImage;
use nalgebra::Point3;

use super::file::{RenderSpec, TargetKind, TargetSpec};
use super::{fe, FieldError};
use crate::render::TexturedPlane;
use crate::vision::corners::{detect_corners, CornerSettings};

/// A textured target: its image and physical size.
#[derive(Clone)]
pub struct TexturedTarget {
    /// The image file, as resolved (relative to the scenario file's folder).
    pub file: PathBuf,
    pub width_m: f64,
    pub height_m: f64,
    pub image: Arc<RgbImage>,
}

impl std::fmt::Debug for TexturedTarget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TexturedTarget")
            .field("file", &self.file)
            .field("width_m", &self.width_m)
            .field("height_m", &self.height_m)
            .field("image", &self.image.dimensions())
            .finish()
    }
}

impl TexturedTarget {
    /// The rectangle's corners in T, ordered (−,−), (+,−), (+,+), (−,+): the target's
    /// outline, whose views validation checks as it checks a board's points.
    pub fn corners(&self) -> Vec<Point3<f64>> {
        let (a, b) = (0.5 * self.width_m, 0.5 * self.height_m);
        vec![
            Point3::new(-a, -b, 0.0),
            Point3::new(a, -b, 0.0),
            Point3::new(a, b, 0.0),
            Point3::new(-a, b, 0.0),
        ]
    }

    /// The point of T's plane at the centre of pixel `(u, v)` of the image (pixel
    /// centres at integers, as the camera's).
    pub fn plane_point(&self, u: f64, v: f64) -> Point3<f64> {
        let (w, h) = self.image.dimensions();
        Point3::new(
            ((u + 0.5) / w as f64 - 0.5) * self.width_m,
            ((v + 0.5) / h as f64 - 0.5) * self.height_m,
            0.0,
        )
    }

    /// The plane the renderer draws, with the `[render]` table's highlight.
    pub fn plane(&self, r: &RenderSpec) -> TexturedPlane {
        let mut p = TexturedPlane::centred(self.image.clone(), self.width_m);
        p.specular = r.specular;
        p.shininess = r.shininess;
        p
    }
}

/// The textured target of `t` (`kind = "textured"`), its problems pushed to `errs`;
/// `scenario` is the scenario file the texture's path is relative to.
pub(super) fn check(
    t: &TargetSpec,
    scenario: &Path,
    errs: &mut Vec<FieldError>,
) -> Option<TexturedTarget> {
    for (given, field) in [
        (t.points.is_some(), "points"),
        (t.square_side_m.is_some(), "square_side_m"),
        (t.circles.is_some(), "circles"),
        (t.boxes.is_some(), "boxes"),
    ] {
        if given {
            errs.push(fe(
                &format!("target.{field}"),
                "not used by textured targets (an image file `texture` and its `width_m`)".into(),
            ));
        }
    }
    let width = match t.width_m {
        None => {
            errs.push(fe(
                "target.width_m",
                "missing: the physical width of the texture (m)".into(),
            ));
            None
        }
        Some(w) if !(w.is_finite() && w > 0.0) => {
            errs.push(fe(
                "target.width_m",
                format!("must be a positive finite length (m), got {w}"),
            ));
            None
        }
        Some(w) => Some(w),
    };
    let Some(texture) = &t.texture else {
        errs.push(fe(
            "target.texture",
            "missing: the image file (PNG) of the target, relative to the scenario file".into(),
        ));
        return None;
    };
    let file = scenario
        .parent()
        .unwrap_or_else(|| Path::new(""))
        .join(texture);
    let image = match image::open(&file) {
        Ok(i) => i.to_rgb8(),
        Err(e) => {
            errs.push(fe(
                "target.texture",
                format!("{}: cannot read the image: {e}", file.display()),
            ));
            return None;
        }
    };
    let (w, h) = image.dimensions();
    if w < MIN_SIDE_PX || h < MIN_SIDE_PX {
        errs.push(fe(
            "target.texture",
            format!(
                "{}: a {w}×{h} image is too small for a target (at least {MIN_SIDE_PX} pixels a side)",
                file.display()
            ),
        ));
        return None;
    }
    let grey = image::DynamicImage::ImageRgb8(image.clone()).to_luma8();
    let found = detect_corners(&grey, &CornerSettings::default()).len();
    if found < MIN_CORNERS {
        errs.push(fe(
            "target.texture",
            format!(
                "{}: {found} corners found in the image (Shi–Tomasi, `vision::corners`), at least {MIN_CORNERS} are needed: a natural target is servoed on its corners",
                file.display()
            ),
        ));
        return None;
    }
    let width_m = width?;
    Some(TexturedTarget {
        height_m: width_m * h as f64 / w as f64,
        width_m,
        file,
        image: Arc::new(image),
    })
}

/// The fewest corners a texture must have at its own resolution: twice the four
/// features the control law needs at least.
pub const MIN_CORNERS: usize = 8;

/// The smallest texture side (pixels).
pub const MIN_SIDE_PX: u32 = 16;

/// The textured targets' own fields given to another kind of target.
pub(super) fn check_unused(t: &TargetSpec, errs: &mut Vec<FieldError>) {
    if t.kind == TargetKind::Textured {
        return;
    }
    for (given, field) in [
        (t.texture.is_some(), "texture"),
        (t.width_m.is_some(), "width_m"),
    ] {
        if given {
            errs.push(fe(
                &format!("target.{field}"),
                "used by textured targets only (`kind = \"textured\"`)".into(),
            ));
        }
    }
}
