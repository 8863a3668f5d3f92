//! From a scenario to what the renderer needs: the scene of its target (the `[render]`
//! table) and the render settings.

use nalgebra::Vector3;

use super::device::{BackendChoice, RenderError};
use super::renderer::RenderSettings;
use nalgebra::Isometry3;

use super::mesh::Mesh;
use super::scene::{Band, Board, Lathe, Light, PosedMesh, Scene};
use crate::coaxial::CoaxialTarget;
use crate::scenario::file::RenderSpec;
use crate::scenario::Scenario;

/// Colour of the reference-point mark of a coaxial target (luminance ≈ 0.28, between the
/// dark bands and the light body).
pub const REFERENCE_MARK_COLOUR: [f64; 3] = [0.95, 0.1, 0.1];

/// The solid of revolution of a coaxial target (thesis §5.1.1, Fig. 5.1): the frustum
/// between its two circles, extended beyond each by a lip of a tenth of their distance
/// (same slope) and closed by flat caps, so that each circle is the centre line of a
/// painted band of half-width 1/40 of that distance, both band edges on the surface;
/// the reference point `P_r` is marked by a disc of that same half-width, in a light red
/// that stands out of the dark band in grey as in colour.
pub fn coaxial_lathe(t: &CoaxialTarget, r: &RenderSpec) -> Lathe {
    let [a, b] = t.circles;
    let (lo, hi) = if a.height <= b.height { (a, b) } else { (b, a) };
    let span = (hi.height - lo.height).max(1e-6);
    let slope = (hi.radius - lo.radius) / span;
    let lip = 0.1 * span;
    let half_width = span / 40.0;
    let profile = vec![
        [0.0, lo.height - lip],
        [(lo.radius - slope * lip).max(1e-4), lo.height - lip],
        [(hi.radius + slope * lip).max(1e-4), hi.height + lip],
        [0.0, hi.height + lip],
    ];
    Lathe {
        profile,
        segments: 256,
        colour: r.board_colour,
        band_colour: r.dot_colour,
        bands: t
            .circles
            .iter()
            .map(|c| Band {
                height: c.height,
                half_width,
            })
            .collect(),
        mark: Some((t.reference_point(), half_width)),
        mark_colour: REFERENCE_MARK_COLOUR,
    }
}

/// The scene of a scenario's target: a board carrying its points as dots, or the solid
/// of revolution of a coaxial target.
pub fn scenario_scene(s: &Scenario) -> Scene {
    let r = &s.file.render;
    let light = Light {
        direction: Vector3::from(r.light_direction),
        ambient: r.ambient,
        diffuse: r.diffuse,
    };
    if let Some(t) = &s.coaxial {
        return Scene {
            background: r.background,
            light,
            board: None,
            lathe: Some(coaxial_lathe(t, r)),
            meshes: Vec::new(),
        };
    }
    let radius = r
        .dot_radius_m
        .unwrap_or_else(|| Board::default_radius(&s.points));
    let margin = r.board_margin_m.unwrap_or(3.0 * radius);
    let mut board = Board::around(&s.points, radius, margin);
    board.colour = r.board_colour;
    board.dot_colour = r.dot_colour;
    board.marker = Some(r.marker_point).filter(|&m| m < s.points.len());
    board.marker_colour = r.marker_colour;
    Scene {
        background: r.background,
        light,
        board: Some(board),
        lathe: None,
        meshes: occluder_meshes(s),
    }
}

/// Colour of an occluder (a light grey: it hides dots without looking like one).
pub const OCCLUDER_COLOUR: [f64; 3] = [0.75, 0.75, 0.75];

/// The scenario's occluder as the first of the scene's extra meshes (placed at its
/// start; `GpuScene::set_mesh_pose(0, …)` moves it).
fn occluder_meshes(s: &Scenario) -> Vec<PosedMesh> {
    s.file
        .occluder
        .iter()
        .map(|o| PosedMesh {
            mesh: Mesh::sphere(o.radius_m, 64),
            target_from_mesh: Isometry3::from(o.centre_at(0.0).coords),
            colour: OCCLUDER_COLOUR,
            lit: true,
        })
        .collect()
}

/// The render settings of a scenario; `backend` (a CLI flag) overrides the scenario's,
/// which overrides `SERVOCELL_BACKEND`.
pub fn scenario_settings(
    s: &Scenario,
    backend: Option<BackendChoice>,
) -> Result<RenderSettings, RenderError> {
    let r = &s.file.render;
    Ok(RenderSettings {
        backend: BackendChoice::resolve(backend.or(r.backend))?,
        near: r.near_m,
        far: r.far_m,
        noise_levels: r.image_noise_levels,
        seed: s.file.seed ^ 0x5245_4e44, // "REND": a stream of its own
        distortion: r.distortion,
    })
}
