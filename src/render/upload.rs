//! Uploads: host data into device images through a staging buffer.

use std::sync::Arc;

use crate::error::Result;
use crate::vk::{
    AccessFlags, Buffer, BufferUsageFlags, Device, Image, ImageDesc, ImageLayout, ImageUsageFlags,
    PipelineStageFlags, Recorder, Transition,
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
