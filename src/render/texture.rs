//! Textured planes (natural targets, thesis §6.2.3): the image's mipmap chain, its
//! upload, the sampler (trilinear, anisotropic) and the pipeline of
//! `shaders/textured.wgsl`. Filtered, mipmapped sampling keeps a texture seen from afar
//! or at a grazing angle from aliasing (no shimmer as the camera moves).

use image::{RgbImage, RgbaImage};

use super::device::RenderError;
use super::target::{colour_target, depth_state};

/// The most anisotropic samples per pixel (wgpu's upper bound).
const ANISOTROPY: u16 = 16;

/// The mipmap chain of `image`: level 0 the image itself (opaque RGBA), each next level
/// half the size of the one before (rounded down, at least 1, as wgpu sizes levels),
/// every texel the mean of the level above over the texel's own footprint (a box filter
/// on the linear values, with fractional weights where an odd size does not halve).
pub fn mip_chain(image: &RgbImage) -> Vec<RgbaImage> {
    let (w, h) = image.dimensions();
    let mut levels = vec![RgbaImage::from_fn(w, h, |x, y| {
        let p = image.get_pixel(x, y).0;
        image::Rgba([p[0], p[1], p[2], 255])
    })];
    while let Some(last) = levels.last() {
        let (w, h) = last.dimensions();
        if w == 1 && h == 1 {
            break;
        }
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let (cols, rows) = (footprints(w, nw), footprints(h, nh));
        let next = RgbaImage::from_fn(nw, nh, |x, y| {
            let mut sum = [0.0f64; 4];
            for &(sy, wy) in &rows[y as usize] {
                for &(sx, wx) in &cols[x as usize] {
                    let p = last.get_pixel(sx, sy).0;
                    for (s, v) in sum.iter_mut().zip(p) {
                        *s += wx * wy * v as f64;
                    }
                }
            }
            image::Rgba(sum.map(|s| s.round().clamp(0.0, 255.0) as u8))
        });
        levels.push(next);
    }
    levels
}

/// For each of `n` destination texels along an axis of `src` source texels, the source
/// texels its footprint `[k, k + 1) · src / n` overlaps and their weights (summing to 1).
fn footprints(src: u32, n: u32) -> Vec<Vec<(u32, f64)>> {
    let r = src as f64 / n as f64;
    (0..n)
        .map(|k| {
            let (a, b) = (k as f64 * r, (k + 1) as f64 * r);
            (a.floor() as u32..(b.ceil() as u32).min(src))
                .filter_map(|s| {
                    let overlap = (b.min(s as f64 + 1.0) - a.max(s as f64)).max(0.0);
                    (overlap > 0.0).then_some((s, overlap / r))
                })
                .collect()
        })
        .collect()
}

/// The GPU side of textured planes, created once per renderer.
pub struct TexturePipeline {
    pub pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

impl TexturePipeline {
    /// The pipeline of `shaders/textured.wgsl` on the renderer's frame and draw layouts
    /// (group 0, 1) and a texture + sampler group (2), with the surface pipelines'
    /// vertex format, depth test and colour target.
    pub fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        draw_layout: &wgpu::BindGroupLayout,
        vertex_stride: u64,
    ) -> TexturePipeline {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("textured.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/textured.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("texture"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("textured"),
            bind_group_layouts: &[Some(frame_layout), Some(draw_layout), Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("textured"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: vertex_stride,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(depth_state(wgpu::CompareFunction::Less)),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_textured"),
                compilation_options: Default::default(),
                targets: &[colour_target()],
            }),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("texture"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            anisotropy_clamp: ANISOTROPY,
            ..Default::default()
        });
        TexturePipeline {
            pipeline,
            layout,
            sampler,
        }
    }

    /// Upload `image` with its mipmap chain; the bind group of group 2.
    pub fn upload(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        image: &RgbImage,
    ) -> Result<wgpu::BindGroup, RenderError> {
        let (w, h) = image.dimensions();
        let limit = device.limits().max_texture_dimension_2d;
        if w == 0 || h == 0 || w > limit || h > limit {
            return Err(RenderError::Config(format!(
                "a {w}×{h} texture is outside the adapter's sizes (1 to {limit} pixels a side)"
            )));
        }
        let levels = mip_chain(image);
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("picture"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: levels.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (level, l) in levels.iter().enumerate() {
            let (lw, lh) = l.dimensions();
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: level as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                l.as_raw(),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 * lw),
                    rows_per_image: Some(lh),
                },
                wgpu::Extent3d {
                    width: lw,
                    height: lh,
                    depth_or_array_layers: 1,
                },
            );
        }
        let view = texture.create_view(&Default::default());
        Ok(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("picture"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chain_halves_down_to_one_texel_and_keeps_the_mean() {
        let image = RgbImage::from_fn(37, 20, |x, y| {
            image::Rgb([(x * 7 % 256) as u8, (y * 13 % 256) as u8, 128])
        });
        let chain = mip_chain(&image);
        let sizes: Vec<_> = chain.iter().map(|l| l.dimensions()).collect();
        assert_eq!(
            sizes,
            vec![(37, 20), (18, 10), (9, 5), (4, 2), (2, 1), (1, 1)]
        );
        let mean = |l: &RgbaImage| {
            l.pixels().map(|p| p.0[0] as f64).sum::<f64>() / (l.width() * l.height()) as f64
        };
        // Every level keeps the mean up to its texels' rounding.
        let m0 = mean(&chain[0]);
        for l in &chain {
            assert!((mean(l) - m0).abs() < 0.5, "{} vs {m0}", mean(l));
            assert!(l.pixels().all(|p| p.0[3] == 255));
        }
    }

    #[test]
    fn a_checkerboard_averages_to_grey() {
        let image = RgbImage::from_fn(64, 64, |x, y| {
            let v = if (x + y) % 2 == 0 { 0 } else { 200 };
            image::Rgb([v, v, v])
        });
        let chain = mip_chain(&image);
        assert!(chain[1].pixels().all(|p| p.0[0] == 100));
    }
}
