//! Recording and submitting one command buffer.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use ash::vk;

use super::buffer::Buffer;
use super::descriptors::{DescriptorPool, DescriptorSet};
use super::device::Device;
use super::image::{color_range, Image};
use super::pipeline::{push_bytes, ComputePipeline};
use super::queries::QueryPool;
use super::shader::Shader;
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

    /// A fresh image (contents discarded) to GENERAL, for a clear.
    pub const TO_CLEAR: Transition = Transition {
        old: vk::ImageLayout::UNDEFINED,
        new: vk::ImageLayout::GENERAL,
        src_stage: vk::PipelineStageFlags::TOP_OF_PIPE,
        src_access: vk::AccessFlags::empty(),
        dst_stage: vk::PipelineStageFlags::TRANSFER,
        dst_access: vk::AccessFlags::TRANSFER_WRITE,
    };
}

/// A descriptor set held by a [`Recorder`], from [`Recorder::bind`]; it
/// names its recorder, so another recorder refuses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SetId {
    recorder: u64,
    index: usize,
}

/// Numbers recorders, for [`SetId`].
static RECORDERS: AtomicU64 = AtomicU64::new(0);

/// Anything a submission keeps alive until its fence signals.
trait Kept {}
impl<T> Kept for T {}

/// A primary command buffer being recorded; `submit` runs it and waits.
///
/// Everything a command refers to is borrowed for `'a`, so the borrow
/// checker keeps it alive until the recorder is gone, which `submit` makes
/// wait for the fence; what the caller would otherwise drop early (staging
/// buffers) is handed over with [`Recorder::keep`]. Each recorder has its
/// own command pool, so recorders on several threads never share one.
pub struct Recorder<'a> {
    device: Arc<Device>,
    pool: vk::CommandPool,
    raw: vk::CommandBuffer,
    fence: vk::Fence,
    kept: Vec<Box<dyn Kept + 'a>>,
    /// The descriptor sets bound so far; [`SetId`] indexes them.
    sets: Vec<DescriptorSet<'a>>,
    /// This recorder's number, which its [`SetId`]s carry.
    id: u64,
    /// The query pools reset in this command buffer (timestamps need it).
    reset: Vec<vk::QueryPool>,
    /// Submitted and not known to have finished: Drop waits for the device.
    in_flight: bool,
}

impl<'a> Recorder<'a> {
    pub fn begin(device: &Arc<Device>) -> Result<Recorder<'a>> {
        let mut recorder = Recorder {
            device: Arc::clone(device),
            pool: vk::CommandPool::null(),
            raw: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
            kept: Vec::new(),
            sets: Vec::new(),
            id: RECORDERS.fetch_add(1, Ordering::Relaxed),
            reset: Vec::new(),
            in_flight: false,
        };
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(device.queue_family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: valid create info; Drop destroys what was created if a later step fails.
        recorder.pool = unsafe { device.raw.create_command_pool(&pool_info, None) }
            .map_err(Error::vk("vkCreateCommandPool"))?;
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(recorder.pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool is this recorder's own; nothing else records into it.
        recorder.raw = unsafe { device.raw.allocate_command_buffers(&alloc) }
            .map_err(Error::vk("vkAllocateCommandBuffers"))?[0];
        // SAFETY: as above.
        recorder.fence = unsafe {
            device
                .raw
                .create_fence(&vk::FenceCreateInfo::default(), None)
        }
        .map_err(Error::vk("vkCreateFence"))?;
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: a freshly allocated command buffer.
        unsafe { device.raw.begin_command_buffer(recorder.raw, &begin) }
            .map_err(Error::vk("vkBeginCommandBuffer"))?;
        Ok(recorder)
    }

    /// Keeps `value` alive until the submission has finished.
    pub fn keep(&mut self, value: impl Sized + 'a) {
        self.kept.push(Box::new(value));
    }

    /// Allocates a set for `pipeline` from `pool` pointing at `bindings`;
    /// the recorder holds it until the submission has finished.
    pub fn bind<S: Shader>(
        &mut self,
        pool: &'a DescriptorPool,
        pipeline: &'a ComputePipeline<S>,
        bindings: S::Bindings<'a>,
    ) -> Result<SetId> {
        self.sets.push(pool.bind(pipeline, bindings)?);
        Ok(SetId {
            recorder: self.id,
            index: self.sets.len() - 1,
        })
    }

    pub fn transition(&mut self, image: &'a Image, t: Transition) {
        let barrier = vk::ImageMemoryBarrier::default()
            .old_layout(t.old)
            .new_layout(t.new)
            .src_access_mask(t.src_access)
            .dst_access_mask(t.dst_access)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .image(image.raw)
            .subresource_range(color_range());
        // SAFETY: recording state; the image is borrowed for the recorder's life.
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
    pub fn copy_buffer_to_image(&mut self, buffer: &'a Buffer, image: &'a Image) -> Result<()> {
        self.copy_raw(buffer, image)
    }

    /// [`Recorder::copy_buffer_to_image`] from a buffer the recorder then
    /// keeps (a staging buffer nobody else needs).
    pub fn copy_owned_buffer_to_image(&mut self, buffer: Buffer, image: &'a Image) -> Result<()> {
        self.copy_raw(&buffer, image)?;
        self.keep(buffer);
        Ok(())
    }

    fn copy_raw(&mut self, buffer: &Buffer, image: &Image) -> Result<()> {
        if buffer.size < image.desc.bytes() {
            return Err(Error::Internal(format!(
                "copying {} bytes into an image of {}",
                buffer.size,
                image.desc.bytes()
            )));
        }
        let region = copy_region(image);
        // SAFETY: the buffer holds the image's texels (checked); image is in
        // TRANSFER_DST_OPTIMAL; both outlive the submission (borrowed or kept).
        unsafe {
            self.device.raw.cmd_copy_buffer_to_image(
                self.raw,
                buffer.raw,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            )
        };
        Ok(())
    }

    /// Copies all of `image` (in `layout`) into `buffer`, tightly packed.
    pub fn copy_image_to_buffer(
        &mut self,
        image: &'a Image,
        layout: vk::ImageLayout,
        buffer: &'a Buffer,
    ) -> Result<()> {
        if buffer.size < image.desc.bytes() {
            return Err(Error::Internal(format!(
                "reading an image of {} bytes into {}",
                image.desc.bytes(),
                buffer.size
            )));
        }
        let region = copy_region(image);
        // SAFETY: the buffer holds the image's texels (checked).
        unsafe {
            self.device.raw.cmd_copy_image_to_buffer(
                self.raw,
                image.raw,
                layout,
                buffer.raw,
                &[region],
            )
        };
        Ok(())
    }

    /// Clears all of `image` (in GENERAL layout, made with TRANSFER_DST
    /// usage) to zero: a transfer write.
    pub fn clear_to_zero(&mut self, image: &'a Image) {
        let range = crate::vk::image::color_range();
        let zero = vk::ClearColorValue { float32: [0.0; 4] };
        // SAFETY: recording state; one colour mip level and layer, which every
        // image here has, in the GENERAL layout the caller promises.
        unsafe {
            self.device.raw.cmd_clear_color_image(
                self.raw,
                image.raw,
                vk::ImageLayout::GENERAL,
                &zero,
                &[range],
            )
        };
    }

    pub fn fill_buffer(&mut self, buffer: &'a Buffer, value: u32) {
        // SAFETY: recording state; whole-buffer fill.
        unsafe {
            self.device
                .raw
                .cmd_fill_buffer(self.raw, buffer.raw, 0, vk::WHOLE_SIZE, value)
        };
    }

    /// Binds `pipeline` with `set` and `push`, then dispatches workgroups
    /// covering `threads` invocations (the shader's local size divides them).
    pub fn dispatch<S: Shader>(
        &mut self,
        pipeline: &'a ComputePipeline<S>,
        set: SetId,
        push: &S::Push,
        threads: [u32; 3],
    ) -> Result<()> {
        let set = self
            .sets
            .get(set.index)
            .filter(|_| set.recorder == self.id)
            .ok_or_else(|| Error::Internal("a descriptor set of another recorder".into()))?;
        if set.layout != pipeline.set_layout {
            return Err(Error::Internal(format!(
                "a descriptor set of another layout dispatched with {}",
                S::NAME
            )));
        }
        let groups = pipeline.groups(threads);
        let bytes = bytemuck::bytes_of(push);
        // SAFETY: recording state; the set was made for this layout (checked);
        // the push bytes are the size of the layout's range (both S::Push).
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
            if push_bytes::<S>() > 0 {
                d.cmd_push_constants(
                    self.raw,
                    pipeline.layout,
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    bytes,
                );
            }
            d.cmd_dispatch(self.raw, groups[0], groups[1], groups[2]);
        }
        Ok(())
    }

    pub fn reset_queries(&mut self, queries: &'a QueryPool) {
        // SAFETY: recording state, outside any render pass.
        unsafe {
            self.device
                .raw
                .cmd_reset_query_pool(self.raw, queries.raw, 0, queries.count)
        };
        self.reset.push(queries.raw);
    }

    /// Writes timestamp `index` once all earlier commands have finished.
    pub fn timestamp(&mut self, queries: &'a QueryPool, index: u32) -> Result<()> {
        if index >= queries.count || !self.reset.contains(&queries.raw) {
            return Err(Error::Internal(format!(
                "timestamp {index} of a pool of {} not reset in this command buffer",
                queries.count
            )));
        }
        // SAFETY: index < count and the pool was reset earlier in this buffer (both checked).
        unsafe {
            self.device.raw.cmd_write_timestamp(
                self.raw,
                vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                queries.raw,
                index,
            )
        };
        Ok(())
    }

    /// Ends recording, submits to the compute queue and waits for completion;
    /// then releases what it kept.
    pub fn submit(mut self) -> Result<()> {
        // SAFETY: recording state.
        unsafe { self.device.raw.end_command_buffer(self.raw) }
            .map_err(Error::vk("vkEndCommandBuffer"))?;
        let buffers = [self.raw];
        let submit = vk::SubmitInfo::default().command_buffers(&buffers);
        self.device.submit(&submit, self.fence)?;
        self.in_flight = true;
        // SAFETY: the fence belongs to this device and was just submitted.
        unsafe {
            self.device
                .raw
                .wait_for_fences(&[self.fence], true, u64::MAX)
        }
        .map_err(Error::vk("vkWaitForFences"))?;
        self.in_flight = false;
        Ok(())
    }
}

fn copy_region(image: &Image) -> vk::BufferImageCopy {
    let e = image.desc.extent;
    let (depth, layers) = if image.desc.arrayed {
        (1, e[2])
    } else {
        (e[2], 1)
    };
    vk::BufferImageCopy {
        buffer_offset: 0,
        buffer_row_length: 0,
        buffer_image_height: 0,
        image_subresource: vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: layers,
        },
        image_offset: vk::Offset3D::default(),
        image_extent: vk::Extent3D {
            width: e[0],
            height: e[1],
            depth,
        },
    }
}

impl Drop for Recorder<'_> {
    fn drop(&mut self) {
        if self.in_flight {
            // The wait failed: make sure the device is done before anything goes.
            self.device.wait_idle();
        }
        // SAFETY: the submission finished (or never happened); destroying the
        // pool frees its command buffer; null handles are ignored.
        unsafe {
            self.device.raw.destroy_fence(self.fence, None);
            self.device.raw.destroy_command_pool(self.pool, None);
        }
        // `sets` and `kept` drop after this body: after the work that used them.
    }
}
