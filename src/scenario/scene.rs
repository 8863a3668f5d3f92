//! From a scenario to what the renderer needs: the scene of its target (the `[render]`
//! table) and the render settings.

use nalgebra::Vector3;

use crate::render::{BackendChoice, RenderError};
use crate::render::{RenderSettings, Renderer};
use crate::sensing::TargetLayout;
use crate::sensing::{RenderedSensor, VisionSettings};
use crate::vision::solid_layout::SolidLayout;
use crate::vision::PlanarLayout;
use nalgebra::Isometry3;

use super::file::{BoxSpec, RenderSpec, TargetKind};
use super::Scenario;
use crate::coaxial::CoaxialTarget;
use crate::render::Mesh;
use crate::render::{Band, Board, Dot, Lathe, Light, Mark, PosedMesh, Scene};

/// Colour of the reference-point mark of a coaxial target (luminance ≈ 0.28, between the
/// dark bands and the light body).
pub const REFERENCE_MARK_COLOUR: [f64; 3] = [0.95, 0.1, 0.1];

/// The solid of revolution of a coaxial target (thesis §5.1.1, Fig. 5.1), painted so
/// that the vision measures both circles and `P_r` where they are
/// ([`crate::vision::coaxial_rims`]):
/// - the lateral surface is the frustum through the two circles, extended below the
///   lower one by a lip of a tenth of their distance (same slope);
/// - the top is a light lid, a flat cap at the upper circle's height and
///   [`LID_OVERHANG`] times its radius wider, on which the upper circle is the edge of
///   a dark disc: from above the whole circle is in sight, as in the projected
///   sensor's occlusion model ([`crate::coaxial::target`]);
/// - the lower circle is the lower edge of a dark strip of a twentieth of the circles'
///   distance painted just above it (the light lip below): its arc facing the camera;
/// - `P_r` on the upper circle is the outer end of a stripe in the reference colour,
///   painted on the dark disc along the radius through `P_r` from 0.3 of the radius
///   (a line of the cap's plane: its image meets the circle's image in `p_r`). A `P_r`
///   on the lower circle is marked by a disc about it instead.
///
/// All edges but the silhouette are drawn with analytic coverage (the shader).
pub fn coaxial_lathe(t: &CoaxialTarget, r: &RenderSpec) -> Lathe {
    let [a, b] = t.circles;
    let (lo, hi) = if a.height <= b.height { (a, b) } else { (b, a) };
    let span = (hi.height - lo.height).max(1e-6);
    let slope = (hi.radius - lo.radius) / span;
    let lip = 0.1 * span;
    let strip = span / 20.0;
    let overhang = LID_OVERHANG * hi.radius;
    let lid = (0.5 * overhang).min(0.25 * span);
    let profile = vec![
        [0.0, lo.height - lip],
        [(lo.radius - slope * lip).max(1e-4), lo.height - lip],
        [(hi.radius - slope * lid).max(1e-4), hi.height - lid],
        [hi.radius + overhang, hi.height - lid],
        [hi.radius + overhang, hi.height],
        [0.0, hi.height],
    ];
    let cap_disc = Band {
        height: hi.height,
        half_width: 0.5 * lid,
        max_radius: hi.radius,
    };
    let reference_on_top = t.circles[0].height >= t.circles[1].height;
    let mark = if reference_on_top {
        let p = t.reference_point();
        let o = t.circles[0].centre();
        let w = STRIPE_HALF_WIDTH * hi.radius;
        let u = (p - o) / hi.radius;
        Mark {
            from: o + 0.3 * hi.radius * u,
            to: p - w * u,
            radius: w,
        }
    } else {
        Mark::disc(t.reference_point(), 0.5 * strip)
    };
    Lathe {
        profile,
        segments: 256,
        colour: r.board_colour,
        band_colour: r.dot_colour,
        bands: vec![Band::strip(lo.height + 0.5 * strip, 0.5 * strip), cap_disc],
        mark: Some(mark),
        mark_colour: REFERENCE_MARK_COLOUR,
    }
}

/// How much wider than the upper circle the lid of a coaxial target is (a fraction of
/// its radius): the light ring around the dark disc, seen behind it. Seen from 17°
/// above the lid a ring of a quarter of the radius is 1.4 px wide, and the lid's own
/// edge one pixel beyond the disc's cut the disc edge's derivative short: its points
/// came out 0.12 px inside and the disc's minor axis 5 % short; with half the radius,
/// 0.001 px.
pub const LID_OVERHANG: f64 = 0.5;

/// Half-width of the reference stripe, a fraction of the upper circle's radius.
pub const STRIPE_HALF_WIDTH: f64 = 0.1;

/// The light of a scenario's scene: `[render] light_direction` if set, else from above
/// onto a coaxial target (its lid lit, its lateral surface evenly) and from the camera
/// side onto a planar one.
fn scenario_light(s: &Scenario) -> Light {
    let r = &s.file.render;
    let direction = match (r.light_direction, &s.coaxial, s.file.target.kind) {
        (Some(d), _, _) => Vector3::from(d),
        (None, Some(_), _) => Vector3::new(0.0, 0.0, -1.0),
        // From the side of the initial and goal cameras, onto the solid's centre.
        (None, None, TargetKind::Points) => {
            let c = points_centre(&s.points);
            let eye = 0.5
                * (s.target_from_initial.translation.vector
                    + s.target_from_goal.translation.vector);
            let d = c - eye;
            if d.norm() > 0.0 {
                d + Vector3::new(0.1, 0.15, 0.0) * d.norm()
            } else {
                Light::default().direction
            }
        }
        (None, None, _) => Light::default().direction,
    };
    Light {
        direction,
        ambient: r.ambient,
        diffuse: r.diffuse,
    }
}

/// The scene of a scenario's target: a board carrying its points as dots, or the solid
/// of revolution of a coaxial target.
pub fn scenario_scene(s: &Scenario) -> Scene {
    let r = &s.file.render;
    let light = scenario_light(s);
    if let Some(t) = &s.coaxial {
        return Scene {
            background: r.background,
            light,
            boards: Vec::new(),
            lathe: Some(coaxial_lathe(t, r)),
            textures: Vec::new(),
            meshes: Vec::new(),
        };
    }
    if let Some(t) = &s.texture {
        return Scene {
            background: r.background,
            light,
            boards: Vec::new(),
            lathe: None,
            textures: vec![t.plane(r)],
            meshes: occluder_meshes(s),
        };
    }
    let radius = r
        .dot_radius_m
        .unwrap_or_else(|| Board::default_radius(&s.points));
    if s.file.target.kind == TargetKind::Points {
        let mut meshes = occluder_meshes(s);
        let boards = match &s.file.target.boxes {
            Some(boxes) => solid_boards(s, boxes, radius),
            None => {
                meshes.extend(s.points.iter().map(|p| PosedMesh {
                    mesh: Mesh::sphere(radius, 32),
                    target_from_mesh: Isometry3::from(p.coords),
                    colour: r.dot_colour,
                    lit: true,
                }));
                Vec::new()
            }
        };
        return Scene {
            background: r.background,
            light,
            boards,
            lathe: None,
            textures: Vec::new(),
            meshes,
        };
    }
    let margin = r.board_margin_m.unwrap_or(3.0 * radius);
    let mut board = Board::around(&s.points, radius, margin);
    board.colour = r.board_colour;
    board.dot_colour = r.dot_colour;
    board.marker = Some(r.marker_point).filter(|&m| m < s.points.len());
    board.marker_colour = r.marker_colour;
    Scene {
        background: r.background,
        light,
        boards: vec![board],
        lathe: None,
        textures: Vec::new(),
        meshes: occluder_meshes(s),
    }
}

/// The centroid of the points.
fn points_centre(p: &[nalgebra::Point3<f64>]) -> Vector3<f64> {
    p.iter().map(|q| q.coords).sum::<Vector3<f64>>() / p.len().max(1) as f64
}

/// The faces of a non-planar target's solid (`[[target.boxes]]`) as boards, each
/// carrying the dots of the points on it (in the board's frame, whose −z side faces
/// out of the box) and the marker if it is one of them.
fn solid_boards(s: &Scenario, boxes: &[BoxSpec], radius: f64) -> Vec<Board> {
    let r = &s.file.render;
    let mut boards = Vec::new();
    for b in boxes {
        let (lo, hi) = (Vector3::from(b.min_m), Vector3::from(b.max_m));
        let centre = 0.5 * (lo + hi);
        let half = 0.5 * (hi - lo);
        for (axis, sign) in BoxSpec::FACES {
            let outward = Vector3::ith(axis, sign);
            // Board frame: z into the box, x along the next axis, y = z × x.
            let z = -outward;
            let x = Vector3::ith((axis + 1) % 3, 1.0);
            let y = z.cross(&x);
            let rot = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
            let origin = centre + outward * half[axis];
            let pose = Isometry3::from_parts(
                nalgebra::Translation3::from(origin),
                nalgebra::UnitQuaternion::from_rotation_matrix(&rot),
            );
            let (u, v) = (half[(axis + 1) % 3], half[(axis + 2) % 3]);
            let mut board = Board {
                pose,
                min: nalgebra::Vector2::new(-u, -v),
                max: nalgebra::Vector2::new(u, v),
                colour: r.board_colour,
                dot_colour: r.dot_colour,
                dots: Vec::new(),
                marker: None,
                marker_colour: r.marker_colour,
            };
            for (j, p) in s.points.iter().enumerate() {
                if b.face_holds((axis, sign), &[p.x, p.y, p.z], 1e-6) {
                    let q = pose.inverse() * p;
                    if j == r.marker_point {
                        board.marker = Some(board.dots.len());
                    }
                    board.dots.push(Dot {
                        centre: q.xy().coords,
                        radius,
                    });
                }
            }
            boards.push(board);
        }
    }
    boards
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

/// The rendered sensor of a point scenario (planar or not): its `[render]` scene and settings
/// (`backend` from the command line overrides the scenario's), its marker point, its
/// occluder.
pub fn rendered_sensor(
    s: &Scenario,
    backend: Option<BackendChoice>,
) -> Result<RenderedSensor, RenderError> {
    let settings = scenario_settings(s, backend)?;
    let renderer = Renderer::new(&s.camera, &settings)?;
    let scene = renderer.upload(&scenario_scene(s))?;
    let layout: TargetLayout = if s.file.target.kind == TargetKind::Points {
        SolidLayout::new(
            s.points.clone(),
            s.file.render.marker_point,
            s.controller_camera.clone(),
            s.solid(),
        )
        .into()
    } else {
        PlanarLayout::new(&s.points, s.file.render.marker_point)
            .map_err(|e| RenderError::Config(format!("render.marker_point: {e}")))?
            .into()
    };
    let mut vision = VisionSettings::default();
    // A solid's faces are shaded differently: a dot next to a brighter face is split
    // from its own face by the window's second threshold.
    vision.tracker.dots.nested_levels = matches!(layout, TargetLayout::Solid(_));
    let mut sensor = RenderedSensor::new(renderer, scene, layout, vision);
    sensor.set_occluder(s.file.occluder);
    Ok(sensor)
}

/// What `servocell render` draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewKind {
    /// The eye-in-hand camera's image from the pose.
    Camera,
    /// A third-person view of the target and the frusta of the scenario's cameras (the
    /// chosen pose in red).
    World,
}

/// The image of `kind` at the camera pose `target_from_camera` (grey, or `rgb`), and
/// the adapter that rendered it.
pub fn render_view(
    s: &Scenario,
    target_from_camera: &Isometry3<f64>,
    kind: ViewKind,
    backend: Option<BackendChoice>,
    rgb: bool,
) -> Result<(image::DynamicImage, crate::render::RenderInfo), RenderError> {
    let settings = scenario_settings(s, backend)?;
    let mut scene = scenario_scene(s);
    let (camera, view_pose) = match kind {
        ViewKind::Camera => (s.camera.clone(), *target_from_camera),
        ViewKind::World => {
            let mut keep: Vec<_> = s.points.clone();
            let mut cams = vec![s.target_from_initial, s.target_from_goal];
            cams.extend(s.target_from_auxiliary);
            keep.extend(
                cams.iter()
                    .map(|c| nalgebra::Point3::from(c.translation.vector)),
            );
            let depth = 0.15 * (cams[0].translation.vector.norm()).max(0.3);
            for (c, colour) in cams
                .iter()
                .zip([[0.1, 0.4, 1.0], [0.1, 0.8, 0.2], [0.9, 0.6, 0.1]])
            {
                let colour = if c == target_from_camera {
                    [1.0, 0.1, 0.1]
                } else {
                    colour
                };
                crate::render::world::add_camera(&mut scene, &s.camera, c, depth, colour);
            }
            crate::render::world::observer(&keep, &cams, 800, 600)
        }
    };
    let mut renderer = Renderer::new(&camera, &settings)?;
    let gpu = renderer.upload(&scene)?;
    let image = if rgb {
        image::DynamicImage::ImageRgb8(renderer.render_rgb(&gpu, &view_pose)?.clone())
    } else {
        image::DynamicImage::ImageLuma8(renderer.render(&gpu, &view_pose)?.clone())
    };
    Ok((image, renderer.info().clone()))
}
