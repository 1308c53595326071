//! Adapter and device selection.

use crate::{GpuError, PlayerError};
use std::sync::Arc;

/// How to pick the adapter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GpuOptions {
    /// Prefer a CPU adapter (Mesa lavapipe reports `DeviceType::Cpu`) when one
    /// exists; tests set this so their images do not depend on the GPU.
    pub prefer_cpu: bool,
    /// Ask for the backend's validation layers (Vulkan validation layer when
    /// installed) on top of wgpu's own validation, which is always on.
    pub validation: bool,
}

impl Default for GpuOptions {
    /// Real GPU first; `OCTASPLAT_ADAPTER=cpu` asks for the CPU adapter.
    fn default() -> Self {
        Self {
            prefer_cpu: std::env::var("OCTASPLAT_ADAPTER").is_ok_and(|v| v == "cpu"),
            validation: false,
        }
    }
}

impl GpuOptions {
    /// Options for tests: CPU adapter when available, validation on.
    pub fn testing() -> Self {
        Self {
            prefer_cpu: true,
            validation: true,
        }
    }
}

/// An adapter, its device and queue.
pub struct Gpu {
    /// The wgpu instance (kept for surface creation).
    pub instance: wgpu::Instance,
    /// The chosen adapter.
    pub adapter: wgpu::Adapter,
    /// The logical device, with the adapter's own limits.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// First uncaptured device error (validation or out of memory), if any.
    pub errors: Arc<std::sync::Mutex<Option<GpuError>>>,
}

/// The message shown when no adapter exists.
pub const NO_ADAPTER_HELP: &str = "no GPU adapter found (Vulkan, Metal, DX12 or GL). \
On Debian/Ubuntu install the Mesa drivers, which include the CPU Vulkan driver lavapipe: \
`sudo apt-get install mesa-vulkan-drivers`";

fn instance_descriptor(opts: &GpuOptions) -> wgpu::InstanceDescriptor {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
    if opts.validation {
        desc.flags |= wgpu::InstanceFlags::VALIDATION;
    }
    desc.flags = desc.flags.with_env();
    // Let buffer creation fail with an out-of-memory error before the driver's
    // reported budget is exhausted, instead of losing the device.
    desc.memory_budget_thresholds = wgpu::MemoryBudgetThresholds {
        for_resource_creation: Some(90),
        for_device_loss: Some(98),
    };
    desc
}

fn rank(info: &wgpu::AdapterInfo, prefer_cpu: bool) -> u32 {
    use wgpu::DeviceType as D;
    let base = match info.device_type {
        D::DiscreteGpu => 50,
        D::IntegratedGpu => 40,
        D::VirtualGpu => 30,
        D::Cpu => 20,
        D::Other => 10,
    };
    let cpu_bonus = if prefer_cpu && info.device_type == D::Cpu {
        100
    } else {
        0
    };
    // Vulkan first: it is the backend the project is tested on.
    let backend = if info.backend == wgpu::Backend::Vulkan {
        5
    } else {
        0
    };
    base + cpu_bonus + backend
}

impl Gpu {
    /// Pick an adapter (see [`GpuOptions`]), optionally one that can present to `surface`.
    pub fn new(opts: GpuOptions) -> Result<Self, PlayerError> {
        let instance = wgpu::Instance::new(instance_descriptor(&opts));
        Self::with_instance(instance, opts, None)
    }

    /// Like [`Gpu::new`] on an existing instance, requiring support for `surface` when given.
    pub fn with_instance(
        instance: wgpu::Instance,
        opts: GpuOptions,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Self, PlayerError> {
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        let adapter = adapters
            .into_iter()
            .filter(|a| surface.is_none_or(|s| a.is_surface_supported(s)))
            .max_by_key(|a| rank(&a.get_info(), opts.prefer_cpu))
            .ok_or(PlayerError::NoAdapter)?;
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("octaplay"),
            required_features: wgpu::Features::empty(),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(PlayerError::Device)?;
        let errors: Arc<std::sync::Mutex<Option<GpuError>>> = Arc::default();
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let mut slot = sink.lock().unwrap_or_else(|p| p.into_inner());
            if slot.is_none() {
                *slot = Some(GpuError::Uncaptured(e));
            }
        }));
        let lost = errors.clone();
        device.set_device_lost_callback(move |reason, message| {
            if reason == wgpu::DeviceLostReason::Destroyed {
                return;
            }
            let mut slot = lost.lock().unwrap_or_else(|p| p.into_inner());
            if slot.is_none() {
                *slot = Some(GpuError::Lost { reason, message });
            }
        });
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
            errors,
        })
    }

    /// The instance [`Gpu::new`] uses (for window mode, which needs it for its surface first).
    pub fn instance(opts: &GpuOptions) -> wgpu::Instance {
        wgpu::Instance::new(instance_descriptor(opts))
    }

    /// Human-readable adapter description.
    pub fn describe(&self) -> String {
        let i = self.adapter.get_info();
        format!(
            "{} ({:?}, {:?}, driver {})",
            i.name, i.device_type, i.backend, i.driver_info
        )
    }

    /// Return (and clear) the first uncaptured device error since the last call.
    pub fn take_error(&self) -> Result<(), PlayerError> {
        let mut slot = self.errors.lock().unwrap_or_else(|p| p.into_inner());
        match slot.take() {
            Some(e) => Err(PlayerError::Gpu(e)),
            None => Ok(()),
        }
    }

    /// The largest MSAA sample count (4 or 1) usable for both colour `format` and the depth buffer.
    pub fn msaa_samples(&self, format: wgpu::TextureFormat) -> u32 {
        let ok = |f: wgpu::TextureFormat| {
            self.adapter
                .get_texture_format_features(f)
                .flags
                .sample_count_supported(4)
        };
        if ok(format) && ok(crate::render::DEPTH_FORMAT) {
            4
        } else {
            1
        }
    }
}
