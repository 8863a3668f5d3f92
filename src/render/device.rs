//! The GPU device: adapter selection (prefer Vulkan, fall back to GL), and the
//! [`RenderInfo`] that says which adapter and backend a run used.
//!
//! The backend is chosen by [`BackendChoice`]: `auto` (Vulkan first, then GL), `vulkan`
//! or `gl`. The environment variable `SERVOCELL_BACKEND` (same values) overrides the
//! default `auto`; a CLI flag or a scenario field overrides both.

use serde::{Deserialize, Serialize};

/// Name of the environment variable that forces a backend.
pub const BACKEND_ENV: &str = "SERVOCELL_BACKEND";

/// Which graphics backend to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BackendChoice {
    /// Vulkan when an adapter exists (lavapipe on a GPU-less machine), else GL (EGL).
    #[default]
    Auto,
    Vulkan,
    Gl,
}

impl BackendChoice {
    pub fn name(self) -> &'static str {
        match self {
            BackendChoice::Auto => "auto",
            BackendChoice::Vulkan => "vulkan",
            BackendChoice::Gl => "gl",
        }
    }

    /// Parse `auto`, `vulkan` or `gl` (case-insensitive).
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" | "" => Ok(BackendChoice::Auto),
            "vulkan" | "vk" => Ok(BackendChoice::Vulkan),
            "gl" | "gles" | "opengl" => Ok(BackendChoice::Gl),
            other => Err(format!(
                "unknown backend `{other}`; one of auto, vulkan, gl"
            )),
        }
    }

    /// `SERVOCELL_BACKEND` when set (an error when it holds an unknown value), else `None`.
    pub fn from_env() -> Result<Option<Self>, RenderError> {
        match std::env::var(BACKEND_ENV) {
            Ok(v) => Self::parse(&v)
                .map(Some)
                .map_err(|reason| RenderError::Config(format!("{BACKEND_ENV}={v}: {reason}"))),
            Err(_) => Ok(None),
        }
    }

    /// The choice to use: an explicit one, else the environment, else `auto`.
    pub fn resolve(explicit: Option<Self>) -> Result<Self, RenderError> {
        match explicit {
            Some(c) => Ok(c),
            None => Ok(Self::from_env()?.unwrap_or_default()),
        }
    }

    /// The wgpu backends to try, in order of preference.
    fn candidates(self) -> &'static [wgpu::Backends] {
        match self {
            BackendChoice::Auto => &[wgpu::Backends::VULKAN, wgpu::Backends::GL],
            BackendChoice::Vulkan => &[wgpu::Backends::VULKAN],
            BackendChoice::Gl => &[wgpu::Backends::GL],
        }
    }
}

/// Which adapter and backend rendered the frames.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RenderInfo {
    /// Adapter name as the driver reports it (e.g. `llvmpipe (LLVM 19.1.7, 256 bits)`).
    pub adapter: String,
    /// `vulkan` or `gl`.
    pub backend: String,
    /// `cpu` (a software rasterizer), `integrated_gpu`, `discrete_gpu`, `virtual_gpu`, `other`.
    pub device_type: String,
    /// Driver name and version, when reported.
    pub driver: String,
    /// What was requested (`auto`, `vulkan`, `gl`).
    pub requested: String,
}

impl std::fmt::Display for RenderInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} on {} ({}{})",
            self.adapter,
            self.backend,
            self.device_type,
            if self.driver.is_empty() {
                String::new()
            } else {
                format!(", {}", self.driver)
            }
        )
    }
}

/// Why rendering failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter for the requested backend(s).
    #[error("no graphics adapter for backend `{requested}` ({tried}); on a GPU-less Linux machine install Mesa (GL through EGL: libegl1 + libgl1-mesa-dri; Vulkan: mesa-vulkan-drivers), or choose another backend with --backend or {BACKEND_ENV}")]
    NoAdapter { requested: String, tried: String },
    /// The adapter refused to open a device.
    #[error("the adapter `{adapter}` refused to open a device: {reason}")]
    Device { adapter: String, reason: String },
    /// Reading a frame back from the GPU failed.
    #[error("frame readback failed: {0}")]
    Readback(String),
    /// The scene or the settings cannot be rendered.
    #[error("{0}")]
    Config(String),
}

/// An open GPU device and its queue.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: RenderInfo,
}

impl Gpu {
    /// Open the first adapter of the preferred backends (see [`BackendChoice`]).
    pub fn new(choice: BackendChoice) -> Result<Self, RenderError> {
        let mut tried = Vec::new();
        for &backends in choice.candidates() {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
            desc.backends = backends;
            desc.flags = wgpu::InstanceFlags::empty().with_env();
            let instance = wgpu::Instance::new(desc);
            let adapter =
                pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::HighPerformance,
                    force_fallback_adapter: false,
                    compatible_surface: None,
                    apply_limit_buckets: false,
                }));
            let adapter = match adapter {
                Ok(a) => a,
                Err(e) => {
                    tried.push(format!("{}: {e}", backend_name(backends)));
                    continue;
                }
            };
            let ai = adapter.get_info();
            let device_desc = wgpu::DeviceDescriptor {
                label: Some("servocell"),
                required_limits: wgpu::Limits::downlevel_defaults()
                    .using_resolution(adapter.limits()),
                ..Default::default()
            };
            let (device, queue) = pollster::block_on(adapter.request_device(&device_desc))
                .map_err(|e| RenderError::Device {
                    adapter: ai.name.clone(),
                    reason: e.to_string(),
                })?;
            let info = RenderInfo {
                adapter: ai.name.clone(),
                backend: match ai.backend {
                    wgpu::Backend::Vulkan => "vulkan".into(),
                    wgpu::Backend::Gl => "gl".into(),
                    other => format!("{other:?}").to_lowercase(),
                },
                device_type: match ai.device_type {
                    wgpu::DeviceType::Cpu => "cpu",
                    wgpu::DeviceType::IntegratedGpu => "integrated_gpu",
                    wgpu::DeviceType::DiscreteGpu => "discrete_gpu",
                    wgpu::DeviceType::VirtualGpu => "virtual_gpu",
                    wgpu::DeviceType::Other => "other",
                }
                .into(),
                driver: [ai.driver.as_str(), ai.driver_info.as_str()]
                    .iter()
                    .filter(|s| !s.is_empty())
                    .copied()
                    .collect::<Vec<_>>()
                    .join(" "),
                requested: choice.name().into(),
            };
            return Ok(Gpu {
                device,
                queue,
                info,
            });
        }
        Err(RenderError::NoAdapter {
            requested: choice.name().into(),
            tried: tried.join("; "),
        })
    }
}

fn backend_name(b: wgpu::Backends) -> &'static str {
    if b == wgpu::Backends::VULKAN {
        "vulkan"
    } else {
        "gl"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backend_names_parse() {
        assert_eq!(
            BackendChoice::parse("Vulkan").unwrap(),
            BackendChoice::Vulkan
        );
        assert_eq!(BackendChoice::parse("gl").unwrap(), BackendChoice::Gl);
        assert_eq!(BackendChoice::parse("auto").unwrap(), BackendChoice::Auto);
        let e = BackendChoice::parse("metal").unwrap_err();
        assert!(e.contains("metal") && e.contains("vulkan"), "{e}");
    }
}
