//! A descriptor set for one pipeline, with the pool it came from.

use std::sync::Arc;

use ash::vk;

use super::buffer::Buffer;
use super::device::Device;
use super::image::{Image, Sampler};
use super::pipeline::ComputePipeline;
use crate::error::{Error, Result};

/// What one binding points at.
pub enum Binding<'a> {
    /// A combined image sampler, read in `layout`.
    Sampled(&'a Image, &'a Sampler, vk::ImageLayout),
    /// A storage image, always in GENERAL layout.
    Storage(&'a Image),
    Uniform(&'a Buffer),
    StorageBuffer(&'a Buffer),
}

pub struct DescriptorSet {
    device: Arc<Device>,
    pool: vk::DescriptorPool,
    pub(crate) raw: vk::DescriptorSet,
}

impl DescriptorSet {
    /// Allocates a set for `pipeline` and writes `bindings` (binding i = bindings[i]).
    pub fn new(
        device: &Arc<Device>,
        pipeline: &ComputePipeline,
        bindings: &[Binding],
    ) -> Result<DescriptorSet> {
        let sizes: Vec<_> = pipeline
            .bindings
            .iter()
            .map(|&ty| vk::DescriptorPoolSize {
                ty,
                descriptor_count: 1,
            })
            .collect();
        let pool_info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(1)
            .pool_sizes(&sizes);
        // SAFETY: valid create info on a live device.
        let pool = unsafe { device.raw.create_descriptor_pool(&pool_info, None) }
            .map_err(Error::vk("vkCreateDescriptorPool"))?;
        let mut set = DescriptorSet {
            device: Arc::clone(device),
            pool,
            raw: vk::DescriptorSet::null(),
        };
        let layouts = [pipeline.set_layout];
        let alloc = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(pool)
            .set_layouts(&layouts);
        // SAFETY: the pool was sized for exactly this layout.
        set.raw = unsafe { device.raw.allocate_descriptor_sets(&alloc) }
            .map_err(Error::vk("vkAllocateDescriptorSets"))?[0];

        let image_infos: Vec<[vk::DescriptorImageInfo; 1]> = bindings
            .iter()
            .map(|b| match b {
                Binding::Sampled(image, sampler, layout) => [vk::DescriptorImageInfo {
                    sampler: sampler.raw,
                    image_view: image.view,
                    image_layout: *layout,
                }],
                Binding::Storage(image) => [vk::DescriptorImageInfo {
                    sampler: vk::Sampler::null(),
                    image_view: image.view,
                    image_layout: vk::ImageLayout::GENERAL,
                }],
                _ => [vk::DescriptorImageInfo::default()],
            })
            .collect();
        let buffer_infos: Vec<[vk::DescriptorBufferInfo; 1]> = bindings
            .iter()
            .map(|b| match b {
                Binding::Uniform(buffer) | Binding::StorageBuffer(buffer) => {
                    [vk::DescriptorBufferInfo {
                        buffer: buffer.raw,
                        offset: 0,
                        range: vk::WHOLE_SIZE,
                    }]
                }
                _ => [vk::DescriptorBufferInfo::default()],
            })
            .collect();
        let writes: Vec<_> = bindings
            .iter()
            .zip(&pipeline.bindings)
            .enumerate()
            .map(|(i, (b, &ty))| {
                let write = vk::WriteDescriptorSet::default()
                    .dst_set(set.raw)
                    .dst_binding(i as u32)
                    .descriptor_type(ty);
                match b {
                    Binding::Sampled(..) | Binding::Storage(_) => write.image_info(&image_infos[i]),
                    Binding::Uniform(_) | Binding::StorageBuffer(_) => {
                        write.buffer_info(&buffer_infos[i])
                    }
                }
            })
            .collect();
        // SAFETY: every write targets a binding of the set's layout with live resources.
        unsafe { device.raw.update_descriptor_sets(&writes, &[]) };
        Ok(set)
    }
}

impl Drop for DescriptorSet {
    fn drop(&mut self) {
        // SAFETY: destroying the pool frees its set; no pending work uses it.
        unsafe { self.device.raw.destroy_descriptor_pool(self.pool, None) };
    }
}
