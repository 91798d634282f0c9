//! The value texels as a uniform texel buffer (`u_voxels`), read by exact
//! integration (`shaders/include/cells.glsl` fetches each cell's corners or
//! each voxel box): on lavapipe a texel buffer's `texelFetch` is one vector
//! gather, where a storage-buffer load at per-lane addresses is a loop over
//! the 8 lanes and a 3D `texelFetch` pays the texture's addressing (the
//! chest CT's DRR over voxel boxes, 256²: 31 against 59–73 and 79–86 ms with
//! the loads' data in L1). A GPU serves either from its caches.
//!
//! Made on the device the first time a scene integrates exactly, so no other
//! scene holds a second copy. Where every value is an integer and the span
//! at most 65535 (CT, most MRI), `shaders/voxels.comp` writes the integers
//! k = v − lo as R16 words, read as R16_UINT and divided by the span
//! (cells.glsl's `voxel`): the R32F texel bit for bit where the
//! device divides correctly rounded (lavapipe), in half the bytes (on lavapipe the chest CT's DRR 38–47 → 20–27 ms).
//! The words pass writes a slab of layers a dispatch, each slab bound on its
//! own (one storage binding addresses maxStorageBufferRange bytes: lavapipe
//! 128 MiB, 2²⁶ words' texels). Otherwise the texture's texels are copied
//! as they are (R32_UINT bits, R16 integers over 65535). Texels past one view's reach, or a format a driver
//! cannot read from a texel buffer, are read from the texture instead
//! (march.comp's `VOXEL_BUFFER` = `TEXELS_TEXTURE`).

use std::sync::Arc;

use super::shaders::{voxels, Voxels};
use super::upload::ValueTexture;
use super::{shared, OneOff};
use crate::error::Result;
use crate::render::texels::{TexelFormat, R16_STEPS};
use crate::vk::{
    AccessFlags, BufferRange, BufferUsageFlags, ComputePipeline, DescriptorPool, Device, Format,
    FormatFeatureFlags, ImageLayout, Limits, PipelineStageFlags, Sampled, Sampler, TexelBuffer,
    Transition,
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

/// The texels in a texel buffer, once a scene asked for them.
#[derive(Default)]
pub struct VoxelBuffer {
    texels: Option<TexelBuffer>,
    /// How march.comp reads the buffer's texels.
    read: Read,
    pipeline: Option<ComputePipeline<Voxels>>,
    /// GPU milliseconds of the copy, on the frame that made it.
    pub copy_ms: f64,
}

/// How march.comp turns the buffer's integers into stored values
/// (`VOXEL_BUFFER`, `texel_buffer.x`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum Read {
    /// No buffer: the texture.
    #[default]
    Texture,
    /// R32F bits.
    Bits,
    /// Integers divided by this.
    Integers(f32),
}

/// What the buffer holds: its view's format and bytes per texel, whether
/// the words pass writes it (else a copy of the texture), and how it reads.
struct Layout {
    format: (Format, u64),
    words: bool,
    read: Read,
}

impl Layout {
    /// The R16 words of an integer volume where they fit (a texel view
    /// spans them, and the words pass can bind them in slabs), else a copy
    /// of the texture's texels, else none.
    fn of(device: &Device, value: &ValueTexture) -> Option<Layout> {
        let words = Layout {
            format: (Format::R16_UINT, 2),
            words: true,
            read: Read::Integers(value.norm.span() as f32),
        };
        let copy = match value.format {
            TexelFormat::R32F => Layout {
                format: (Format::R32_UINT, 4),
                words: false,
                read: Read::Bits,
            },
            TexelFormat::R16 => Layout {
                format: (Format::R16_UINT, 2),
                words: false,
                read: Read::Integers(R16_STEPS as f32),
            },
        };
        let words_fit = value.integer_steps
            && value.format == TexelFormat::R32F
            && slab_layers(value.dims(), &device.limits).is_some()
            && fits(device, value, words.format);
        match words_fit {
            true => Some(words),
            false => fits(device, value, copy.format).then_some(copy),
        }
    }
}

impl VoxelBuffer {
    /// Makes the buffer from `value` unless it exists or cannot be bound
    /// whole; whether it made it now.
    pub fn ensure(
        &mut self,
        device: &Arc<Device>,
        (value, sampler): (&ValueTexture, &Sampler),
    ) -> Result<bool> {
        if self.texels.is_some() {
            return Ok(false);
        }
        let Some(layout) = Layout::of(device, value) else {
            return Ok(false);
        };
        let usage = match layout.words {
            true => BufferUsageFlags::STORAGE_BUFFER,
            false => BufferUsageFlags::TRANSFER_DST,
        };
        let padded = padded_texels(value);
        let buffer =
            TexelBuffer::device_local(device, layout.format, padded, usage, "voxel texels")?;
        self.copy_ms = match layout.words {
            true => self.write_integers(device, (value, sampler), &buffer)?,
            false => copy_texels(device, value, &buffer)?,
        };
        self.read = layout.read;
        self.texels = Some(buffer);
        Ok(true)
    }

    /// Runs `voxels.comp`: the integers v − lo as R16 words, a slab of
    /// layers a dispatch, each slab's words bound on their own (one
    /// storage binding addresses maxStorageBufferRange bytes).
    fn write_integers(
        &mut self,
        device: &Arc<Device>,
        (value, sampler): (&ValueTexture, &Sampler),
        buffer: &TexelBuffer,
    ) -> Result<f64> {
        let pipeline = super::built(&mut self.pipeline, || ComputePipeline::new(device, &()))?;
        let [x, y, z] = value.dims();
        let layers = slab_layers([x, y, z], &device.limits)
            .ok_or_else(|| crate::Error::Internal("R16 words chosen past one binding".into()))?;
        let slabs: Vec<u32> = (0..z).step_by(layers as usize).collect();
        let pool = DescriptorPool::new(device, slabs.len() as u32, slabs.len() as u32)?;
        let one = OneOff::new(device)?;
        let mut rec = one.begin()?;
        one.start(&mut rec)?;
        let layer = u64::from(x) * u64::from(y);
        for &z0 in &slabs {
            let texels = layer * u64::from(layers.min(z - z0));
            let bindings = voxels::Bindings {
                value: Sampled::read_only(&value.image, sampler),
                words: BufferRange {
                    buffer: &buffer.buffer,
                    offset: 2 * layer * u64::from(z0),
                    range: Some(4 * texels.div_ceil(2)),
                },
            };
            let set = rec.bind(&pool, pipeline, bindings)?;
            let push = voxels::Push {
                dims: super::ivec4([x, y, z], z0 as i32),
                span: [value.norm.span() as f32, 0.0, 0.0, 0.0],
            };
            rec.dispatch(pipeline, set, &push, [x.div_ceil(2), y, layers.min(z - z0)])?;
        }
        one.stop(&mut rec)?;
        super::after_compute_writes(&mut rec, false);
        one.finish(rec)
    }

    pub fn texels(&self) -> Option<&TexelBuffer> {
        self.texels.as_ref()
    }

    /// march.comp's `VOXEL_BUFFER` and `texel_buffer.x` for the buffer as it is.
    pub fn read(&self) -> (u32, f32) {
        match self.read {
            Read::Texture => (shared::TEXELS_TEXTURE, 1.0),
            Read::Bits => (shared::TEXELS_BITS, 1.0),
            Read::Integers(d) => (shared::TEXELS_INTEGERS, d),
        }
    }

    pub fn bytes(&self) -> u64 {
        self.texels.as_ref().map_or(0, |t| t.buffer.size())
    }
}

/// Copies the texture's texels into `buffer` as they are.
fn copy_texels(device: &Arc<Device>, value: &ValueTexture, buffer: &TexelBuffer) -> Result<f64> {
    let image = &value.image;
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
    one.finish(rec)
}

/// Layers per slab of the words pass (the last may hold fewer): as many as
/// one storage binding addresses, a multiple of the layers that keep each
/// slab's offset a multiple of minStorageBufferOffsetAlignment and its
/// first texel even (a word never spans two slabs). None: not one such
/// run fits (an odd layer of many texels with a coarse alignment: at 16
/// bytes a run is 8 layers, at 4095² texels 268 MB), and the texels are
/// copied instead.
fn slab_layers([x, y, z]: [u32; 3], limits: &Limits) -> Option<u32> {
    let layer = u64::from(x) * u64::from(y);
    let align = limits.storage_offset_alignment;
    let unit = (1..=2 * align).find(|&n| (n * layer) % 2 == 0 && (2 * n * layer) % align == 0)?;
    // Less a word: the last slab's odd texel count ends in a whole word.
    let most = limits.max_storage_buffer_range.saturating_sub(4) / (2 * layer);
    let layers = most / unit * unit;
    (layers > 0).then(|| layers.min(u64::from(z).next_multiple_of(unit)) as u32)
}

/// The texels rounded up to whole words: an odd count ends in half a word,
/// which the words pass writes whole.
fn padded_texels(value: &ValueTexture) -> u64 {
    let extent = value.image.desc.extent;
    extent
        .iter()
        .map(|&e| u64::from(e))
        .product::<u64>()
        .next_multiple_of(2)
}

fn readable(device: &Device, format: Format) -> bool {
    device
        .buffer_features(format)
        .contains(FormatFeatureFlags::UNIFORM_TEXEL_BUFFER)
}

/// Whether one texel-buffer view of `format` (and its bytes per texel)
/// spans the texels (padded to whole words; march.comp indexes them as an
/// `int`), and the heap holds them beside the texture.
fn fits(device: &Device, value: &ValueTexture, (format, texel_bytes): (Format, u64)) -> bool {
    let padded = padded_texels(value);
    let bytes = padded * texel_bytes;
    let l = device.limits;
    readable(device, format)
        && padded <= l.max_texel_buffer_elements.min(i32::MAX as u64)
        && bytes <= l.max_allocation_bytes
        && value.image.allocated_bytes + bytes <= l.device_local_heap_bytes
}

#[cfg(test)]
mod tests {
    use super::slab_layers;
    use crate::vk::Limits;

    fn limits(range: u64, alignment: u64) -> Limits {
        let mib = 1u64 << 20;
        Limits {
            max_image_dimension_1d: 4096,
            max_image_dimension_2d: 4096,
            max_image_dimension_3d: 4096,
            max_allocation_bytes: 2048 * mib,
            max_storage_buffer_range: range,
            storage_offset_alignment: alignment,
            max_texel_buffer_elements: 128 * mib,
            device_local_heap_bytes: 2048 * mib,
            max_push_constants_bytes: 128,
            timestamp_period_ns: 1,
            timestamps: true,
        }
    }

    /// Each slab starts on an even texel at an aligned byte offset, and its
    /// words (the last one's padded to a whole word) fit one binding.
    #[test]
    fn slabs_start_even_aligned_and_fit_one_binding() {
        let cases = [
            // (dims, range, alignment, layers a slab)
            ([416, 416, 389], 128 << 20, 16, 387), // even layer: any run
            ([415, 415, 391], 128 << 20, 16, 384), // odd layer: runs of 8
            ([415, 415, 391], 128 << 20, 256, 384), // odd layer: runs of 128
            ([3, 3, 10], 64, 4, 2),                // 9 texels a layer: runs of 2, 36 bytes
            ([5, 1, 3], 1 << 20, 64, 32),          // past the volume: one slab
        ];
        for (dims, range, alignment, want) in cases {
            let l = limits(range, alignment);
            let layers = slab_layers(dims, &l);
            assert_eq!(
                layers,
                Some(want),
                "{dims:?}, range {range}, alignment {alignment}"
            );
            let layer = u64::from(dims[0]) * u64::from(dims[1]);
            for z0 in (0..dims[2]).step_by(want as usize) {
                let texels = layer * u64::from(want.min(dims[2] - z0));
                assert_eq!(
                    (layer * u64::from(z0)) % 2,
                    0,
                    "{dims:?}: slab {z0} starts odd"
                );
                assert_eq!(
                    (2 * layer * u64::from(z0)) % alignment,
                    0,
                    "{dims:?}: slab {z0}"
                );
                assert!(
                    4 * texels.div_ceil(2) <= range,
                    "{dims:?}: slab {z0} too long"
                );
            }
        }
    }

    /// No run of layers fits: an odd layer whose aligned run is past the
    /// range.
    #[test]
    fn no_slab_when_no_aligned_run_fits() {
        assert_eq!(slab_layers([4095, 4095, 10], &limits(128 << 20, 16)), None);
        assert_eq!(slab_layers([1, 1, 10], &limits(2, 4)), None);
    }
}
