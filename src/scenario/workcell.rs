//! The workcell of a robot scenario as the plan check's collision bodies, fixed in W:
//! the declared obstacles (`[[robot.obstacles]]`, boxes, validated by field) and the
//! target's own body, derived from the target as it is drawn (`scenario::scene`):
//!
//! - a planar target: its board, the rectangle around the dots with the render margin,
//!   [`BOARD_THICKNESS_M`] thick about the plane z = 0 of T;
//! - points in 3D: the solid's boxes (`[[target.boxes]]`), else the convex hull of the
//!   points;
//! - a coaxial target: the convex hull of its solid of revolution (the lathe's profile).

use nalgebra::{Isometry3, Point3};

use super::file::{ObstacleSpec, PoseSpec, ScenarioFile, TargetKind};
use super::{fe, pose_of, FieldError};
use crate::coaxial::CoaxialTarget;
use crate::geometry::EulerConvention;
use crate::render::scene::Board;
use crate::robot::{BodyKind, CollisionBody};

/// Thickness of a planar target's board (m).
pub const BOARD_THICKNESS_M: f64 = 0.002;

/// Azimuths at which a coaxial target's profile is revolved for its hull.
const LATHE_AZIMUTHS: usize = 32;

/// The declared obstacles, each checked field by field (`robot.obstacles[i].FIELD`).
pub fn obstacles(
    specs: &[ObstacleSpec],
    link_names: &[&str],
    errs: &mut Vec<FieldError>,
) -> Vec<CollisionBody> {
    let mut out = Vec::new();
    for (i, o) in specs.iter().enumerate() {
        let at = |f: &str| format!("robot.obstacles[{i}].{f}");
        let mut ok = true;
        if o.name.trim().is_empty() {
            errs.push(fe(&at("name"), "must not be empty".into()));
            ok = false;
        } else if specs[..i].iter().any(|p| p.name == o.name) {
            errs.push(fe(
                &at("name"),
                format!("`{}` names another obstacle too", o.name),
            ));
            ok = false;
        } else if link_names.contains(&o.name.as_str())
            || ["target", "camera"].contains(&o.name.as_str())
        {
            errs.push(fe(
                &at("name"),
                format!(
                    "`{}` names a body of the arm, the camera or the target",
                    o.name
                ),
            ));
            ok = false;
        }
        if !o.size_m.iter().all(|v| v.is_finite() && *v > 0.0) {
            errs.push(fe(
                &at("size_m"),
                format!(
                    "sizes must be positive finite lengths (m), got {:?}",
                    o.size_m
                ),
            ));
            ok = false;
        }
        for (field, v) in [("position_m", o.position_m), ("rpy_deg", o.rpy_deg)] {
            if !v.iter().all(|x| x.is_finite()) {
                errs.push(fe(&at(field), format!("must be finite, got {v:?}")));
                ok = false;
            }
        }
        if ok {
            let pose = pose_of(&PoseSpec::euler_form(
                o.position_m,
                EulerConvention::Rpy,
                o.rpy_deg,
            ));
            out.push(CollisionBody::fixed_box(
                &o.name,
                BodyKind::Obstacle,
                pose,
                o.size_m,
            ));
        }
    }
    out
}

/// The target's own body in W (`world_from_target`), from its points (in T) or its solid
/// of revolution; `None` when it spans no volume.
pub fn target_body(
    f: &ScenarioFile,
    points: &[Point3<f64>],
    coaxial: Option<&CoaxialTarget>,
    world_from_target: &Isometry3<f64>,
) -> Option<CollisionBody> {
    let r = &f.render;
    let name = "target";
    match (f.target.kind, coaxial) {
        (TargetKind::Coaxial, Some(c)) => {
            let lathe = super::scene::coaxial_lathe(c, r);
            let mut hull = Vec::new();
            for k in 0..LATHE_AZIMUTHS {
                let phi = k as f64 * std::f64::consts::TAU / LATHE_AZIMUTHS as f64;
                for [radius, z] in &lathe.profile {
                    hull.push(Point3::new(radius * phi.cos(), radius * phi.sin(), *z));
                }
            }
            CollisionBody::fixed_hull(name, BodyKind::Target, *world_from_target, &hull)
        }
        (TargetKind::Points, _) => match &f.target.boxes {
            Some(boxes) => CollisionBody::union(
                boxes
                    .iter()
                    .map(|b| {
                        let centre = [0, 1, 2].map(|i| 0.5 * (b.min_m[i] + b.max_m[i]));
                        let size = [0, 1, 2].map(|i| (b.max_m[i] - b.min_m[i]).max(1e-4));
                        CollisionBody::fixed_box(
                            name,
                            BodyKind::Target,
                            world_from_target
                                * Isometry3::translation(centre[0], centre[1], centre[2]),
                            size,
                        )
                    })
                    .collect(),
            ),
            None => CollisionBody::fixed_hull(name, BodyKind::Target, *world_from_target, points),
        },
        _ => {
            let radius = r
                .dot_radius_m
                .unwrap_or_else(|| Board::default_radius(points));
            let margin = r.board_margin_m.unwrap_or(3.0 * radius);
            let board = Board::around(points, radius, margin);
            let centre = 0.5 * (board.min + board.max);
            let size = board.max - board.min;
            Some(CollisionBody::fixed_box(
                name,
                BodyKind::Target,
                world_from_target * Isometry3::translation(centre.x, centre.y, 0.0),
                [size.x, size.y, BOARD_THICKNESS_M],
            ))
        }
    }
}
