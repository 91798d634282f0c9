//! Device memory: choosing a memory type from requirements, one owned allocation.

use std::sync::Arc;

use ash::vk;

use super::device::Device;
use crate::error::{Error, Result};

/// Picks the first memory type allowed by `type_bits` that has all of `required`.
pub fn find_memory_type(
    properties: &vk::PhysicalDeviceMemoryProperties,
    type_bits: u32,
    required: vk::MemoryPropertyFlags,
) -> Option<u32> {
    (0..properties.memory_type_count).find(|&i| {
        type_bits & (1 << i) != 0
            && properties.memory_types[i as usize]
                .property_flags
                .contains(required)
    })
}

/// One `vkDeviceMemory`, mapped for its whole life when host-visible.
pub struct Memory {
    device: Arc<Device>,
    pub(crate) raw: vk::DeviceMemory,
    pub(crate) size: u64,
    pub(crate) mapped: Option<*mut u8>,
}

// SAFETY: the mapping is this allocation's alone and lives as long as it;
// Vulkan lets any thread touch mapped memory, so moving the owner to
// another thread is sound. (Not `Sync`: nothing shares one between threads.)
unsafe impl Send for Memory {}

impl Memory {
    /// Allocates memory for `requirements`, preferring `preferred` flags and
    /// falling back to `required` alone. Refuses sizes over the device's limits
    /// before asking the driver (lavapipe would accept them).
    pub fn allocate(
        device: &Arc<Device>,
        requirements: vk::MemoryRequirements,
        required: vk::MemoryPropertyFlags,
        preferred: vk::MemoryPropertyFlags,
        what: &str,
    ) -> Result<Memory> {
        let limits = device.limits;
        if requirements.size > limits.max_allocation_bytes {
            return Err(Error::DeviceLimit {
                what: what.to_string(),
                detail: format!(
                    "{} bytes in one allocation, maxMemoryAllocationSize is {}",
                    requirements.size, limits.max_allocation_bytes
                ),
            });
        }
        let props = &device.memory_properties;
        let index = find_memory_type(props, requirements.memory_type_bits, required | preferred)
            .or_else(|| find_memory_type(props, requirements.memory_type_bits, required))
            .ok_or_else(|| {
                Error::Unsupported(format!("no memory type with {required:?} for {what}"))
            })?;
        let flags = props.memory_types[index as usize].property_flags;
        let heap = props.memory_heaps[props.memory_types[index as usize].heap_index as usize];
        if requirements.size > heap.size {
            return Err(Error::DeviceLimit {
                what: what.to_string(),
                detail: format!(
                    "{} bytes, the memory heap holds {}",
                    requirements.size, heap.size
                ),
            });
        }
        let info = vk::MemoryAllocateInfo::default()
            .allocation_size(requirements.size)
            .memory_type_index(index);
        // SAFETY: valid device and allocate info.
        let raw = unsafe { device.raw.allocate_memory(&info, None) }
            .map_err(Error::vk("vkAllocateMemory"))?;
        let mut memory = Memory {
            device: Arc::clone(device),
            raw,
            size: requirements.size,
            mapped: None,
        };
        if flags.contains(vk::MemoryPropertyFlags::HOST_VISIBLE) {
            // SAFETY: host-visible memory, mapped once over its whole size.
            let ptr = unsafe {
                device
                    .raw
                    .map_memory(raw, 0, vk::WHOLE_SIZE, vk::MemoryMapFlags::empty())
            }
            .map_err(Error::vk("vkMapMemory"))?;
            memory.mapped = Some(ptr.cast());
        }
        Ok(memory)
    }
}

impl Drop for Memory {
    fn drop(&mut self) {
        // SAFETY: the objects bound to this memory are destroyed before it (field order in owners).
        unsafe {
            if self.mapped.is_some() {
                self.device.raw.unmap_memory(self.raw);
            }
            self.device.raw.free_memory(self.raw, None);
        }
    }
}
