//! The renderer: one device, one pipeline per topology, one offscreen target and its
//! readback buffer, created once; per frame only uniforms are written. A scene is
//! uploaded once ([`Renderer::upload`]) and drawn from any camera pose:
//!
//! ```no_run
//! # use servocell::render::{Renderer, RenderSettings, Scene};
//! # fn f(camera: &servocell::geometry::Camera, points: &[nalgebra::Point3<f64>],
//! #      target_from_camera: &nalgebra::Isometry3<f64>) -> Result<(), servocell::render::RenderError> {
//! let mut renderer = Renderer::new(camera, &RenderSettings::default())?;
//! let scene = renderer.upload(&Scene::planar(points, 0.01))?;
//! let image = renderer.render(&scene, target_from_camera)?; // &GrayImage, reused
//! # Ok(()) }
//! ```

use bytemuck::{Pod, Zeroable};
use image::{GrayImage, RgbImage};
use nalgebra::{Isometry3, Matrix4};

use super::background::RegionBackground;
use super::device::{BackendChoice, Gpu, RenderError, RenderInfo};
use super::dot_image::DotImage;
use super::effects::{luminance, DistortionRemap, PixelNoise};
use super::mesh::{Mesh, Topology};
use super::projection::clip_from_camera;
use super::scene::{Rgb, Scene, MAX_BANDS, MAX_DOTS};
use super::target::{colour_target, depth_state, OffscreenTarget};
use super::texture::TexturePipeline;
use crate::geometry::Camera;
use crate::vision::Window;

/// How frames are made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    pub backend: BackendChoice,
    /// Near and far clipping distances along the optical axis (m).
    pub near: f64,
    pub far: f64,
    /// σ of the Gaussian noise on every pixel value, in 8-bit levels (0: none).
    pub noise_levels: f64,
    /// Seed of the noise.
    pub seed: u64,
    /// Apply the camera's lens distortion (when it has one) by remapping.
    pub distortion: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            backend: BackendChoice::Auto,
            near: 0.01,
            far: 100.0,
            noise_levels: 0.0,
            seed: 0,
            distortion: true,
        }
    }
}

/// Size of a board's dot uniforms: three `vec4` per dot (see `Renderer::dot_uniforms`).
const DOT_UNIFORM_BYTES: u64 = (3 * 16 * MAX_DOTS) as u64;

/// Materials of `shaders/surface.wgsl`.
const MATERIAL_PLAIN: f32 = 0.0;
const MATERIAL_BOARD: f32 = 1.0;
const MATERIAL_LATHE: f32 = 2.0;
const MATERIAL_UNLIT: f32 = 3.0;
/// The textured plane of `shaders/textured.wgsl`.
const MATERIAL_TEXTURED: f32 = 4.0;

/// The pipeline of a draw: its material's fragment entry point (lines are unlit); a
/// board with a sliver among its dots in this frame has its own.
fn pipeline_index(topology: Topology, material: f32, slivers: bool) -> usize {
    match topology {
        Topology::Lines => 4,
        Topology::Triangles if slivers && material == MATERIAL_BOARD => 5,
        Topology::Triangles if material == MATERIAL_TEXTURED => 6,
        Topology::Triangles => (material.round() as usize).min(3),
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FrameUniform {
    clip_from_view: [[f32; 4]; 4],
    light_dir: [f32; 4],
    light: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct DrawUniform {
    view_from_model: [[f32; 4]; 4],
    base_colour: [f32; 4],
    paint_colour: [f32; 4],
    mark_colour: [f32; 4],
    params: [f32; 4],
    bands: [[f32; 4]; MAX_BANDS],
    mark: [f32; 4],
    mark_end: [f32; 4],
    /// Textured planes (`shaders/textured.wgsl`; the surface shader reads the fields
    /// above only): the rectangle's `(min.x, min.y, 1 / width, 1 / height)`.
    uv: [f32; 4],
    /// Textured planes: specular strength and exponent.
    surface: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
}

/// One uploaded mesh with its material.
struct GpuDraw {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    count: u32,
    topology: Topology,
    uniform: wgpu::Buffer,
    group: wgpu::BindGroup,
    target_from_model: Isometry3<f64>,
    draw: DrawUniform,
    /// A board's dots (centre x, y and radius in the model plane), which is the
    /// marker, and their buffer, which receives each dot's image every frame (see
    /// [`Renderer::dot_uniforms`]).
    dots: Option<BoardDots>,
    /// A textured plane's texture and sampler (group 2).
    picture: Option<wgpu::BindGroup>,
}

/// The dots of a board draw.
struct BoardDots {
    dots: Vec<[f64; 3]>,
    marker: Option<usize>,
    buffer: wgpu::Buffer,
}

/// A scene uploaded to the GPU by [`Renderer::upload`]; draw it with the renderer that
/// made it.
pub struct GpuScene {
    draws: Vec<GpuDraw>,
    background: Rgb,
    light: super::scene::Light,
    /// Index in `draws` of each of the scene's `meshes`.
    mesh_draws: Vec<usize>,
    /// Index in `draws` of each of the scene's `textures`.
    texture_draws: Vec<usize>,
}

impl GpuScene {
    /// Move the `k`-th of the scene's extra meshes (`Scene::meshes`) to `target_from_mesh`
    /// for the next frames (moving objects: an occluder, robot links). `false` when
    /// there is no such mesh.
    pub fn set_mesh_pose(&mut self, k: usize, target_from_mesh: Isometry3<f64>) -> bool {
        match self.mesh_draws.get(k) {
            Some(&i) => {
                self.draws[i].target_from_model = target_from_mesh;
                true
            }
            None => false,
        }
    }

    /// Set the gain of the `k`-th of the scene's textured planes (`Scene::textures`) for
    /// the next frames (an illumination change). `false` when there is no such plane or
    /// the gain is not finite and ≥ 0.
    pub fn set_texture_gain(&mut self, k: usize, gain: f64) -> bool {
        match self.texture_draws.get(k) {
            Some(&i) if gain.is_finite() && gain >= 0.0 => {
                self.draws[i].draw.base_colour = rgba([gain; 3]);
                true
            }
            _ => false,
        }
    }
}

/// The headless renderer of one camera (intrinsics, image size, distortion).
pub struct Renderer {
    gpu: Gpu,
    camera: Camera,
    /// The pinhole camera actually rasterized (with a margin when distortion is on).
    raster: Camera,
    settings: RenderSettings,
    target: OffscreenTarget,
    /// Triangles with the plain, board, lathe and unlit materials; unlit lines; the
    /// board with slivers; the textured plane (`pipeline_index`).
    pipelines: Vec<wgpu::RenderPipeline>,
    textured: TexturePipeline,
    /// The background of a frame drawn in regions (no whole-frame clear).
    region_background: RegionBackground,
    draw_layout: wgpu::BindGroupLayout,
    frame_buffer: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    no_dots: wgpu::Buffer,
    clip: Matrix4<f64>,
    remap: Option<DistortionRemap>,
    noise: Option<PixelNoise>,
    raw: RgbImage,
    rgb: RgbImage,
    grey: GrayImage,
    /// The uniforms of a board's dots (reused every frame).
    dot_slots: Vec<[f32; 4]>,
    /// The pipeline of each draw of the frame (reused).
    draw_pipelines: Vec<usize>,
}

impl Renderer {
    /// Open a device (see [`BackendChoice`]) and create the pipelines and targets.
    pub fn new(camera: &Camera, settings: &RenderSettings) -> Result<Self, RenderError> {
        if !(settings.near > 0.0 && settings.far > settings.near && settings.far.is_finite()) {
            return Err(RenderError::Config(format!(
                "clipping planes must satisfy 0 < near < far, got near = {}, far = {}",
                settings.near, settings.far
            )));
        }
        camera.intrinsics.check().map_err(RenderError::Config)?;
        let gpu = Gpu::new(settings.backend)?;
        let remap = if settings.distortion {
            DistortionRemap::new(camera)
        } else {
            None
        };
        let raster = match &remap {
            Some(r) => r.ideal.clone(),
            None => Camera {
                distortion: None,
                ..camera.clone()
            },
        };
        let limit = gpu.device.limits().max_texture_dimension_2d;
        if raster.width > limit || raster.height > limit {
            return Err(RenderError::Config(format!(
                "a {}×{} image exceeds the adapter's limit of {limit} pixels",
                raster.width, raster.height
            )));
        }
        let device = &gpu.device;
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("surface.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/surface.wgsl").into()),
        });
        let uniform_entry = |binding, visibility| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let vf = wgpu::ShaderStages::VERTEX_FRAGMENT;
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[uniform_entry(0, vf)],
        });
        let draw_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("draw"),
            entries: &[
                uniform_entry(0, vf),
                uniform_entry(1, wgpu::ShaderStages::FRAGMENT),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("surface"),
            bind_group_layouts: &[Some(&frame_layout), Some(&draw_layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let make_pipeline = |topology, fragment: &str| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("surface"),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attributes,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(depth_state(wgpu::CompareFunction::Less)),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fragment),
                    compilation_options: Default::default(),
                    targets: &[colour_target()],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        // One pipeline per material (see shaders/surface.wgsl), in the order of
        // `pipeline_index`.
        let tri = wgpu::PrimitiveTopology::TriangleList;
        let mut pipelines = vec![
            make_pipeline(tri, "fs_plain"),
            make_pipeline(tri, "fs_board"),
            make_pipeline(tri, "fs_lathe"),
            make_pipeline(tri, "fs_unlit"),
            make_pipeline(wgpu::PrimitiveTopology::LineList, "fs_unlit"),
            make_pipeline(tri, "fs_board_slivers"),
        ];
        let textured = TexturePipeline::new(
            device,
            &frame_layout,
            &draw_layout,
            std::mem::size_of::<Vertex>() as u64,
        );
        pipelines.push(textured.pipeline.clone());
        let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniform"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        let no_dots = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("no dots"),
            size: DOT_UNIFORM_BYTES,
            usage: wgpu::BufferUsages::UNIFORM,
            mapped_at_creation: false,
        });
        let target = OffscreenTarget::new(device, raster.width, raster.height);
        let clip = clip_from_camera(
            &raster.intrinsics,
            raster.width,
            raster.height,
            settings.near,
            settings.far,
        );
        Ok(Renderer {
            raw: RgbImage::new(raster.width, raster.height),
            rgb: RgbImage::new(camera.width, camera.height),
            grey: GrayImage::new(camera.width, camera.height),
            dot_slots: Vec::with_capacity(3 * MAX_DOTS),
            draw_pipelines: Vec::new(),
            noise: PixelNoise::new(settings.noise_levels, settings.seed),
            camera: camera.clone(),
            raster,
            settings: *settings,
            target,
            pipelines,
            textured,
            region_background: RegionBackground::new(device),
            draw_layout,
            frame_buffer,
            frame_group,
            no_dots,
            clip,
            remap,
            gpu,
        })
    }

    /// Which adapter and backend render the frames.
    pub fn info(&self) -> &RenderInfo {
        &self.gpu.info
    }

    /// The camera whose images this renderer makes.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Upload a scene's meshes and materials (once; then draw it from any pose).
    pub fn upload(&self, scene: &Scene) -> Result<GpuScene, RenderError> {
        scene.check().map_err(RenderError::Config)?;
        let mut draws = Vec::new();
        let base = |colour: Rgb, material: f32| DrawUniform {
            view_from_model: [[0.0; 4]; 4],
            base_colour: rgba(colour),
            paint_colour: [0.0; 4],
            mark_colour: [0.0; 4],
            params: [material, 0.0, 0.0, 0.0],
            bands: [[0.0; 4]; MAX_BANDS],
            mark: [0.0; 4],
            mark_end: [0.0; 4],
            uv: [0.0; 4],
            surface: [0.0; 4],
        };
        for board in &scene.boards {
            let mut d = base(board.colour, MATERIAL_BOARD);
            d.paint_colour = rgba(board.dot_colour);
            d.mark_colour = rgba(board.marker_colour);
            d.params[1] = board.dots.len() as f32;
            let dots: Vec<[f64; 3]> = board
                .dots
                .iter()
                .map(|d| [d.centre.x, d.centre.y, d.radius])
                .collect();
            draws.push(self.make_draw(&board.mesh(), board.pose, d, Some((dots, board.marker))));
        }
        if let Some(lathe) = &scene.lathe {
            let mesh = lathe
                .mesh()
                .map_err(|e| RenderError::Config(format!("lathe profile: {e}")))?;
            let mut d = base(lathe.colour, MATERIAL_LATHE);
            d.paint_colour = rgba(lathe.band_colour);
            d.mark_colour = rgba(lathe.mark_colour);
            d.params[2] = lathe.bands.len() as f32;
            d.params[3] = (1.0 / (std::f64::consts::PI / lathe.segments as f64).cos()) as f32;
            for (slot, b) in d.bands.iter_mut().zip(&lathe.bands) {
                let max_radius = b.max_radius.min(f32::MAX as f64) as f32;
                *slot = [b.height as f32, b.half_width as f32, max_radius, 0.0];
            }
            if let Some(m) = lathe.mark {
                d.mark = [
                    m.from.x as f32,
                    m.from.y as f32,
                    m.from.z as f32,
                    m.radius as f32,
                ];
                d.mark_end = [m.to.x as f32, m.to.y as f32, m.to.z as f32, 0.0];
            }
            draws.push(self.make_draw(&mesh, Isometry3::identity(), d, None));
        }
        let mut texture_draws = Vec::with_capacity(scene.textures.len());
        for t in &scene.textures {
            let mut d = base([t.gain; 3], MATERIAL_TEXTURED);
            let size = t.max - t.min;
            d.uv = [
                t.min.x as f32,
                t.min.y as f32,
                (1.0 / size.x) as f32,
                (1.0 / size.y) as f32,
            ];
            d.surface = [t.specular as f32, t.shininess as f32, 0.0, 0.0];
            let picture = self
                .textured
                .upload(&self.gpu.device, &self.gpu.queue, &t.image)?;
            texture_draws.push(draws.len());
            let mut draw = self.make_draw(&t.mesh(), t.pose, d, None);
            draw.picture = Some(picture);
            draws.push(draw);
        }
        let mut mesh_draws = Vec::with_capacity(scene.meshes.len());
        for m in &scene.meshes {
            mesh_draws.push(draws.len());
            let material = if m.lit && m.mesh.topology == Topology::Triangles {
                MATERIAL_PLAIN
            } else {
                MATERIAL_UNLIT
            };
            draws.push(self.make_draw(&m.mesh, m.target_from_mesh, base(m.colour, material), None));
        }
        Ok(GpuScene {
            draws,
            mesh_draws,
            texture_draws,
            background: scene.background,
            light: scene.light,
        })
    }

    fn make_draw(
        &self,
        mesh: &Mesh,
        target_from_model: Isometry3<f64>,
        draw: DrawUniform,
        dots: Option<(Vec<[f64; 3]>, Option<usize>)>,
    ) -> GpuDraw {
        use wgpu::util::DeviceExt;
        let device = &self.gpu.device;
        let vertices: Vec<Vertex> = mesh
            .positions
            .iter()
            .zip(&mesh.normals)
            .map(|(p, n)| Vertex {
                position: [p.x as f32, p.y as f32, p.z as f32],
                normal: [n.x as f32, n.y as f32, n.z as f32],
            })
            .collect();
        let vb = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let ib = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&mesh.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("draw uniform"),
            contents: bytemuck::bytes_of(&draw),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let dots_buffer = dots.as_ref().map(|_| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("dots"),
                size: DOT_UNIFORM_BYTES,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("draw"),
            layout: &self.draw_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: dots_buffer
                        .as_ref()
                        .unwrap_or(&self.no_dots)
                        .as_entire_binding(),
                },
            ],
        });
        GpuDraw {
            vertices: vb,
            indices: ib,
            count: mesh.indices.len() as u32,
            topology: mesh.topology,
            uniform,
            group,
            target_from_model,
            draw,
            dots: dots
                .zip(dots_buffer)
                .map(|((dots, marker), buffer)| BoardDots {
                    dots,
                    marker,
                    buffer,
                }),
            picture: None,
        }
    }

    /// The dots' uniforms for the frame ([`super::dot_image`]): for dot `i` of a board
    /// in z = 0 of its model frame seen from `view_from_model`, slot `i` holds its
    /// screen box `(u0, v0, u1, v1)` (empty: not drawn), slot `MAX_DOTS + i` the
    /// ellipse's centre and `A₀₀, A₀₁`, slot `2 MAX_DOTS + i` `A₁₁`, the weight of the
    /// sliver coverage and the marker flag. Returns whether a dot is (partly) a sliver.
    fn dot_uniforms(
        &self,
        view_from_model: &Isometry3<f64>,
        board: &BoardDots,
        out: &mut Vec<[f32; 4]>,
    ) -> bool {
        let mut slivers = false;
        // Sized once; the shader reads only the slots of the board's dots.
        out.resize(3 * MAX_DOTS, [0.0; 4]);
        for (i, dot) in board.dots.iter().enumerate() {
            let marker = if board.marker == Some(i) { 1.0 } else { 0.0 };
            match DotImage::new(
                &self.raster.intrinsics,
                view_from_model,
                dot,
                self.settings.near,
            ) {
                Some(e) => {
                    let sliver = e.sliver_weight();
                    slivers |= sliver > 0.0;
                    out[i] = e.bbox.map(|v| v as f32);
                    out[MAX_DOTS + i] = [
                        e.centre.x as f32,
                        e.centre.y as f32,
                        e.a[(0, 0)] as f32,
                        e.a[(0, 1)] as f32,
                    ];
                    out[2 * MAX_DOTS + i] = [e.a[(1, 1)] as f32, sliver as f32, marker, 0.0];
                }
                None => out[i] = [1.0, 1.0, -1.0, -1.0],
            }
        }
        slivers
    }

    /// Encode and submit the frame and the copy of its colour target: the whole frame,
    /// or with `regions` only those rectangles (scissored draws, copies of the
    /// rectangles; `false` when they do not fit the readback buffer, nothing submitted).
    fn submit(
        &mut self,
        scene: &GpuScene,
        target_from_camera: &Isometry3<f64>,
        regions: Option<&[Window]>,
    ) -> bool {
        let camera_from_target = target_from_camera.inverse();
        let light = camera_from_target.rotation * scene.light.direction;
        let frame = FrameUniform {
            clip_from_view: self.clip.cast::<f32>().into(),
            light_dir: [light.x as f32, light.y as f32, light.z as f32, 0.0],
            light: [
                scene.light.ambient as f32,
                scene.light.diffuse as f32,
                0.0,
                0.0,
            ],
        };
        let queue = &self.gpu.queue;
        queue.write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&frame));
        // The background in 8-bit levels, the same for the clear and a region's fill.
        let bg = rgb8(scene.background);
        if regions.is_some() {
            self.region_background.set_colour(queue, bg);
        }
        let mut pipelines = std::mem::take(&mut self.draw_pipelines);
        pipelines.clear();
        for d in &scene.draws {
            let view_from_model = (camera_from_target * d.target_from_model).to_homogeneous();
            let mut u = d.draw;
            u.view_from_model = view_from_model.cast::<f32>().into();
            queue.write_buffer(&d.uniform, 0, bytemuck::bytes_of(&u));
            let mut slivers = false;
            if let Some(board) = &d.dots {
                let view_from_model = camera_from_target * d.target_from_model;
                let mut slots = std::mem::take(&mut self.dot_slots);
                slivers = self.dot_uniforms(&view_from_model, board, &mut slots);
                // The three slots of every dot, not the whole table.
                let n = board.dots.len();
                for k in 0..3 {
                    let at = k * MAX_DOTS;
                    queue.write_buffer(
                        &board.buffer,
                        (16 * at) as u64,
                        bytemuck::cast_slice(&slots[at..at + n]),
                    );
                }
                self.dot_slots = slots;
            }
            pipelines.push(pipeline_index(d.topology, d.draw.params[0], slivers));
        }
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        {
            let level = |v: u8| v as f64 / 255.0;
            // A whole frame is cleared; a frame of regions keeps the attachments and has
            // each region filled with the background (`render::background`).
            let (colour_load, depth_load) = match regions {
                None => (
                    wgpu::LoadOp::Clear(wgpu::Color {
                        r: level(bg[0]),
                        g: level(bg[1]),
                        b: level(bg[2]),
                        a: 1.0,
                    }),
                    wgpu::LoadOp::Clear(1.0),
                ),
                Some(_) => (wgpu::LoadOp::Load, wgpu::LoadOp::Load),
            };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("frame"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.target.colour_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: colour_load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.target.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: depth_load,
                        // Kept for the next frame of regions to load (a discarded depth
                        // would be cleared whole by wgpu before a load).
                        store: match regions {
                            None => wgpu::StoreOp::Discard,
                            Some(_) => wgpu::StoreOp::Store,
                        },
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.frame_group, &[]);
            let whole = [Window {
                x0: 0,
                y0: 0,
                x1: self.target.width,
                y1: self.target.height,
            }];
            for r in regions.unwrap_or(&whole) {
                pass.set_scissor_rect(r.x0, r.y0, r.width(), r.height());
                if regions.is_some() {
                    self.region_background.draw(&mut pass);
                    pass.set_bind_group(0, &self.frame_group, &[]);
                }
                for (d, &p) in scene.draws.iter().zip(&pipelines) {
                    pass.set_pipeline(&self.pipelines[p]);
                    pass.set_bind_group(1, &d.group, &[]);
                    if let Some(picture) = &d.picture {
                        pass.set_bind_group(2, picture, &[]);
                    }
                    pass.set_vertex_buffer(0, d.vertices.slice(..));
                    pass.set_index_buffer(d.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..d.count, 0, 0..1);
                }
            }
        }
        self.draw_pipelines = pipelines;
        match regions {
            None => self.target.encode_copy(&mut encoder),
            Some(rects) => {
                if !self.target.encode_copy_rects(&mut encoder, rects) {
                    return false;
                }
            }
        }
        queue.submit(std::iter::once(encoder.finish()));
        true
    }

    /// Draw, read back and (with a lens) distort the colour frame into `self.rgb`.
    fn draw(
        &mut self,
        scene: &GpuScene,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<(), RenderError> {
        self.submit(scene, target_from_camera, None);
        match &self.remap {
            None => self.target.read_into(&self.gpu.device, &mut self.rgb),
            Some(remap) => {
                self.target.read_into(&self.gpu.device, &mut self.raw)?;
                remap.apply(&self.raw, rgb8(scene.background), &mut self.rgb);
                Ok(())
            }
        }
    }

    /// The scene seen from `target_from_camera`, as a linear 8-bit RGB image (buffer
    /// reused from frame to frame).
    pub fn render_rgb(
        &mut self,
        scene: &GpuScene,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<&RgbImage, RenderError> {
        self.draw(scene, target_from_camera)?;
        if let Some(n) = &mut self.noise {
            n.apply_rgb(&mut self.rgb);
        }
        Ok(&self.rgb)
    }

    /// The scene in colour and in grey: the grey image exactly as [`Self::render`] makes
    /// it (the luminance of the same pixels, then the same pixel-noise draws), the colour
    /// one noise-free (read it with [`Self::last_rgb`]; use it for display only when
    /// [`Self::has_noise`] is false, as it is then the grey image's colour).
    pub fn render_with_colour(
        &mut self,
        scene: &GpuScene,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<&GrayImage, RenderError> {
        self.draw(scene, target_from_camera)?;
        luminance(&self.rgb, &mut self.grey);
        if let Some(n) = &mut self.noise {
            n.apply_grey(&mut self.grey);
        }
        Ok(&self.grey)
    }

    /// The colour image of the last [`Self::render_rgb`] or [`Self::render_with_colour`].
    pub fn last_rgb(&self) -> &RgbImage {
        &self.rgb
    }

    /// Whether the frames carry pixel noise (`RenderSettings::noise_levels`).
    pub fn has_noise(&self) -> bool {
        self.noise.is_some()
    }

    /// The grey image of the last [`Self::render`].
    pub fn last_grey(&self) -> &GrayImage {
        &self.grey
    }

    /// The scene seen from `target_from_camera`, as a linear 8-bit grey image (Rec. 709
    /// luminance; buffer reused from frame to frame).
    pub fn render(
        &mut self,
        scene: &GpuScene,
        target_from_camera: &Isometry3<f64>,
    ) -> Result<&GrayImage, RenderError> {
        if self.remap.is_some() {
            self.draw(scene, target_from_camera)?;
            luminance(&self.rgb, &mut self.grey);
        } else {
            // Straight from the mapped RGBA rows: no RGB intermediate.
            self.submit(scene, target_from_camera, None);
            self.target
                .read_grey_into(&self.gpu.device, &mut self.grey)?;
        }
        if let Some(n) = &mut self.noise {
            n.apply_grey(&mut self.grey);
        }
        Ok(&self.grey)
    }

    /// Whether [`Self::render_regions`] can draw parts of a frame: not with a lens (a
    /// region of the image comes from a curved region of the pinhole raster) nor with
    /// pixel noise (drawn in sequence over the whole frame).
    pub fn draws_regions(&self) -> bool {
        self.remap.is_none() && self.noise.is_none()
    }

    /// Only the rectangles `regions` of the grey frame [`Self::render`] would make
    /// (a camera's region-of-interest readout): their pixels equal the whole frame's,
    /// the others keep what an earlier frame left. Llvmpipe shades only the scissored
    /// rectangles, so tracking a few dots costs a fraction of a frame. `None` when
    /// [`Self::draws_regions`] is false or the rectangles do not fit the readback
    /// buffer of a frame: render the whole frame then.
    pub fn render_regions(
        &mut self,
        scene: &GpuScene,
        target_from_camera: &Isometry3<f64>,
        regions: &[Window],
    ) -> Result<Option<&GrayImage>, RenderError> {
        let (w, h) = (self.target.width, self.target.height);
        let inside = regions
            .iter()
            .all(|r| r.x0 < r.x1 && r.y0 < r.y1 && r.x1 <= w && r.y1 <= h);
        if !self.draws_regions() || !inside {
            return Ok(None);
        }
        if !self.submit(scene, target_from_camera, Some(regions)) {
            return Ok(None);
        }
        self.target
            .read_grey_rects_into(&self.gpu.device, regions, &mut self.grey)?;
        Ok(Some(&self.grey))
    }
}

fn rgba(c: Rgb) -> [f32; 4] {
    [c[0] as f32, c[1] as f32, c[2] as f32, 1.0]
}

fn rgb8(c: Rgb) -> [u8; 3] {
    c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}
