//! The background of a frame drawn only in regions ([`super::Renderer::render_regions`]):
//! the background colour and the far depth written where each region's scissor lets
//! them, instead of clearing the whole colour and depth attachments.
//!
//! A render pass's clear writes every pixel of both attachments whatever the scissor, and
//! on a software rasterizer (llvmpipe, lavapipe) that is most of a tracked frame's cost:
//! four 81×81 regions of a 640×480 frame are 9 % of its pixels. The pass of a region
//! frame loads the attachments instead and draws one full-viewport triangle per region
//! with this pipeline (depth test `Always`, the fragment's depth 1.0, the clear's value),
//! so each region starts as a cleared frame would.

use bytemuck::{Pod, Zeroable};

use super::target::{colour_target, depth_state};

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct BackgroundUniform {
    colour: [f32; 4],
}

/// The pipeline, uniform and bind group of a region's background.
pub(crate) struct RegionBackground {
    pipeline: wgpu::RenderPipeline,
    buffer: wgpu::Buffer,
    group: wgpu::BindGroup,
}

impl RegionBackground {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("background.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/background.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("background"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("background"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("background"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_background"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(depth_state(wgpu::CompareFunction::Always)),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_background"),
                compilation_options: Default::default(),
                targets: &[colour_target()],
            }),
            multiview_mask: None,
            cache: None,
        });
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("background uniform"),
            size: std::mem::size_of::<BackgroundUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("background"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.as_entire_binding(),
            }],
        });
        RegionBackground {
            pipeline,
            buffer,
            group,
        }
    }

    /// The colour of the next frame's regions (8-bit levels, as the clear stores them).
    pub(crate) fn set_colour(&self, queue: &wgpu::Queue, rgb8: [u8; 3]) {
        let c = rgb8.map(|v| v as f32 / 255.0);
        let u = BackgroundUniform {
            colour: [c[0], c[1], c[2], 1.0],
        };
        queue.write_buffer(&self.buffer, 0, bytemuck::bytes_of(&u));
    }

    /// Fill the pass's current scissor rectangle with the background (its bind group 0
    /// is left bound: set the frame's again before drawing).
    pub(crate) fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        pass.draw(0..3, 0..1);
    }
}
