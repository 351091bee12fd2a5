//! The instance and the adapter: which backends wgpu may use, which adapters it finds, how
//! an adapter is chosen for an evaluation (`select_adapter`), and what `formcage gpu-info`
//! and surface.json say about one ([`AdapterSummary`]). Kept apart from the evaluator so
//! the choice (by name, by type, software or not) can be read and changed on its own.

use super::{AdapterSummary, GpuOptions};

impl AdapterSummary {
    /// What wgpu reports of `adapter`.
    pub(super) fn of(adapter: &wgpu::Adapter) -> AdapterSummary {
        let info = adapter.get_info();
        let l = adapter.limits();
        AdapterSummary {
            software: is_software(&info),
            name: info.name,
            driver: info.driver,
            driver_info: info.driver_info,
            backend: format!("{:?}", info.backend).to_lowercase(),
            device_type: format!("{:?}", info.device_type),
            timestamp_query: adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY),
            max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
            max_buffer_size: l.max_buffer_size,
            max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
            max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
            min_storage_buffer_offset_alignment: l.min_storage_buffer_offset_alignment,
            min_uniform_buffer_offset_alignment: l.min_uniform_buffer_offset_alignment,
        }
    }
}

/// A CPU rasteriser, known by its device type or by its name.
fn is_software(info: &wgpu::AdapterInfo) -> bool {
    let n = info.name.to_lowercase();
    info.device_type == wgpu::DeviceType::Cpu
        || [
            "llvmpipe",
            "lavapipe",
            "softpipe",
            "swiftshader",
            "software",
        ]
        .iter()
        .any(|s| n.contains(s))
}

/// Rank of an adapter type for an unnamed choice: lower is better.
fn rank(info: &wgpu::AdapterInfo) -> u32 {
    if is_software(info) {
        return 4;
    }
    match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// The backends the instance uses: `WGPU_BACKEND` (e.g. `vulkan`, `gl`, `metal`) when set,
/// otherwise the primary ones (Vulkan, Metal, DX12).
fn backends() -> wgpu::Backends {
    match wgpu::Backends::from_env() {
        // A name wgpu does not know would mean "no backends" and a CPU fallback that
        // looks like a missing GPU: the default backends instead (and a warning, below).
        Some(b) if !b.is_empty() => b,
        _ => wgpu::Backends::PRIMARY,
    }
}

/// A warning when WGPU_BACKEND is set but names no backend wgpu knows.
pub fn backend_env_warning() -> Option<String> {
    let v = std::env::var("WGPU_BACKEND").ok()?;
    wgpu::Backends::from_env()
        .is_none_or(|b| b.is_empty())
        .then(|| {
            format!(
                "WGPU_BACKEND='{v}' names no backend (vulkan, metal, dx12, gl); the default backends are used"
            )
        })
}

/// The instance every adapter comes from: [`backends`], and wgpu's own environment
/// variables (`with_env`).
pub(super) fn instance() -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle().with_env();
    desc.backends = backends();
    wgpu::Instance::new(desc)
}

/// Every adapter of `instance` on [`backends`].
fn enumerate(instance: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    pollster::block_on(instance.enumerate_adapters(backends()))
}

/// Every adapter wgpu finds with the current `WGPU_BACKEND`.
pub fn list_adapters() -> Vec<AdapterSummary> {
    enumerate(&instance())
        .iter()
        .map(AdapterSummary::of)
        .collect()
}

/// The human table behind `formcage gpu-info`.
pub fn gpu_info_text() -> String {
    let list = list_adapters();
    let mut s = String::new();
    let env = std::env::var("WGPU_BACKEND").unwrap_or_default();
    s.push_str(&format!(
        "backends: {} ({})\n",
        format!("{:?}", backends()).to_lowercase(),
        if env.is_empty() {
            "default; set WGPU_BACKEND=vulkan|gl|metal|dx12 to choose".to_string()
        } else {
            format!("WGPU_BACKEND={env}")
        }
    ));
    if list.is_empty() {
        s.push_str(
            "no GPU adapter found: the auto backend uses the CPU path, the gpu backend fails.\n",
        );
        s.push_str("(on Debian/Ubuntu `apt-get install mesa-vulkan-drivers` gives the lavapipe software adapter)\n");
        return s;
    }
    for (k, a) in list.iter().enumerate() {
        s.push_str(&format!("[{k}] {}\n", a.name));
        s.push_str(&format!(
            "    type: {}{}   backend: {}\n",
            a.device_type,
            if a.software { " (software)" } else { "" },
            a.backend
        ));
        s.push_str(&format!("    driver: {} {}\n", a.driver, a.driver_info));
        s.push_str(&format!(
            "    max storage binding: {} MiB   max buffer: {} MiB   max workgroups/dim: {}\n",
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_compute_workgroups_per_dimension
        ));
        s.push_str(&format!(
            "    timestamp queries: {}   auto would {}\n",
            if a.timestamp_query { "yes" } else { "no" },
            if a.software {
                "skip it (software)"
            } else {
                "use it"
            }
        ));
    }
    s
}

/// Why no adapter was chosen: nothing suitable present (not a fault), or a fault.
pub(crate) enum SelectError {
    /// No adapter of the wanted kind is present.
    Absent(String),
    /// The named adapter is missing, or the device could not be made.
    Fault(String),
}

impl SelectError {
    /// The message, whichever kind it is.
    pub(super) fn message(&self) -> &str {
        match self {
            SelectError::Absent(m) | SelectError::Fault(m) => m,
        }
    }
}

/// The adapter for `opts`: the best one whose name contains `opts.adapter`, or the best
/// one of all by [`rank`] (software only when `opts.allow_software`). An absent adapter
/// is `Absent` (auto's quiet fallback), a named one missing is a `Fault`.
pub(super) fn select_adapter(
    instance: &wgpu::Instance,
    opts: &GpuOptions,
) -> std::result::Result<wgpu::Adapter, SelectError> {
    let all = enumerate(instance);
    let names = || {
        if all.is_empty() {
            "none".to_string()
        } else {
            all.iter()
                .map(|a| {
                    let i = a.get_info();
                    format!("'{}' ({:?})", i.name, i.device_type)
                })
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    if let Some(want) = &opts.adapter {
        let w = want.to_lowercase();
        let mut hits: Vec<wgpu::Adapter> = all
            .iter()
            .filter(|a| a.get_info().name.to_lowercase().contains(&w))
            .cloned()
            .collect();
        hits.sort_by_key(|a| rank(&a.get_info()));
        return hits.into_iter().next().ok_or_else(|| {
            SelectError::Fault(format!(
                "no adapter name contains '{want}' (adapters: {})",
                names()
            ))
        });
    }
    let mut cands: Vec<wgpu::Adapter> = all
        .iter()
        .filter(|a| opts.allow_software || !is_software(&a.get_info()))
        .cloned()
        .collect();
    cands.sort_by_key(|a| rank(&a.get_info()));
    cands.into_iter().next().ok_or_else(|| {
        if all.is_empty() {
            SelectError::Absent(format!(
                "no GPU adapter found (backends {:?}; set WGPU_BACKEND or install a Vulkan driver)",
                backends()
            ))
        } else {
            SelectError::Absent(format!("no hardware GPU adapter (adapters: {})", names()))
        }
    })
}
