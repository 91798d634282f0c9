//! Physical device choice, the logical device and its compute queue.

use std::ffi::CString;
use std::sync::{Arc, Mutex};

use ash::{ext::debug_utils, vk};

use super::instance::Instance;
use crate::error::{Error, Result};

/// What `voxray devices` lists, and what device choice ranks by.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub kind: String,
    pub api_version: String,
    pub max_image_dimension_3d: u32,
    pub device_local_heap_bytes: u64,
}

fn kind_name(t: vk::PhysicalDeviceType) -> &'static str {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
        vk::PhysicalDeviceType::CPU => "CPU",
        _ => "other",
    }
}

/// Discrete GPU > integrated > virtual > CPU (lavapipe) > anything else.
fn preference(t: vk::PhysicalDeviceType) -> u32 {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => 4,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 3,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
        vk::PhysicalDeviceType::CPU => 1,
        _ => 0,
    }
}

/// The limits voxray checks itself, because lavapipe does not enforce them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    pub max_image_dimension_1d: u32,
    pub max_image_dimension_2d: u32,
    pub max_image_dimension_3d: u32,
    pub max_allocation_bytes: u64,
    /// maxStorageBufferRange: the most bytes one storage-buffer binding addresses.
    pub max_storage_buffer_range: u64,
    /// minStorageBufferOffsetAlignment: what a storage binding's offset is a multiple of.
    pub storage_offset_alignment: u64,
    /// maxTexelBufferElements: the most texels one texel-buffer view spans.
    pub max_texel_buffer_elements: u64,
    pub device_local_heap_bytes: u64,
    pub max_push_constants_bytes: u32,
    pub timestamp_period_ns: u32,
    pub timestamps: bool,
}

/// One pipeline's creation: the shader and the host milliseconds it took
/// (module, layouts and the driver's compile).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PipelineBuild {
    pub shader: &'static str,
    pub ms: f64,
}

pub struct Device {
    pub(crate) raw: ash::Device,
    pub(crate) physical: vk::PhysicalDevice,
    /// Vulkan requires submissions to one queue to be externally synchronised.
    queue: Mutex<vk::Queue>,
    pub(crate) queue_family: u32,
    /// Names objects for validation messages (only while validating).
    debug_names: Option<debug_utils::Device>,
    pub(crate) memory_properties: vk::PhysicalDeviceMemoryProperties,
    pub info: DeviceInfo,
    pub limits: Limits,
    timestamp_period: f32,
    /// Pipelines built since the last [`Device::take_pipeline_builds`].
    builds: Mutex<Vec<PipelineBuild>>,
    // Declared last: dropped after the device that depends on it.
    pub(crate) instance: Arc<Instance>,
}

struct Candidate {
    physical: vk::PhysicalDevice,
    properties: vk::PhysicalDeviceProperties,
    queue_family: Option<(u32, u32)>,
    heap_bytes: u64,
}

fn candidates(instance: &Instance) -> Result<Vec<Candidate>> {
    // SAFETY: enumeration and property queries on a live instance.
    let physicals = unsafe { instance.raw.enumerate_physical_devices() }
        .map_err(Error::vk("vkEnumeratePhysicalDevices"))?;
    let mut out = Vec::new();
    for physical in physicals {
        // SAFETY: `physical` was just enumerated from this instance.
        let (properties, families, memory) = unsafe {
            (
                instance.raw.get_physical_device_properties(physical),
                instance
                    .raw
                    .get_physical_device_queue_family_properties(physical),
                instance.raw.get_physical_device_memory_properties(physical),
            )
        };
        let queue_family = families
            .iter()
            .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
            .map(|i| (i as u32, families[i].timestamp_valid_bits));
        let heap_bytes = memory.memory_heaps[..memory.memory_heap_count as usize]
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .max()
            .unwrap_or(0);
        out.push(Candidate {
            physical,
            properties,
            queue_family,
            heap_bytes,
        });
    }
    Ok(out)
}

fn describe(index: usize, c: &Candidate) -> DeviceInfo {
    let v = c.properties.api_version;
    DeviceInfo {
        index,
        name: c
            .properties
            .device_name_as_c_str()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        kind: kind_name(c.properties.device_type).to_string(),
        api_version: format!(
            "{}.{}.{}",
            vk::api_version_major(v),
            vk::api_version_minor(v),
            vk::api_version_patch(v)
        ),
        max_image_dimension_3d: c.properties.limits.max_image_dimension3_d,
        device_local_heap_bytes: c.heap_bytes,
    }
}

/// Every device the loader offers, in enumeration order.
pub fn list_devices(instance: &Instance) -> Result<Vec<DeviceInfo>> {
    Ok(candidates(instance)?
        .iter()
        .enumerate()
        .map(|(i, c)| describe(i, c))
        .collect())
}

impl Device {
    /// Opens the device named by `selector` (a number is an index, anything
    /// else a case-insensitive name fragment), or the most capable one when
    /// `selector` is `None`.
    pub fn new(instance: Arc<Instance>, selector: Option<&str>) -> Result<Arc<Self>> {
        let all = candidates(&instance)?;
        let usable: Vec<(usize, &Candidate)> = all
            .iter()
            .enumerate()
            .filter(|(_, c)| c.queue_family.is_some())
            .collect();
        let chosen = match selector {
            Some(sel) => {
                let lower = sel.to_lowercase();
                // "1" is device 1, never a name with a 1 in it.
                let by_index = sel.trim().parse::<usize>().ok();
                usable
                    .iter()
                    .find(|(i, c)| match by_index {
                        Some(n) => n == *i,
                        None => describe(*i, c).name.to_lowercase().contains(&lower),
                    })
                    .ok_or_else(|| Error::DeviceNotFound(sel.to_string()))?
            }
            None => usable
                .iter()
                .max_by_key(|(i, c)| (preference(c.properties.device_type), usize::MAX - i))
                .ok_or(Error::NoDevice)?,
        };
        let (index, c) = (chosen.0, chosen.1);
        let (queue_family, timestamp_bits) = c.queue_family.ok_or(Error::NoDevice)?;

        let mut maintenance3 = vk::PhysicalDeviceMaintenance3Properties::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut maintenance3);
        // SAFETY: Vulkan 1.1 query into structs that live across the call.
        unsafe {
            instance
                .raw
                .get_physical_device_properties2(c.physical, &mut props2)
        };
        let max_allocation_bytes = maintenance3.max_memory_allocation_size;
        let l = &c.properties.limits;
        let limits = Limits {
            max_image_dimension_1d: l.max_image_dimension1_d,
            max_image_dimension_2d: l.max_image_dimension2_d,
            max_image_dimension_3d: l.max_image_dimension3_d,
            max_allocation_bytes,
            max_storage_buffer_range: l.max_storage_buffer_range as u64,
            storage_offset_alignment: l.min_storage_buffer_offset_alignment.max(1),
            max_texel_buffer_elements: l.max_texel_buffer_elements as u64,
            device_local_heap_bytes: c.heap_bytes,
            max_push_constants_bytes: l.max_push_constants_size,
            timestamp_period_ns: l.timestamp_period.ceil() as u32,
            timestamps: timestamp_bits > 0 && l.timestamp_period > 0.0,
        };

        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let info = vk::DeviceCreateInfo::default().queue_create_infos(&queue_info);
        // SAFETY: `info` outlives the call; the physical device belongs to `instance`.
        let raw = unsafe { instance.raw.create_device(c.physical, &info, None) }
            .map_err(Error::vk("vkCreateDevice"))?;
        // SAFETY: queue 0 of a family we asked for exists.
        let queue = unsafe { raw.get_device_queue(queue_family, 0) };
        let debug_names = instance
            .validating()
            .then(|| debug_utils::Device::new(&instance.raw, &raw));
        // SAFETY: property query on a live physical device.
        let memory_properties = unsafe {
            instance
                .raw
                .get_physical_device_memory_properties(c.physical)
        };
        Ok(Arc::new(Device {
            raw,
            physical: c.physical,
            queue: Mutex::new(queue),
            queue_family,
            debug_names,
            memory_properties,
            info: describe(index, c),
            limits,
            timestamp_period: l.timestamp_period,
            builds: Mutex::new(Vec::new()),
            instance,
        }))
    }

    /// The pipelines built since the last call, oldest first.
    pub fn take_pipeline_builds(&self) -> Vec<PipelineBuild> {
        self.builds
            .lock()
            .map(|mut b| std::mem::take(&mut *b))
            .unwrap_or_default()
    }

    pub(crate) fn record_build(&self, build: PipelineBuild) {
        if let Ok(mut builds) = self.builds.lock() {
            builds.push(build);
        }
    }

    /// Nanoseconds per timestamp tick.
    pub fn timestamp_period(&self) -> f32 {
        self.timestamp_period
    }

    /// The format features of `format` for optimally tiled images.
    pub fn format_features(&self, format: vk::Format) -> vk::FormatFeatureFlags {
        self.format_properties(format).optimal_tiling_features
    }

    /// The format features of `format` in buffers (texel buffers).
    pub fn buffer_features(&self, format: vk::Format) -> vk::FormatFeatureFlags {
        self.format_properties(format).buffer_features
    }

    fn format_properties(&self, format: vk::Format) -> vk::FormatProperties {
        // SAFETY: property query on a live physical device.
        unsafe {
            self.instance
                .raw
                .get_physical_device_format_properties(self.physical, format)
        }
    }

    /// CPU drivers and integrated GPUs share memory with the host: writing
    /// device images in place beats a staging copy there.
    pub fn unified_memory(&self) -> bool {
        self.is_cpu() || self.info.kind == "integrated GPU"
    }

    /// Whether the device is this CPU (lavapipe): its memory is the host's.
    pub fn is_cpu(&self) -> bool {
        self.info.kind == kind_name(vk::PhysicalDeviceType::CPU)
    }

    /// The device name, for messages and `--stats`.
    pub fn name(&self) -> &str {
        &self.info.name
    }

    /// Submits `submit` to the compute queue, holding the queue's lock.
    pub(crate) fn submit(&self, submit: &vk::SubmitInfo, fence: vk::Fence) -> Result<()> {
        let queue = self
            .queue
            .lock()
            .map_err(|_| Error::Internal("the queue lock was poisoned".into()))?;
        // SAFETY: the lock serialises access to the queue; the caller keeps
        // what the submission uses alive until `fence` signals.
        unsafe {
            self.raw
                .queue_submit(*queue, std::slice::from_ref(submit), fence)
        }
        .map_err(Error::vk("vkQueueSubmit"))
    }

    /// Waits until the device is idle, holding the queue's lock (vkDeviceWaitIdle
    /// needs every queue externally synchronised).
    pub(crate) fn wait_idle(&self) {
        let _queue = self.queue.lock();
        // SAFETY: the queue lock is held; a plain wait on a live device.
        let _ = unsafe { self.raw.device_wait_idle() };
    }

    /// Names `handle` for validation messages (a no-op without validation).
    pub(crate) fn name_object<H: vk::Handle>(&self, handle: H, name: &str) {
        let (Some(names), Ok(name)) = (&self.debug_names, CString::new(name)) else {
            return;
        };
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        // SAFETY: `handle` is a live object of this device; the name outlives the call.
        // Naming is best effort: a failure only loses the name.
        let _ = unsafe { names.set_debug_utils_object_name(&info) };
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: all resources holding an Arc<Device> are gone; wait for the queue, then destroy.
        unsafe {
            let _ = self.raw.device_wait_idle();
            self.raw.destroy_device(None);
        }
    }
}
