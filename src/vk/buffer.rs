//! Buffers: host-visible (staging, readback, uniforms, counters) and
//! device-local (what shaders read every sample).

use std::sync::Arc;

use ash::vk;

use super::device::Device;
use super::memory::Memory;
use crate::error::{Error, Result};

/// Bytes of a buffer one storage binding addresses: `offset` (a multiple
/// of minStorageBufferOffsetAlignment) and `range` (None: to the end).
#[derive(Clone, Copy)]
pub struct BufferRange<'a> {
    pub buffer: &'a Buffer,
    pub offset: u64,
    pub range: Option<u64>,
}

impl<'a> From<&'a Buffer> for BufferRange<'a> {
    /// The whole buffer.
    fn from(buffer: &'a Buffer) -> Self {
        BufferRange {
            buffer,
            offset: 0,
            range: None,
        }
    }
}

pub struct Buffer {
    device: Arc<Device>,
    pub(crate) raw: vk::Buffer,
    pub(crate) size: u64,
    // Declared after `raw`: freed after the buffer is destroyed.
    memory: Memory,
}

impl Buffer {
    /// A host-visible, coherent buffer of `size` bytes.
    pub fn host(
        device: &Arc<Device>,
        size: u64,
        usage: vk::BufferUsageFlags,
        what: &str,
    ) -> Result<Buffer> {
        let visible =
            vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let memory = (visible, vk::MemoryPropertyFlags::HOST_CACHED);
        Buffer::new(device, size, usage, memory, what)
    }

    /// A device-local buffer of `size` bytes, written by device commands.
    pub fn device_local(
        device: &Arc<Device>,
        size: u64,
        usage: vk::BufferUsageFlags,
        what: &str,
    ) -> Result<Buffer> {
        let memory = (
            vk::MemoryPropertyFlags::DEVICE_LOCAL,
            vk::MemoryPropertyFlags::empty(),
        );
        Buffer::new(device, size, usage, memory, what)
    }

    /// A buffer in memory with the `required` and, where there is such, the `preferred` properties.
    fn new(
        device: &Arc<Device>,
        size: u64,
        usage: vk::BufferUsageFlags,
        (required, preferred): (vk::MemoryPropertyFlags, vk::MemoryPropertyFlags),
        what: &str,
    ) -> Result<Buffer> {
        let info = vk::BufferCreateInfo::default()
            .size(size.max(4))
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid create info on a live device.
        let raw = unsafe { device.raw.create_buffer(&info, None) }
            .map_err(Error::vk("vkCreateBuffer"))?;
        device.name_object(raw, what);
        // SAFETY: `raw` was just created from this device.
        let requirements = unsafe { device.raw.get_buffer_memory_requirements(raw) };
        let memory = Memory::allocate(device, requirements, required, preferred, what);
        let memory = match memory {
            Ok(m) => m,
            Err(e) => {
                // SAFETY: the buffer is unbound and unused.
                unsafe { device.raw.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        // SAFETY: fresh buffer, memory sized from its requirements.
        if let Err(e) = unsafe { device.raw.bind_buffer_memory(raw, memory.raw, 0) } {
            // SAFETY: the buffer is unbound and unused; `memory` frees itself.
            unsafe { device.raw.destroy_buffer(raw, None) };
            return Err(Error::vk("vkBindBufferMemory")(e));
        }
        Ok(Buffer {
            device: Arc::clone(device),
            raw,
            size,
            memory,
        })
    }

    fn bytes_mut(&mut self) -> &mut [u8] {
        match self.memory.mapped {
            // SAFETY: host-visible memory mapped over at least `size` bytes for the buffer's life.
            Some(ptr) => unsafe { std::slice::from_raw_parts_mut(ptr, self.size as usize) },
            None => &mut [],
        }
    }

    /// Copies `data` to the start of the buffer.
    pub fn write(&mut self, data: &[u8]) {
        let n = data.len().min(self.size as usize);
        self.bytes_mut()[..n].copy_from_slice(&data[..n]);
    }

    /// The mapped contents, for the host to fill in place.
    pub fn contents_mut(&mut self) -> &mut [u8] {
        self.bytes_mut()
    }

    /// The buffer's contents, after the GPU work that wrote them has finished.
    pub fn read(&self) -> &[u8] {
        match self.memory.mapped {
            // SAFETY: as in `bytes_mut`; the caller has waited for the writing submission.
            Some(ptr) => unsafe { std::slice::from_raw_parts(ptr, self.size as usize) },
            None => &[],
        }
    }

    pub fn size(&self) -> u64 {
        self.size
    }
}

/// A device-local buffer read by shaders as a `samplerBuffer` of one
/// format (a uniform texel buffer): on lavapipe its `texelFetch` is a
/// vector gather where a storage-buffer load at per-lane addresses is a
/// loop over the lanes.
pub struct TexelBuffer {
    pub(crate) view: vk::BufferView,
    // Destroyed after `view` (Drop runs before the fields are dropped).
    pub buffer: Buffer,
}

impl TexelBuffer {
    /// `texels` texels of `format` (`texel_bytes` each), written by device
    /// commands (`extra_usage`, e.g. TRANSFER_DST). The caller checks the
    /// format's buffer features and maxTexelBufferElements.
    pub fn device_local(
        device: &Arc<Device>,
        (format, texel_bytes): (vk::Format, u64),
        texels: u64,
        extra_usage: vk::BufferUsageFlags,
        what: &str,
    ) -> Result<TexelBuffer> {
        let usage = vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER | extra_usage;
        let buffer = Buffer::device_local(device, texels.max(1) * texel_bytes, usage, what)?;
        let info = vk::BufferViewCreateInfo::default()
            .buffer(buffer.raw)
            .format(format)
            .offset(0)
            .range(vk::WHOLE_SIZE);
        // SAFETY: a live buffer created with UNIFORM_TEXEL_BUFFER usage.
        let view = unsafe { device.raw.create_buffer_view(&info, None) }
            .map_err(Error::vk("vkCreateBufferView"))?;
        Ok(TexelBuffer { view, buffer })
    }
}

impl Drop for TexelBuffer {
    fn drop(&mut self) {
        // SAFETY: submissions using the view were waited for by its users;
        // the buffer it views is destroyed after it (field order).
        unsafe { self.buffer.device.raw.destroy_buffer_view(self.view, None) };
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: submissions using the buffer were waited for by its users.
        unsafe { self.device.raw.destroy_buffer(self.raw, None) };
    }
}
