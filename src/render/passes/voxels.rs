//! The value texels as a uniform texel buffer (`u_voxels`, the value
//! texture's format), read by exact integration (`shaders/include/cells.glsl`
//! fetches each cell's corners or each voxel box): on lavapipe a texel
//! buffer's `texelFetch` is one vector gather, where a storage-buffer load
//! at per-lane addresses is a loop over the 8 lanes and a 3D `texelFetch`
//! pays the texture's addressing (the chest CT's DRR over voxel boxes, 256²:
//! 31 against 59–73 and 79–86 ms with the loads' data in L1). A GPU serves
//! either from its caches. The buffer is copied from the value texture on
//! the device the first time a scene integrates exactly, so no other scene
//! holds a second copy; texels past one view's reach, or a format a driver
//! cannot read from a texel buffer, are read from the texture instead
//! (march.comp's `VOXEL_BUFFER` false).

use std::sync::Arc;

use super::upload::ValueTexture;
use super::OneOff;
use crate::error::Result;
use crate::vk::{
    AccessFlags, BufferUsageFlags, Device, FormatFeatureFlags, ImageLayout, PipelineStageFlags,
    TexelBuffer, Transition,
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
    texels: Option<TexelBuffer>,
    /// GPU milliseconds of the copy, on the frame that made it.
    pub copy_ms: f64,
}

impl VoxelBuffer {
    /// Copies `value`'s texels into the buffer unless it exists or cannot
    /// be bound whole; whether it copied now.
    pub fn ensure(&mut self, device: &Arc<Device>, value: &ValueTexture) -> Result<bool> {
        if self.texels.is_some() || !fits(device, value) {
            return Ok(false);
        }
        let image = &value.image;
        let format = (image.desc.format, image.desc.texel_bytes());
        let texels = texel_count(value);
        let usage = BufferUsageFlags::TRANSFER_DST;
        let buffer = TexelBuffer::device_local(device, format, texels, usage, "voxel texels")?;
        let one = OneOff::new(device)?;
        let mut rec = one.begin()?;
        one.start(&mut rec)?;
        rec.transition(image, TO_TRANSFER_SRC);
        rec.copy_image_to_buffer(image, ImageLayout::TRANSFER_SRC_OPTIMAL, &buffer.buffer)?;
        rec.transition(image, BACK_TO_SHADER_READ);
        rec.memory_barrier(
            (PipelineStageFlags::TRANSFER, AccessFlags::TRANSFER_WRITE),
            (PipelineStageFlags::COMPUTE_SHADER, AccessFlags::SHADER_READ),
        );
        one.stop(&mut rec)?;
        self.copy_ms = one.finish(rec)?;
        self.texels = Some(buffer);
        Ok(true)
    }

    pub fn texels(&self) -> Option<&TexelBuffer> {
        self.texels.as_ref()
    }

    pub fn bytes(&self) -> u64 {
        self.texels.as_ref().map_or(0, |t| t.buffer.size())
    }
}

fn texel_count(value: &ValueTexture) -> u64 {
    value
        .image
        .desc
        .extent
        .iter()
        .map(|&e| u64::from(e))
        .product()
}

/// Whether one texel-buffer view spans the texels in the texture's format,
/// and the heap holds them twice (texture and buffer).
fn fits(device: &Device, value: &ValueTexture) -> bool {
    let bytes = value.image.desc.bytes();
    let l = device.limits;
    let readable = device
        .buffer_features(value.image.desc.format)
        .contains(FormatFeatureFlags::UNIFORM_TEXEL_BUFFER);
    readable
        && texel_count(value) <= l.max_texel_buffer_elements
        && bytes <= l.max_allocation_bytes
        && value.image.allocated_bytes + bytes <= l.device_local_heap_bytes
}
