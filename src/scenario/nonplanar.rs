//! The checks of a non-planar (`points`) target: the solid carrying its dots
//! (`[[target.boxes]]`), how far the points are from a plane, the two views the
//! virtual-plane reconstruction needs (thesis §3.3.1.1), and, for rendered sensing,
//! that the vision can label the dots of each view by the known layout.

use nalgebra::{Isometry3, Point3, Vector2, Vector3};

use super::file::{self, ScenarioFile, TargetKind, TargetSpec};
use super::{fe, FieldError};
use crate::geometry::Camera;
use crate::sensing::ProjectedSensor;
use crate::vision::solid_layout::{LabellingError, SolidLayout};
use crate::vision::Dot;

pub(super) fn solid_of(t: &TargetSpec) -> Option<crate::geometry::Solid> {
    t.boxes
        .as_ref()
        .map(|b| crate::geometry::Solid::new(b.iter().map(|b| (b.min_m, b.max_m))))
}

/// `[[target.boxes]]`: `points` targets only, each box non-empty and finite, every point
/// on a face of one.
pub(super) fn check_boxes(
    kind: TargetKind,
    boxes: &[file::BoxSpec],
    points: &[Point3<f64>],
    errs: &mut Vec<FieldError>,
) {
    if kind != TargetKind::Points {
        errs.push(fe(
            "target.boxes",
            "the solid carrying the dots is for `points` targets".into(),
        ));
        return;
    }
    for (b, spec) in boxes.iter().enumerate() {
        let finite = spec.min_m.iter().chain(&spec.max_m).all(|v| v.is_finite());
        if !finite || (0..3).any(|k| spec.min_m[k] >= spec.max_m[k]) {
            errs.push(fe(
                &format!("target.boxes[{b}]"),
                format!(
                    "min_m must be below max_m on every axis, both finite; got {:?} and {:?}",
                    spec.min_m, spec.max_m
                ),
            ));
            return;
        }
    }
    for (j, p) in points.iter().enumerate() {
        let p = [p.x, p.y, p.z];
        let faces = |b: &file::BoxSpec| {
            file::BoxSpec::FACES
                .iter()
                .filter(|f| b.face_holds(**f, &p, 1e-6))
                .count()
        };
        if boxes.iter().any(|b| faces(b) > 1) {
            errs.push(fe(
                &format!("target.points[{j}]"),
                format!("{p:?} is on an edge of target.boxes: a dot is drawn inside one face"),
            ));
        } else if boxes.iter().all(|b| faces(b) == 0) {
            errs.push(fe(
                &format!("target.points[{j}]"),
                format!("{p:?} is on no face of target.boxes: a dot is drawn on a face"),
            ));
        }
    }
}

/// How far points are from lying in one plane: the smallest singular value of their
/// centred coordinates over the largest (0: coplanar).
pub(super) fn coplanarity(points: &[Point3<f64>]) -> f64 {
    let n = points.len() as f64;
    let mean = points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    let mut m = nalgebra::Matrix3::zeros();
    for p in points {
        let d = p.coords - mean;
        m += d * d.transpose();
    }
    let s = m.symmetric_eigenvalues();
    let (lo, hi) = (s.min().max(0.0), s.max());
    if hi > 0.0 {
        (lo / hi).sqrt()
    } else {
        0.0
    }
}

/// The two views of a `points` target (thesis §3.3.1.1) must allow the virtual-plane
/// reconstruction on exact data: triples non-collinear in both views, parallax (a
/// translation between the views), no critical configuration.
pub(super) fn check_general_views(
    camera: &Camera,
    points: &[Point3<f64>],
    initial: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    errs: &mut Vec<FieldError>,
) {
    let s = ProjectedSensor::new(camera.clone(), points.to_vec(), 0.0, 0);
    let (Ok(p_i), Ok(p_f)) = (s.project_exact(initial), s.project_exact(goal)) else {
        return; // reported by the visibility check
    };
    // Ideal (undistorted) pixels, as the off-line stage reconstructs from.
    let k = &camera.intrinsics;
    let ideal = |p: &[Vector2<f64>]| -> Option<Vec<Vector2<f64>>> {
        p.iter()
            .map(|x| {
                camera
                    .pixel_to_normalized(*x)
                    .ok()
                    .map(|m| k.normalized_to_pixel(m))
            })
            .collect()
    };
    let (Some(p_i), Some(p_f)) = (ideal(&p_i), ideal(&p_f)) else {
        return;
    };
    if let Err(e) = crate::twoview::reconstruct_general(k, &p_i, &p_f) {
        let reason = match e {
            crate::twoview::TwoViewError::NoParallax => "the initial and goal views see the points under one homography (no translation between them, or the points coplanar): the virtual-plane method needs parallax".to_owned(),
            e => format!("the virtual-plane reconstruction fails on these two exact views: {e}"),
        };
        errs.push(fe("target.points", reason));
    }
}

/// `rendered` sensing of a `points` target: its dots are drawn on the faces of its solid,
/// so the solid must be given.
pub(super) fn check_rendered_target(f: &ScenarioFile, errs: &mut Vec<FieldError>) {
    if f.target.boxes.is_none() {
        errs.push(fe(
            "target.boxes",
            "missing: `rendered` sensing draws a `points` target's dots on the faces of its solid; give the solid as `[[target.boxes]]` (or sense it `projected`)".into(),
        ));
    }
}

/// The vision can label the dots of each of `views` (`target_from_camera`, imaged by
/// the true `camera`) by the known `layout`: the exact dots are labelled as the rendered
/// sensor labels the detected ones, and a view where it cannot decide is refused.
pub(super) fn check_labelling(
    layout: &SolidLayout,
    camera: &Camera,
    views: &[(&str, &Isometry3<f64>)],
    errs: &mut Vec<FieldError>,
) {
    let marker = layout.marker();
    for (field, pose) in views {
        let s = ProjectedSensor::new(camera.clone(), layout.points().to_vec(), 0.0, 0);
        let Ok(pixels) = s.project_exact(pose) else {
            continue; // reported by the visibility check
        };
        let dots: Vec<Dot> = pixels
            .iter()
            .enumerate()
            .map(|(i, p)| Dot::at(*p, i == marker))
            .collect();
        match layout.order(&dots) {
            Ok(order) if order.iter().enumerate().all(|(i, &d)| i == d) => {}
            Ok(_) => errs.push(fe(
                field,
                "the vision labels this view's dots wrongly by the target's layout: move the view or the marker (`render.marker_point`)".into(),
            )),
            Err(e @ LabellingError::Ambiguous { .. }) => errs.push(fe(
                "render.marker_point",
                format!("in {field}: {e}; choose a marker or points that break the symmetry"),
            )),
            Err(e) => errs.push(fe(field, format!("the vision cannot label this view's dots: {e}"))),
        }
    }
}
