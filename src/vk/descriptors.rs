//! Descriptor pools and sets. A set borrows the pool it came from and the
//! resources it points at, so neither can go while the set lives; a pool is
//! reset (`&mut`) only once none of its sets is left.

use std::cell::Cell;
use std::marker::PhantomData;
use std::sync::Arc;

use ash::vk;

use super::device::Device;
use super::pipeline::ComputePipeline;
use super::shader::{Binding, BindingList, Shader};
use crate::error::{Error, Result};

/// The descriptor kinds voxray's shaders use.
const KINDS: [vk::DescriptorType; 5] = [
    vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
    vk::DescriptorType::STORAGE_IMAGE,
    vk::DescriptorType::UNIFORM_BUFFER,
    vk::DescriptorType::STORAGE_BUFFER,
    vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
];

/// A pool of `sets` sets with up to `per_kind` descriptors of each kind.
/// Allocating from a pool needs external synchronisation: a pool is `Send`
/// but not `Sync`, so only one thread at a time can hold it.
pub struct DescriptorPool {
    device: Arc<Device>,
    raw: vk::DescriptorPool,
    not_sync: PhantomData<Cell<()>>,
}

impl DescriptorPool {
    pub fn new(device: &Arc<Device>, sets: u32, per_kind: u32) -> Result<DescriptorPool> {
        let sizes = KINDS.map(|ty| vk::DescriptorPoolSize {
            ty,
            descriptor_count: per_kind,
        });
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(sets)
            .pool_sizes(&sizes);
        // SAFETY: valid create info on a live device.
        let raw = unsafe { device.raw.create_descriptor_pool(&info, None) }
            .map_err(Error::vk("vkCreateDescriptorPool"))?;
        Ok(DescriptorPool {
            device: Arc::clone(device),
            raw,
            not_sync: PhantomData,
        })
    }

    /// Frees every set at once; `&mut` proves none is still borrowed.
    pub fn reset(&mut self) -> Result<()> {
        // SAFETY: no DescriptorSet of this pool exists (they borrow it), and
        // every submission that used one has completed (Recorder::submit waits).
        unsafe {
            self.device
                .raw
                .reset_descriptor_pool(self.raw, vk::DescriptorPoolResetFlags::empty())
        }
        .map_err(Error::vk("vkResetDescriptorPool"))
    }

    /// A set for `pipeline` pointing at `bindings`.
    pub(crate) fn bind<'a, S: Shader>(
        &'a self,
        pipeline: &ComputePipeline<S>,
        bindings: S::Bindings<'a>,
    ) -> Result<DescriptorSet<'a>> {
        DescriptorSet::new(self, pipeline, &bindings.list())
    }
}

impl Drop for DescriptorPool {
    fn drop(&mut self) {
        // SAFETY: destroying the pool frees its sets; none is borrowed (they borrow the pool).
        unsafe { self.device.raw.destroy_descriptor_pool(self.raw, None) };
    }
}

/// A descriptor set of one pipeline's layout, valid while its pool and the
/// resources it points at live (`'a`).
pub struct DescriptorSet<'a> {
    pub(crate) raw: vk::DescriptorSet,
    pub(crate) layout: vk::DescriptorSetLayout,
    uses: PhantomData<&'a ()>,
}

impl<'a> DescriptorSet<'a> {
    /// Allocates a set for `pipeline` and writes `bindings` (binding i =
    /// bindings[i]), after checking their count and kinds against the layout.
    pub(crate) fn new<S: Shader>(
        pool: &'a DescriptorPool,
        pipeline: &ComputePipeline<S>,
        bindings: &[Binding<'a>],
    ) -> Result<DescriptorSet<'a>> {
        check_bindings::<S>(bindings)?;
        let device = &pool.device;
        check_ranges::<S>(&device.limits, bindings)?;
        let layouts = [pipeline.set_layout];
        let alloc = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(pool.raw)
            .set_layouts(&layouts);
        // SAFETY: the pool and layout are live; exhaustion is reported.
        let raw = unsafe { device.raw.allocate_descriptor_sets(&alloc) }
            .map_err(Error::vk("vkAllocateDescriptorSets"))?[0];
        write(device, raw, bindings);
        Ok(DescriptorSet {
            raw,
            layout: pipeline.set_layout,
            uses: PhantomData,
        })
    }
}

/// The bindings must match `S`'s layout one for one, kind for kind.
fn check_bindings<S: Shader>(bindings: &[Binding]) -> Result<()> {
    if bindings.len() != S::SLOTS.len() {
        return Err(Error::Internal(format!(
            "{} has {} bindings, {} were given",
            S::NAME,
            S::SLOTS.len(),
            bindings.len()
        )));
    }
    for (i, (b, slot)) in bindings.iter().zip(S::SLOTS).enumerate() {
        let image = match b {
            Binding::Sampled(s) => Some(s.image),
            Binding::Storage(image) => Some(*image),
            _ => None,
        };
        if let Some(image) = image {
            let format = slot.format.unwrap_or(image.desc.format);
            let shape = (image.desc.dimensions, image.desc.arrayed);
            if shape != (slot.dimensions, slot.arrayed) || image.desc.format != format {
                let arrayed = |a: bool| if a { " array" } else { "" };
                return Err(Error::Internal(format!(
                    "{} binding {i} ({}) is a {}D{} {:?} image, a {}D{} {:?} was given",
                    S::NAME,
                    slot.name,
                    slot.dimensions,
                    arrayed(slot.arrayed),
                    slot.format,
                    image.desc.dimensions,
                    arrayed(image.desc.arrayed),
                    image.desc.format
                )));
            }
        }
        if b.kind() != slot.kind {
            return Err(Error::Internal(format!(
                "{} binding {i} ({}) is {:?}, a {:?} was given",
                S::NAME,
                slot.name,
                slot.kind,
                b.kind()
            )));
        }
    }
    Ok(())
}

/// Each storage binding's bytes lie in its buffer, start at a multiple of
/// minStorageBufferOffsetAlignment and span at most maxStorageBufferRange
/// (lavapipe would not refuse them).
fn check_ranges<S: Shader>(limits: &super::Limits, bindings: &[Binding]) -> Result<()> {
    for (i, b) in bindings.iter().enumerate() {
        let Binding::StorageBuffer(r) = b else {
            continue;
        };
        let size = r.buffer.size;
        let range = r.range.unwrap_or(size.saturating_sub(r.offset));
        let inside = r.offset.checked_add(range).is_some_and(|end| end <= size);
        if !inside
            || r.offset % limits.storage_offset_alignment != 0
            || range > limits.max_storage_buffer_range
        {
            return Err(Error::Internal(format!(
                "{} binding {i}: bytes {}+{range} of a {size}-byte buffer (offsets a multiple \
                 of {}, ranges up to {})",
                S::NAME,
                r.offset,
                limits.storage_offset_alignment,
                limits.max_storage_buffer_range
            )));
        }
    }
    Ok(())
}

/// Writes every binding of a freshly allocated set.
fn write(device: &Device, set: vk::DescriptorSet, bindings: &[Binding]) {
    let image_infos: Vec<[vk::DescriptorImageInfo; 1]> = bindings
        .iter()
        .map(|b| match b {
            Binding::Sampled(s) => [vk::DescriptorImageInfo {
                sampler: s.sampler.raw,
                image_view: s.image.view,
                image_layout: s.layout,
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
            Binding::Uniform(buffer) => [vk::DescriptorBufferInfo {
                buffer: buffer.raw,
                offset: 0,
                range: vk::WHOLE_SIZE,
            }],
            Binding::StorageBuffer(r) => [vk::DescriptorBufferInfo {
                buffer: r.buffer.raw,
                offset: r.offset,
                range: r.range.unwrap_or(vk::WHOLE_SIZE),
            }],
            _ => [vk::DescriptorBufferInfo::default()],
        })
        .collect();
    let texel_views: Vec<[vk::BufferView; 1]> = bindings
        .iter()
        .map(|b| match b {
            Binding::TexelBuffer(t) => [t.view],
            _ => [vk::BufferView::null()],
        })
        .collect();
    let writes: Vec<_> = (0u32..)
        .zip(bindings)
        .map(|(i, b)| {
            let write = vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(i)
                .descriptor_type(b.kind());
            match b {
                Binding::Sampled(_) | Binding::Storage(_) => {
                    write.image_info(&image_infos[i as usize])
                }
                Binding::Uniform(_) | Binding::StorageBuffer(_) => {
                    write.buffer_info(&buffer_infos[i as usize])
                }
                Binding::TexelBuffer(_) => write.texel_buffer_view(&texel_views[i as usize]),
            }
        })
        .collect();
    // SAFETY: every write targets a binding of the set's layout (checked) with live resources.
    unsafe { device.raw.update_descriptor_sets(&writes, &[]) };
}
