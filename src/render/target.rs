//! The offscreen render target: a linear `Rgba8Unorm` colour texture (no sRGB
//! conversion: 8-bit values are linear intensities), a `Depth32Float` depth buffer and a
//! readback buffer whose rows are padded to 256 bytes. All created once per size.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;

use image::{GrayImage, RgbImage};

use super::device::RenderError;
use crate::vision::Window;

/// Colour format of the frames: linear 8-bit RGBA.
pub const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Depth format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The depth test of a pipeline drawing into the offscreen target: depth written,
/// compared by `compare`.
pub fn depth_state(compare: wgpu::CompareFunction) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(true),
        depth_compare: Some(compare),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

/// The colour target of a pipeline drawing into the offscreen target (no blending).
pub fn colour_target() -> Option<wgpu::ColorTargetState> {
    Some(wgpu::ColorTargetState {
        format: COLOUR_FORMAT,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })
}

/// Colour + depth attachments and the readback buffer of one image size.
pub struct OffscreenTarget {
    pub width: u32,
    pub height: u32,
    colour: wgpu::Texture,
    pub colour_view: wgpu::TextureView,
    pub depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
    mapped: Arc<AtomicU8>,
}

impl OffscreenTarget {
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> Self {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let colour = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("colour"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOUR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let depth = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded_row = (4 * width).div_ceil(align) * align;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: padded_row as u64 * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        OffscreenTarget {
            width,
            height,
            colour_view: colour.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            colour,
            readback,
            padded_row,
            mapped: Arc::new(AtomicU8::new(0)),
        }
    }

    /// Record the copy of the colour texture into the readback buffer.
    pub fn encode_copy(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.colour,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
    }

    /// Record the copies of the rectangles `rects` of the colour texture, one after the
    /// other in the readback buffer (each with its rows padded to 256 bytes).
    /// `false` (nothing recorded) when they do not fit in the buffer of one whole frame.
    pub fn encode_copy_rects(&self, encoder: &mut wgpu::CommandEncoder, rects: &[Window]) -> bool {
        if self.rects_size(rects) > self.readback.size() {
            return false;
        }
        let mut offset = 0;
        for r in rects {
            let row = Self::padded(r.width());
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &self.colour,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: r.x0,
                        y: r.y0,
                        z: 0,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &self.readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset,
                        bytes_per_row: Some(row),
                        rows_per_image: Some(r.height()),
                    },
                },
                wgpu::Extent3d {
                    width: r.width(),
                    height: r.height(),
                    depth_or_array_layers: 1,
                },
            );
            offset += row as u64 * r.height() as u64;
        }
        true
    }

    /// Bytes of the readback buffer that the copies of `rects` take.
    fn rects_size(&self, rects: &[Window]) -> u64 {
        rects
            .iter()
            .map(|r| Self::padded(r.width()) as u64 * r.height() as u64)
            .sum()
    }

    /// The bytes of a row of `width` RGBA pixels, padded for a buffer copy.
    fn padded(width: u32) -> u32 {
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        (4 * width).div_ceil(align) * align
    }

    /// Wait for the copies of [`Self::encode_copy_rects`], then write the luminance of
    /// those rectangles into `out` (its other pixels are left as they were).
    pub fn read_grey_rects_into(
        &self,
        device: &wgpu::Device,
        rects: &[Window],
        out: &mut GrayImage,
    ) -> Result<(), RenderError> {
        debug_assert_eq!(out.dimensions(), (self.width, self.height));
        let w = self.width as usize;
        let dst: &mut [u8] = out;
        self.with_mapped(device, self.rects_size(rects), |data| {
            let mut offset = 0;
            for r in rects {
                let row = Self::padded(r.width()) as usize;
                let n = r.width() as usize;
                for (i, y) in (r.y0..r.y1).enumerate() {
                    let src = &data[offset + i * row..][..4 * n];
                    let start = y as usize * w + r.x0 as usize;
                    for (g, p) in dst[start..][..n].iter_mut().zip(src.chunks_exact(4)) {
                        *g = super::effects::luma(p[0], p[1], p[2]);
                    }
                }
                offset += row * r.height() as usize;
            }
        })
    }

    /// Wait for the copy, then unpack the padded RGBA rows into `out` (same size; its
    /// buffer is reused).
    pub fn read_into(&self, device: &wgpu::Device, out: &mut RgbImage) -> Result<(), RenderError> {
        debug_assert_eq!(out.dimensions(), (self.width, self.height));
        let w = self.width as usize;
        let dst: &mut [u8] = out;
        self.with_rows(device, |row, src| {
            for (d, s) in dst[row * 3 * w..][..3 * w]
                .chunks_exact_mut(3)
                .zip(src.chunks_exact(4))
            {
                d[0] = s[0];
                d[1] = s[1];
                d[2] = s[2];
            }
        })
    }

    /// Wait for the copy, then write the Rec. 709 luminance of the RGBA rows into
    /// `out` (the same integer weights as [`super::effects::luminance`], so a grey
    /// frame equals the luminance of the colour frame), without an RGB intermediate.
    pub fn read_grey_into(
        &self,
        device: &wgpu::Device,
        out: &mut GrayImage,
    ) -> Result<(), RenderError> {
        debug_assert_eq!(out.dimensions(), (self.width, self.height));
        let w = self.width as usize;
        let dst: &mut [u8] = out;
        self.with_rows(device, |row, src| {
            for (g, p) in dst[row * w..][..w].iter_mut().zip(src.chunks_exact(4)) {
                *g = super::effects::luma(p[0], p[1], p[2]);
            }
        })
    }

    /// Map the readback buffer and hand every row's `4 · width` RGBA bytes to `f`.
    fn with_rows(
        &self,
        device: &wgpu::Device,
        mut f: impl FnMut(usize, &[u8]),
    ) -> Result<(), RenderError> {
        let (w, row) = (self.width as usize, self.padded_row as usize);
        self.with_mapped(device, self.readback.size(), |data| {
            for r in 0..self.height as usize {
                f(r, &data[r * row..][..4 * w]);
            }
        })
    }

    /// Map the first `size` bytes of the readback buffer (after the submitted copies)
    /// and hand them to `f`.
    fn with_mapped(
        &self,
        device: &wgpu::Device,
        size: u64,
        f: impl FnOnce(&[u8]),
    ) -> Result<(), RenderError> {
        if size == 0 {
            return Ok(());
        }
        let slice = self.readback.slice(..size);
        // 0: pending, 1: mapped, 2: failed (an Arc clone, no allocation per frame).
        self.mapped.store(0, Ordering::SeqCst);
        let flag = self.mapped.clone();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            flag.store(if r.is_ok() { 1 } else { 2 }, Ordering::SeqCst);
        });
        device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        if self.mapped.load(Ordering::SeqCst) != 1 {
            return Err(RenderError::Readback(
                "the readback buffer could not be mapped".into(),
            ));
        }
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Readback(format!("{e:?}")))?;
            f(&data);
        }
        self.readback.unmap();
        Ok(())
    }
}
