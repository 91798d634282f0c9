//! Uploads: host data into device images through a staging buffer.

use std::sync::Arc;

use crate::error::Result;
use crate::vk::{
    AccessFlags, Buffer, BufferUsageFlags, Device, Format, Image, ImageDesc, ImageLayout,
    ImageUsageFlags, PipelineStageFlags, Recorder, Transition,
};

/// Records the copy of `staging` into `image` and leaves it ready for shader reads.
pub fn record_upload(rec: &mut Recorder, staging: &Buffer, image: &Image) {
    rec.transition(
        image,
        Transition {
            old: ImageLayout::UNDEFINED,
            new: ImageLayout::TRANSFER_DST_OPTIMAL,
            src_stage: PipelineStageFlags::TOP_OF_PIPE,
            src_access: AccessFlags::empty(),
            dst_stage: PipelineStageFlags::TRANSFER,
            dst_access: AccessFlags::TRANSFER_WRITE,
        },
    );
    rec.copy_buffer_to_image(staging, image);
    rec.transition(
        image,
        Transition {
            old: ImageLayout::TRANSFER_DST_OPTIMAL,
            new: ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            src_stage: PipelineStageFlags::TRANSFER,
            src_access: AccessFlags::TRANSFER_WRITE,
            dst_stage: PipelineStageFlags::COMPUTE_SHADER,
            dst_access: AccessFlags::SHADER_READ,
        },
    );
}

/// How an image gets its texels: copied from a staging buffer, or written in
/// place by the host (unified memory), needing only a layout transition.
pub enum Upload {
    Staged(Image, Buffer),
    InPlace(Image),
}

impl Upload {
    /// Records what makes the image readable by shaders.
    pub fn record(&self, rec: &mut Recorder) {
        match self {
            Upload::Staged(image, staging) => record_upload(rec, staging, image),
            Upload::InPlace(image) => rec.transition(
                image,
                Transition {
                    old: ImageLayout::PREINITIALIZED,
                    new: ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    src_stage: PipelineStageFlags::HOST,
                    src_access: AccessFlags::HOST_WRITE,
                    dst_stage: PipelineStageFlags::COMPUTE_SHADER,
                    dst_access: AccessFlags::SHADER_READ,
                },
            ),
        }
    }

    /// Bytes of staging memory the upload took (0 in place).
    pub fn staging_bytes(&self) -> u64 {
        match self {
            Upload::Staged(_, b) => b.size(),
            Upload::InPlace(_) => 0,
        }
    }

    pub fn into_image(self) -> Image {
        match self {
            Upload::Staged(image, _) | Upload::InPlace(image) => image,
        }
    }
}

/// A sampled volume image filled row by row (`fill(row, bytes)`, row = z·height + y):
/// in place where the device shares memory with the host, else staged.
pub fn volume_image(
    device: &Arc<Device>,
    desc: ImageDesc,
    what: &str,
    mut fill: impl FnMut(usize, &mut [u8]),
) -> Result<Upload> {
    if device.unified_memory() {
        let sampled = ImageDesc {
            usage: desc.usage | ImageUsageFlags::SAMPLED,
            ..desc
        };
        if let Some(mut image) = Image::new_host_written(device, sampled, what)? {
            if image.write_rows(&mut fill) {
                return Ok(Upload::InPlace(image));
            }
        }
    }
    let row_bytes = (desc.extent[0] as u64 * desc.texel_bytes()) as usize;
    let (image, staging) = staged_image(device, desc, what, |bytes| {
        for (row, chunk) in bytes.chunks_exact_mut(row_bytes).enumerate() {
            fill(row, chunk);
        }
    })?;
    Ok(Upload::Staged(image, staging))
}

/// A sampled image plus the filled staging buffer its upload reads from.
/// `fill` writes the tightly packed texels straight into mapped memory, so
/// no second host copy of the data is made.
pub fn staged_image(
    device: &Arc<Device>,
    desc: ImageDesc,
    what: &str,
    fill: impl FnOnce(&mut [u8]),
) -> Result<(Image, Buffer)> {
    let desc = ImageDesc {
        usage: desc.usage | ImageUsageFlags::SAMPLED | ImageUsageFlags::TRANSFER_DST,
        ..desc
    };
    // The image first: its limit checks fail before the staging memory is taken.
    let image = Image::new(device, desc, what)?;
    let mut staging = Buffer::host(
        device,
        desc.bytes(),
        BufferUsageFlags::TRANSFER_SRC,
        &format!("staging for {what}"),
    )?;
    fill(staging.contents_mut());
    Ok((image, staging))
}

/// The transfer-function table as a 1D RGBA32F image, staged.
pub fn table_image(device: &Arc<Device>, table: &[[f64; 4]]) -> Result<(Image, Buffer)> {
    let desc = ImageDesc::table(
        table.len() as u32,
        Format::R32G32B32A32_SFLOAT,
        ImageUsageFlags::SAMPLED,
    );
    staged_image(device, desc, "transfer-function table", |bytes| {
        for (dst, v) in bytes.chunks_exact_mut(4).zip(table.iter().flatten()) {
            dst.copy_from_slice(&(*v as f32).to_le_bytes());
        }
    })
}
