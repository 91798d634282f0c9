//! Recording and submitting one command buffer, and timestamp queries.

use std::sync::Arc;

use ash::vk;

use super::buffer::Buffer;
use super::descriptors::DescriptorSet;
use super::device::Device;
use super::image::{color_range, Image};
use super::pipeline::ComputePipeline;
use crate::error::{Error, Result};

/// One layout transition with the access scopes either side of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    pub old: vk::ImageLayout,
    pub new: vk::ImageLayout,
    pub src_stage: vk::PipelineStageFlags,
    pub src_access: vk::AccessFlags,
    pub dst_stage: vk::PipelineStageFlags,
    pub dst_access: vk::AccessFlags,
}

impl Transition {
    /// A fresh image (contents discarded) to GENERAL, for compute-shader writes.
    pub const TO_STORAGE_WRITE: Transition = Transition {
        old: vk::ImageLayout::UNDEFINED,
        new: vk::ImageLayout::GENERAL,
        src_stage: vk::PipelineStageFlags::TOP_OF_PIPE,
        src_access: vk::AccessFlags::empty(),
        dst_stage: vk::PipelineStageFlags::COMPUTE_SHADER,
        dst_access: vk::AccessFlags::SHADER_WRITE,
    };
}

/// A primary command buffer being recorded; `submit` runs it and waits.
pub struct Recorder {
    device: Arc<Device>,
    raw: vk::CommandBuffer,
    fence: vk::Fence,
}

impl Recorder {
    pub fn begin(device: &Arc<Device>) -> Result<Recorder> {
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(device.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool belongs to this device; only this thread records into it.
        let raw = unsafe { device.raw.allocate_command_buffers(&alloc) }
            .map_err(Error::vk("vkAllocateCommandBuffers"))?[0];
        let mut recorder = Recorder {
            device: Arc::clone(device),
            raw,
            fence: vk::Fence::null(),
        };
        // SAFETY: valid create info; Drop frees what was created if a later step fails.
        recorder.fence = unsafe {
            device
                .raw
                .create_fence(&vk::FenceCreateInfo::default(), None)
        }
        .map_err(Error::vk("vkCreateFence"))?;
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: a freshly allocated command buffer.
        unsafe { device.raw.begin_command_buffer(raw, &begin) }
            .map_err(Error::vk("vkBeginCommandBuffer"))?;
        Ok(recorder)
    }

    pub fn transition(&mut self, image: &Image, t: Transition) {
        let barrier = vk::ImageMemoryBarrier::default()
            .old_layout(t.old)
            .new_layout(t.new)
            .src_access_mask(t.src_access)
            .dst_access_mask(t.dst_access)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .image(image.raw)
            .subresource_range(color_range());
        // SAFETY: recording state; the image outlives the submission (callers hold it).
        unsafe {
            self.device.raw.cmd_pipeline_barrier(
                self.raw,
                t.src_stage,
                t.dst_stage,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[barrier],
            )
        };
    }

    /// A global memory dependency, e.g. shader writes before transfer or host reads.
    pub fn memory_barrier(
        &mut self,
        src: (vk::PipelineStageFlags, vk::AccessFlags),
        dst: (vk::PipelineStageFlags, vk::AccessFlags),
    ) {
        let barrier = vk::MemoryBarrier::default()
            .src_access_mask(src.1)
            .dst_access_mask(dst.1);
        // SAFETY: recording state.
        unsafe {
            self.device.raw.cmd_pipeline_barrier(
                self.raw,
                src.0,
                dst.0,
                vk::DependencyFlags::empty(),
                &[barrier],
                &[],
                &[],
            )
        };
    }

    /// Copies tightly packed texels from `buffer` into all of `image` (TRANSFER_DST layout).
    pub fn copy_buffer_to_image(&mut self, buffer: &Buffer, image: &Image) {
        let region = copy_region(image);
        // SAFETY: the buffer holds `image.desc.bytes()` bytes; image is in TRANSFER_DST_OPTIMAL.
        unsafe {
            self.device.raw.cmd_copy_buffer_to_image(
                self.raw,
                buffer.raw,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            )
        };
    }

    /// Copies all of `image` (in `layout`) into `buffer`, tightly packed.
    pub fn copy_image_to_buffer(
        &mut self,
        image: &Image,
        layout: vk::ImageLayout,
        buffer: &Buffer,
    ) {
        let region = copy_region(image);
        // SAFETY: the buffer was sized for the image's texels.
        unsafe {
            self.device.raw.cmd_copy_image_to_buffer(
                self.raw,
                image.raw,
                layout,
                buffer.raw,
                &[region],
            )
        };
    }

    pub fn fill_buffer(&mut self, buffer: &Buffer, value: u32) {
        // SAFETY: recording state; whole-buffer fill.
        unsafe {
            self.device
                .raw
                .cmd_fill_buffer(self.raw, buffer.raw, 0, vk::WHOLE_SIZE, value)
        };
    }

    /// Binds `pipeline` with `set` and `push` constants, then dispatches `groups`.
    pub fn dispatch(
        &mut self,
        pipeline: &ComputePipeline,
        set: &DescriptorSet,
        push: &[u8],
        groups: [u32; 3],
    ) {
        // SAFETY: recording state; the set was allocated for this pipeline's layout.
        unsafe {
            let d = &self.device.raw;
            d.cmd_bind_pipeline(self.raw, vk::PipelineBindPoint::COMPUTE, pipeline.raw);
            d.cmd_bind_descriptor_sets(
                self.raw,
                vk::PipelineBindPoint::COMPUTE,
                pipeline.layout,
                0,
                &[set.raw],
                &[],
            );
            if !push.is_empty() {
                d.cmd_push_constants(
                    self.raw,
                    pipeline.layout,
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    push,
                );
            }
            d.cmd_dispatch(self.raw, groups[0], groups[1], groups[2]);
        }
    }

    pub fn reset_queries(&mut self, queries: &QueryPool) {
        // SAFETY: recording state, outside any render pass.
        unsafe {
            self.device
                .raw
                .cmd_reset_query_pool(self.raw, queries.raw, 0, queries.count)
        };
    }

    /// Writes timestamp `index` once all earlier commands have finished.
    pub fn timestamp(&mut self, queries: &QueryPool, index: u32) {
        // SAFETY: index < count, the pool was reset earlier in this buffer.
        unsafe {
            self.device.raw.cmd_write_timestamp(
                self.raw,
                vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                queries.raw,
                index,
            )
        };
    }

    /// Ends recording, submits to the compute queue and waits for completion.
    pub fn submit(self) -> Result<()> {
        let d = &self.device.raw;
        // SAFETY: recording state; the fence is unsignalled; we wait before returning.
        unsafe {
            d.end_command_buffer(self.raw)
                .map_err(Error::vk("vkEndCommandBuffer"))?;
            let buffers = [self.raw];
            let submit = vk::SubmitInfo::default().command_buffers(&buffers);
            d.queue_submit(self.device.queue, &[submit], self.fence)
                .map_err(Error::vk("vkQueueSubmit"))?;
            d.wait_for_fences(&[self.fence], true, u64::MAX)
                .map_err(Error::vk("vkWaitForFences"))?;
        }
        Ok(())
    }
}

fn copy_region(image: &Image) -> vk::BufferImageCopy {
    let e = image.desc.extent;
    vk::BufferImageCopy {
        buffer_offset: 0,
        buffer_row_length: 0,
        buffer_image_height: 0,
        image_subresource: vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        },
        image_offset: vk::Offset3D::default(),
        image_extent: vk::Extent3D {
            width: e[0],
            height: e[1],
            depth: e[2],
        },
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // SAFETY: `submit` waited for the fence, or the buffer was never submitted.
        unsafe {
            self.device.raw.destroy_fence(self.fence, None);
            self.device
                .raw
                .free_command_buffers(self.device.command_pool, &[self.raw]);
        }
    }
}

/// Timestamp queries, read back in nanoseconds.
pub struct QueryPool {
    device: Arc<Device>,
    raw: vk::QueryPool,
    count: u32,
}

impl QueryPool {
    pub fn timestamps(device: &Arc<Device>, count: u32) -> Result<QueryPool> {
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(count);
        // SAFETY: valid create info on a live device.
        let raw = unsafe { device.raw.create_query_pool(&info, None) }
            .map_err(Error::vk("vkCreateQueryPool"))?;
        Ok(QueryPool {
            device: Arc::clone(device),
            raw,
            count,
        })
    }

    /// Every timestamp in nanoseconds, after the submission that wrote them completed.
    pub fn read_ns(&self) -> Result<Vec<f64>> {
        let mut ticks = vec![0u64; self.count as usize];
        // SAFETY: the writing submission has completed (Recorder::submit waits).
        unsafe {
            self.device.raw.get_query_pool_results(
                self.raw,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .map_err(Error::vk("vkGetQueryPoolResults"))?;
        let period = self.device.timestamp_period() as f64;
        Ok(ticks.iter().map(|&t| t as f64 * period).collect())
    }
}

impl QueryPool {
    /// Milliseconds between consecutive timestamps.
    pub fn elapsed_ms(&self) -> Result<Vec<f64>> {
        let ns = self.read_ns()?;
        Ok(ns
            .windows(2)
            .map(|w| (w[1] - w[0]).max(0.0) / 1e6)
            .collect())
    }
}

impl Drop for QueryPool {
    fn drop(&mut self) {
        // SAFETY: no pending work uses the pool.
        unsafe { self.device.raw.destroy_query_pool(self.raw, None) };
    }
}
