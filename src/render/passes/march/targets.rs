//! What a frame of one size writes (the march's targets), kept while the size stays.

use std::sync::Arc;

use crate::error::Result;
use crate::render::passes::shared;
use crate::vk::{
    AccessFlags, Buffer, BufferUsageFlags, Device, Format, Image, ImageDesc, ImageLayout,
    ImageUsageFlags, PipelineStageFlags, Recorder, Transition,
};

/// What a frame of one size writes: the RGBA32F image, its readback
/// buffer and the per-row counters, and for a volume rendered in pieces
/// the image that carries each pixel's state from piece to piece; kept
/// while the size stays.
pub struct Targets {
    pub output: Image,
    pub readback: Buffer,
    pub counters: Buffer,
    pub carry: Option<Image>,
}

impl Targets {
    pub fn new(device: &Arc<Device>, (width, height): (u32, u32), carry: bool) -> Result<Targets> {
        // In pieces both images are cleared first (record_clear).
        let cleared = match carry {
            true => ImageUsageFlags::TRANSFER_DST,
            false => ImageUsageFlags::empty(),
        };
        let desc = ImageDesc::plane(
            width,
            height,
            Format::R32G32B32A32_SFLOAT,
            ImageUsageFlags::STORAGE | ImageUsageFlags::TRANSFER_SRC | cleared,
        );
        let carry_desc = ImageDesc::plane(
            width,
            height,
            Format::R32G32B32A32_SFLOAT,
            ImageUsageFlags::STORAGE | ImageUsageFlags::TRANSFER_DST,
        );
        Ok(Targets {
            carry: match carry {
                true => Some(Image::new(device, carry_desc, "carry image")?),
                false => None,
            },
            output: Image::new(device, desc, "output image")?,
            readback: Buffer::host(
                device,
                desc.bytes(),
                BufferUsageFlags::TRANSFER_DST,
                "readback buffer",
            )?,
            counters: Buffer::host(
                device,
                height as u64 * 4 * shared::ROW_COUNTERS as u64,
                BufferUsageFlags::STORAGE_BUFFER | BufferUsageFlags::TRANSFER_DST,
                "row counters",
            )?,
        })
    }

    /// The image size these targets hold.
    pub fn size(&self) -> (u32, u32) {
        let [w, h, _] = self.output.desc.extent;
        (w, h)
    }

    /// Zeroes the counters and readies the output for the shader's writes.
    /// In pieces (a carry image) each piece marches only the pixels whose
    /// rays can meet it, so the output and the carry keep what the pieces
    /// before left (`carried`), or start as zeros: the state before any
    /// sample, and the pixel of a ray with none.
    pub fn record_clear<'a>(&'a self, rec: &mut Recorder<'a>, carried: bool) {
        rec.fill_buffer(&self.counters, 0);
        let compute = PipelineStageFlags::COMPUTE_SHADER;
        let access = AccessFlags::SHADER_READ | AccessFlags::SHADER_WRITE;
        match &self.carry {
            None => rec.transition(&self.output, Transition::TO_STORAGE_WRITE),
            Some(_) if carried => {
                rec.transition(
                    &self.output,
                    Transition {
                        old: ImageLayout::TRANSFER_SRC_OPTIMAL,
                        new: ImageLayout::GENERAL,
                        src_stage: PipelineStageFlags::TRANSFER,
                        src_access: AccessFlags::TRANSFER_READ,
                        dst_stage: compute,
                        dst_access: access,
                    },
                );
                rec.memory_barrier((compute, AccessFlags::SHADER_WRITE), (compute, access));
            }
            Some(carry) => {
                for image in [&self.output, carry] {
                    rec.transition(image, Transition::TO_CLEAR);
                    rec.clear_to_zero(image);
                }
                let cleared = (PipelineStageFlags::TRANSFER, AccessFlags::TRANSFER_WRITE);
                rec.memory_barrier(cleared, (compute, access));
            }
        }
    }

    /// Copies the finished image to the readback buffer, visible to the host.
    pub fn record_readback<'a>(&'a self, rec: &mut Recorder<'a>) -> Result<()> {
        rec.transition(
            &self.output,
            Transition {
                old: ImageLayout::GENERAL,
                new: ImageLayout::TRANSFER_SRC_OPTIMAL,
                src_stage: PipelineStageFlags::COMPUTE_SHADER,
                src_access: AccessFlags::SHADER_WRITE,
                dst_stage: PipelineStageFlags::TRANSFER,
                dst_access: AccessFlags::TRANSFER_READ,
            },
        );
        rec.copy_image_to_buffer(
            &self.output,
            ImageLayout::TRANSFER_SRC_OPTIMAL,
            &self.readback,
        )?;
        // The readback copy and the march's counter atomics, for the host.
        rec.memory_barrier(
            (
                PipelineStageFlags::TRANSFER | PipelineStageFlags::COMPUTE_SHADER,
                AccessFlags::TRANSFER_WRITE | AccessFlags::SHADER_WRITE,
            ),
            (PipelineStageFlags::HOST, AccessFlags::HOST_READ),
        );
        Ok(())
    }

    /// The image, row 0 at the top, after the frame's submission finished.
    pub fn pixels(&self) -> Vec<[f32; 4]> {
        bytemuck::pod_collect_to_vec(self.readback.read())
    }

    /// Samples taken, bricks visited and bricks skipped, summed over the rows.
    pub fn counts(&self) -> [u64; 3] {
        let rows: Vec<[u32; shared::ROW_COUNTERS as usize]> =
            bytemuck::pod_collect_to_vec(self.counters.read());
        let sum = |c: u32| rows.iter().map(|r| r[c as usize] as u64).sum();
        [
            sum(shared::COUNTER_SAMPLES),
            sum(shared::COUNTER_BRICKS_VISITED),
            sum(shared::COUNTER_BRICKS_SKIPPED),
        ]
    }
}
