//! `servocell bench render`: milliseconds per 640×480 frame including readback, for
//! the planar board and the solid of revolution, and for the board read out only in the
//! tracker's regions ([`Renderer::render_regions`]: four 81×81 windows, and one 9×9
//! window for the fixed cost of a frame), with the adapter named.

use std::time::Instant;

use nalgebra::{Point3, Vector3};
use serde::Serialize;

use super::device::{BackendChoice, RenderError, RenderInfo};
use super::renderer::{RenderSettings, Renderer};
use super::scene::{Lathe, Scene};
use super::world::look_at;
use crate::geometry::{Camera, Intrinsics};
use crate::vision::Window;

/// Timing of one scene.
#[derive(Debug, Clone, Serialize)]
pub struct SceneTiming {
    pub scene: String,
    pub frames: u32,
    /// Mean wall time per frame, ms (render + readback + grey conversion).
    pub mean_ms: f64,
    /// Fastest frame, ms.
    pub min_ms: f64,
}

/// The result of a benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct RenderBench {
    pub info: RenderInfo,
    pub width: u32,
    pub height: u32,
    pub scenes: Vec<SceneTiming>,
}

/// Render `frames` frames (after 5 warm-up frames) of each scene, moving the camera a
/// little every frame.
pub fn bench_render(backend: BackendChoice, frames: u32) -> Result<RenderBench, RenderError> {
    let camera = Camera::vga(Intrinsics::THESIS_6_1);
    let settings = RenderSettings {
        backend,
        ..Default::default()
    };
    let mut r = Renderer::new(&camera, &settings)?;
    let h = 0.2;
    let square = [
        Point3::new(-h, -h, 0.0),
        Point3::new(h, -h, 0.0),
        Point3::new(h, h, 0.0),
        Point3::new(-h, h, 0.0),
    ];
    let scenes = [
        (
            "planar board, 4 dots (0.4 m square)",
            Scene::planar(&square, 0.02),
            Point3::new(0.0, 0.0, 0.0),
            -Vector3::y(),
            1.2,
        ),
        (
            "solid of revolution, 256 segments, 2 bands + mark",
            Scene::coaxial(Lathe::example_bottle()),
            Point3::new(0.0, 0.0, 0.09),
            -Vector3::z(),
            0.45,
        ),
    ];
    let mut out = Vec::new();
    let whole = [None, None];
    let planar = scenes[0].clone();
    let region_runs = [
        (
            "planar board, 4 regions of 81×81 px around the dots",
            40.0,
            4,
        ),
        ("planar board, 1 region of 9×9 px (the fixed cost)", 4.0, 1),
    ];
    let runs = scenes
        .into_iter()
        .zip(whole)
        .chain(region_runs.iter().map(|&(name, half, n)| {
            let (_, scene, at, up, dist) = planar.clone();
            ((name, scene, at, up, dist), Some((half, n)))
        }));
    for ((name, scene, at, up, dist), regions) in runs {
        let gpu = r.upload(&scene)?;
        let mut times = Vec::with_capacity(frames as usize);
        for i in 0..frames + 5 {
            let a = 0.01 * i as f64;
            let eye = Point3::new(
                dist * 0.5 * a.cos(),
                dist * 0.3 * a.sin() + 0.1,
                -dist * 0.8,
            ) + at.coords;
            let pose = look_at(&eye, &at, &up).expect("not parallel");
            let t = Instant::now();
            match regions {
                None => {
                    let img = r.render(&gpu, &pose)?;
                    std::hint::black_box(img.as_raw()[0]);
                }
                Some((half, n)) => {
                    let windows: Vec<Window> = square[..n]
                        .iter()
                        .filter_map(|p| {
                            let px = camera.project(&(pose.inverse() * p))?;
                            Window::around(px.x, px.y, half, camera.width, camera.height)
                        })
                        .collect();
                    let img = r.render_regions(&gpu, &pose, &windows)?;
                    std::hint::black_box(img.map(|i| i.as_raw()[0]));
                }
            }
            if i >= 5 {
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
        out.push(SceneTiming {
            scene: name.into(),
            frames,
            mean_ms: times.iter().sum::<f64>() / times.len().max(1) as f64,
            min_ms: times.iter().copied().fold(f64::INFINITY, f64::min),
        });
    }
    Ok(RenderBench {
        info: r.info().clone(),
        width: camera.width,
        height: camera.height,
        scenes: out,
    })
}
