//! The value texels as a storage buffer, read by exact integration
//! (`shaders/include/cells.glsl` fetches each cell's corners): on lavapipe a
//! buffer load costs half a texelFetch of the same texel (the 54 M corner
//! reads of a 256² DRR of the chest CT: 67 against 137 ms); a GPU serves
//! either from its caches. The buffer is copied from the value texture on the
//! device the first time a scene integrates exactly, so no other scene holds
//! a second copy; a texture larger than one storage binding addresses is
//! read as a texture instead (march.comp's `VOXEL_WORDS` = 0).

use std::sync::Arc;

use super::upload::ValueTexture;
use super::OneOff;
use crate::error::Result;
use crate::render::texels::TexelFormat;
use crate::vk::{
    AccessFlags, Buffer, BufferUsageFlags, Device, ImageLayout, PipelineStageFlags, Transition,
};

const TO_TRANSFER_SRC: Transition = Transition {
    old: ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    new: ImageLayout::TRANSFER_SRC_OPTIMAL,
    src_stage: PipelineStageFlags::COMPUTE_SHADER,
    src_access: AccessFlags::SHADER_READ,
    dst_stage: PipelineStageFlags::TRANSFER,
    dst_access: AccessFlags::TRANSFER_READ,
};

const BACK_TO_SHADER_READ: Transition = Transition {
    old: ImageLayout::TRANSFER_SRC_OPTIMAL,
    new: ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    src_stage: PipelineStageFlags::TRANSFER,
    src_access: AccessFlags::TRANSFER_READ,
    dst_stage: PipelineStageFlags::COMPUTE_SHADER,
    dst_access: AccessFlags::SHADER_READ,
};

/// The texels in words, once a scene asked for them.
#[derive(Default)]
pub struct VoxelBuffer {
    words: Option<Buffer>,
    /// GPU milliseconds of the copy, on the frame that made it.
    pub copy_ms: f64,
}

impl VoxelBuffer {
    /// Copies `value`'s texels into the buffer unless it exists or cannot
    /// be bound whole; whether it copied now.
    pub fn ensure(&mut self, device: &Arc<Device>, value: &ValueTexture) -> Result<bool> {
        if self.words.is_some() || !fits(device, value) {
            return Ok(false);
        }
        let image = &value.image;
        let usage = BufferUsageFlags::STORAGE_BUFFER | BufferUsageFlags::TRANSFER_DST;
        let words = Buffer::device_local(device, word_bytes(value), usage, "voxel words")?;
        let one = OneOff::new(device)?;
        let mut rec = one.begin()?;
        one.start(&mut rec)?;
        rec.transition(image, TO_TRANSFER_SRC);
        rec.copy_image_to_buffer(image, ImageLayout::TRANSFER_SRC_OPTIMAL, &words)?;
        rec.transition(image, BACK_TO_SHADER_READ);
        rec.memory_barrier(
            (PipelineStageFlags::TRANSFER, AccessFlags::TRANSFER_WRITE),
            (PipelineStageFlags::COMPUTE_SHADER, AccessFlags::SHADER_READ),
        );
        one.stop(&mut rec)?;
        self.copy_ms = one.finish(rec)?;
        self.words = Some(words);
        Ok(true)
    }

    pub fn buffer(&self) -> Option<&Buffer> {
        self.words.as_ref()
    }

    pub fn bytes(&self) -> u64 {
        self.words.as_ref().map_or(0, Buffer::size)
    }
}

/// The buffer's size: the texels rounded up to whole words (an odd count of
/// R16 texels ends in half a word, which the shader reads whole).
fn word_bytes(value: &ValueTexture) -> u64 {
    value.image.desc.bytes().next_multiple_of(4)
}

/// Whether one storage binding addresses the texels, and the heap holds
/// them twice (texture and buffer).
fn fits(device: &Device, value: &ValueTexture) -> bool {
    let bytes = word_bytes(value);
    let l = device.limits;
    bytes <= l.max_storage_buffer_range
        && bytes <= l.max_allocation_bytes
        && value.image.allocated_bytes + bytes <= l.device_local_heap_bytes
}

/// march.comp's `VOXEL_WORDS`: bits per texel in the buffer (32 for R32F,
/// 16 for R16: two texels a word, the lower first), or 0 to read the texture.
pub fn word_bits(format: TexelFormat, buffered: bool) -> u32 {
    match (buffered, format) {
        (false, _) => 0,
        (true, TexelFormat::R32F) => 32,
        (true, TexelFormat::R16) => 16,
    }
}
