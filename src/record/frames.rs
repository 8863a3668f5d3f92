//! Camera frame sequences: `DIR/frames/000000.png …`, one per control step.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::interrupt::Interrupt;
use crate::render::{GpuScene, RenderError, Renderer};
use crate::sensing::Occluder;

/// Why a frame could not be written.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error("{path}: cannot write the frame: {source}")]
    Write {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("{path}: cannot create the folder: {source}")]
    Folder {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// The path of frame `k` in `dir`.
pub fn frame_path(dir: &Path, k: usize) -> PathBuf {
    dir.join(format!("{k:06}.png"))
}

/// Render the camera at each `(pose, time)` and write `dir/000000.png …` (grey, linear
/// 8-bit); an `occluder` (the scene's first extra mesh, as
/// [`crate::scenario::scenario_scene`] places it) is moved to where it is at that time.
/// Returns how many frames were written: fewer than given when `interrupt` asked to
/// stop (the frames written are whole).
pub fn write_frames<'a>(
    dir: &Path,
    renderer: &mut Renderer,
    scene: &mut GpuScene,
    frames: impl IntoIterator<Item = (&'a Isometry3<f64>, f64)>,
    occluder: Option<&Occluder>,
    interrupt: Option<&Interrupt>,
) -> Result<usize, FrameError> {
    std::fs::create_dir_all(dir).map_err(|source| FrameError::Folder {
        path: dir.to_owned(),
        source,
    })?;
    let mut n = 0;
    for (pose, t) in frames {
        if crate::interrupt::requested(interrupt).is_some() {
            break;
        }
        if let Some(o) = occluder {
            scene.set_mesh_pose(0, Isometry3::from(o.centre_at(t).coords));
        }
        let img = renderer.render(scene, pose)?;
        let path = frame_path(dir, n);
        img.save(&path)
            .map_err(|source| FrameError::Write { path, source })?;
        n += 1;
    }
    Ok(n)
}
