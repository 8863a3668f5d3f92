//! The headless wgpu renderer of the eye-in-hand camera (and of a third-person view of
//! the workcell): exact pinhole projection from `K` (2.26), planar boards with analytic
//! anti-aliased dots, solids of revolution with painted circles (thesis §5.1.1), planes
//! carrying an image with mipmapped sampling (natural targets, §6.2.3), linear
//! 8-bit readback, optional seeded noise and plumb-bob distortion (2.28)–(2.29).
//!
//! Shaders live in `shaders/` and are compiled into the binary.

pub(crate) mod background;
pub mod bench;
pub(crate) mod device;
pub(crate) mod dot_image;
pub(crate) mod effects;
pub(crate) mod mesh;
pub(crate) mod projection;
pub(crate) mod renderer;
pub(crate) mod scene;
pub(crate) mod target;
pub mod texture;
pub mod world;

pub use device::{BackendChoice, Gpu, RenderError, RenderInfo, BACKEND_ENV};
pub use mesh::{Mesh, Topology};
pub use projection::clip_from_camera;
pub use renderer::{GpuScene, RenderSettings, Renderer};
pub use scene::{Band, Board, Dot, Lathe, Light, Mark, PosedMesh, Rgb, Scene, TexturedPlane};
