//! From a scenario to what the renderer needs: the scene of its target (the `[render]`
//! table) and the render settings.

use nalgebra::Vector3;

use super::device::{BackendChoice, RenderError};
use super::renderer::RenderSettings;
use super::scene::{Board, Light, Scene};
use crate::scenario::Scenario;

/// The scene of a scenario's target: a board carrying its points as dots.
pub fn scenario_scene(s: &Scenario) -> Scene {
    let r = &s.file.render;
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
        light: Light {
            direction: Vector3::from(r.light_direction),
            ambient: r.ambient,
            diffuse: r.diffuse,
        },
        board: Some(board),
        lathe: None,
        meshes: Vec::new(),
    }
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
