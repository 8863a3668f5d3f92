//! `--gif FILE`: an animated GIF of the camera view (rendered when a renderer supplies
//! images, synthetic otherwise; see [`super::camera_view`]) with the planned image
//! trajectories, the executed ones, the planned positions `x_d(t)` and the measured
//! features overlaid. Frames are taken every [`GifRecorder::frame_period_s`] of
//! simulated time and play back in real time.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbaImage};

use super::camera_view::{draw_overlay, synthetic_view, Overlay};
use super::mcap_recorder::RecordError;
use crate::observe::{RunContext, RunObserver, StepExtras};
use crate::outcome::{StepRecord, Summary};

/// Default frame rate (frames per simulated second).
pub const GIF_FPS: f64 = 10.0;
/// Colour quantization speed of the encoder (1 best … 30 fastest).
const QUANTIZATION_SPEED: i32 = 30;
/// Samples of each planned path.
const PATH_SAMPLES: usize = 120;

/// Writes the GIF as the run goes; finalized by `on_end`, [`GifRecorder::finish`] or drop.
pub struct GifRecorder {
    path: PathBuf,
    encoder: Option<GifEncoder<BufWriter<File>>>,
    size: (u32, u32),
    frame_period_s: f64,
    next_frame_s: f64,
    planned_paths: Vec<Vec<[f64; 2]>>,
    executed_paths: Vec<Vec<[f64; 2]>>,
    frames: u64,
    error: Option<String>,
}

impl GifRecorder {
    /// Create the file (and its folder); `fps` frames per simulated second.
    pub fn create(path: &Path, fps: f64) -> Result<Self, RecordError> {
        let err = |reason: String| RecordError {
            path: path.to_owned(),
            reason,
        };
        if !(fps.is_finite() && fps > 0.0) {
            return Err(err(format!("frame rate must be > 0, got {fps}")));
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| err(format!("cannot create the folder: {e}")))?;
        }
        let file = File::create(path).map_err(|e| err(format!("cannot create: {e}")))?;
        let mut encoder = GifEncoder::new_with_speed(BufWriter::new(file), QUANTIZATION_SPEED);
        encoder
            .set_repeat(Repeat::Infinite)
            .map_err(|e| err(format!("cannot start the GIF: {e}")))?;
        Ok(Self {
            path: path.to_owned(),
            encoder: Some(encoder),
            size: (0, 0),
            frame_period_s: 1.0 / fps,
            next_frame_s: 0.0,
            planned_paths: Vec::new(),
            executed_paths: Vec::new(),
            frames: 0,
            error: None,
        })
    }

    /// Simulated time between frames (s).
    pub fn frame_period_s(&self) -> f64 {
        self.frame_period_s
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Finalize the file; reports the first error met. A run that ended before its
    /// first frame leaves no file (an empty one is not a GIF): `Ok(0)`.
    pub fn finish(&mut self) -> Result<u64, RecordError> {
        // Dropping the encoder writes the GIF trailer.
        self.encoder.take();
        match &self.error {
            Some(reason) => Err(RecordError {
                path: self.path.clone(),
                reason: reason.clone(),
            }),
            None if self.frames == 0 => match std::fs::remove_file(&self.path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(RecordError {
                    path: self.path.clone(),
                    reason: format!("cannot remove the empty GIF: {e}"),
                }),
                _ => Ok(0),
            },
            None => Ok(self.frames),
        }
    }
}

impl RunObserver for GifRecorder {
    fn on_start(&mut self, ctx: &RunContext<'_>) {
        let cam = &ctx.scenario.camera;
        self.size = (cam.width, cam.height);
        if let Some(plan) = ctx.plan {
            let tf = plan.duration();
            self.planned_paths = vec![Vec::with_capacity(PATH_SAMPLES); plan.point_count()];
            for i in 0..PATH_SAMPLES {
                let t = tf * i as f64 / (PATH_SAMPLES - 1) as f64;
                for (j, p) in plan.pixels(t).iter().enumerate() {
                    self.planned_paths[j].push([p.x, p.y]);
                }
            }
        }
    }

    fn on_step(&mut self, step: &StepRecord, extras: &StepExtras<'_>) {
        if self.executed_paths.len() != step.measured_px.len() {
            self.executed_paths = vec![Vec::new(); step.measured_px.len()];
        }
        for (path, p) in self.executed_paths.iter_mut().zip(&step.measured_px) {
            path.push(*p);
        }
        if step.time_s + 1e-9 < self.next_frame_s || self.encoder.is_none() {
            return;
        }
        self.next_frame_s += self.frame_period_s;
        let mut img = match extras.image {
            Some(i) => i.to_rgb(),
            None => image::DynamicImage::ImageLuma8(synthetic_view(
                self.size.0,
                self.size.1,
                &step.measured_px,
            ))
            .to_rgb8(),
        };
        draw_overlay(
            &mut img,
            &Overlay {
                planned_paths: &self.planned_paths,
                executed_paths: &self.executed_paths,
                planned: &step.planned_px,
                measured: &step.measured_px,
                ellipses: extras.ellipses,
            },
        );
        let rgba: RgbaImage = image::DynamicImage::ImageRgb8(img).to_rgba8();
        let delay = Delay::from_numer_denom_ms((self.frame_period_s * 1000.0).round() as u32, 1);
        if let Some(enc) = self.encoder.as_mut() {
            match enc.encode_frame(Frame::from_parts(rgba, 0, 0, delay)) {
                Ok(()) => self.frames += 1,
                Err(e) => {
                    self.error
                        .get_or_insert(format!("cannot write a frame: {e}"));
                    self.encoder = None;
                }
            }
        }
    }

    fn on_end(&mut self, _summary: &Summary) {
        let _ = self.finish();
    }
}
