//! The passes composite runs before marching when it does not classify
//! interpolated values: the pre-integrated segment table (`preint.comp`),
//! the pre-classified RGBA volume (`classify.comp`), or a 2D TF's table
//! (uploaded). All read the baked TF table, which already holds the step's
//! opacity, so the output is rebuilt when the method, TF, window or step
//! changes (see [`key`]) and reused otherwise; the table costs 256² short
//! integrals (two layers: each segment, and its share weighted toward its
//! back end, for lighting), the volume one pass over it.

use std::sync::Arc;

use super::shaders::{classify, preint, Classify, Preint};
use super::upload;
use super::Tables;
use crate::error::{Error, Result};
use crate::render::scene::{Classification, Scene};
use crate::vk::{
    Buffer, ComputePipeline, DescriptorPool, Device, Format, Image, ImageDesc, ImageLayout,
    ImageUsageFlags, Recorder, Sampled, Sampler, Transition,
};

/// Entries per axis of the pre-integrated table, by default (`TableSizes`).
pub const PREINT_SIZE: u32 = 256;
/// Sub-steps of a segment that crosses the whole default TF table (one per
/// 8 entries; a larger table gets as many per entry).
pub const PREINT_MAX_STEPS: u32 = 512;

/// What a pass' output depends on: the method and the baked table with its
/// coordinate map (which fold in the TF, the window and the step). A frame
/// whose key matches the last one reuses its output.
pub fn key(which: Classification, table: &[[f64; 4]], tf_map: [f64; 2]) -> u64 {
    key_sized(which, table, tf_map, 0)
}

/// [`key`] for an output of `size` entries per axis (the pre-integrated table).
fn key_sized(which: Classification, table: &[[f64; 4]], tf_map: [f64; 2], size: u32) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    which.hash(&mut h);
    size.hash(&mut h);
    for v in table.iter().flatten().chain(&tf_map) {
        v.to_bits().hash(&mut h);
    }
    h.finish()
}

/// The pre-classified volume of `dims` voxels: premultiplied RGBA16F.
pub fn classified_volume(dims: [u32; 3]) -> ImageDesc {
    ImageDesc::volume(dims, Format::R16G16B16A16_SFLOAT, storage())
}

/// What this frame records for the pass.
pub enum Pending {
    /// The cached output serves (or post-classification needs none).
    Nothing,
    /// The 2D TF table's texels, staged for upload.
    Upload(Buffer),
    /// The pre-integration or pre-classification dispatch.
    Dispatch(Classification),
}

/// The output binding `classified` reads, with its layout and key.
struct Output {
    key: u64,
    image: Image,
    layout: ImageLayout,
    /// Whether it was made from the volume (the pre-classified one).
    of_volume: bool,
}

/// The pipelines (built the first time a scene asks) and the last output.
#[derive(Default)]
pub struct ClassifyPass {
    classify: Option<ComputePipeline<Classify>>,
    preint: Option<ComputePipeline<Preint>>,
    output: Option<Output>,
}

/// What the passes read: the value texture, the TF table and their sampler.
#[derive(Clone, Copy)]
pub struct Inputs<'a> {
    pub value: &'a Image,
    pub lut: &'a Image,
    pub sampler: &'a Sampler,
    /// The exact table coordinate map u = q·x + y.
    pub tf_map: [f64; 2],
}

impl ClassifyPass {
    /// The output for binding `classified`, with its layout.
    pub fn output(&self) -> Option<(&Image, ImageLayout)> {
        self.output.as_ref().map(|o| (&o.image, o.layout))
    }

    /// Drops the output (a frame that failed may have left it unwritten).
    pub fn forget(&mut self) {
        self.output = None;
    }

    /// Drops the output if it was made from the volume's voxels (another
    /// piece of a volume rendered in pieces replaces them).
    pub fn forget_volume(&mut self) {
        if self.output.as_ref().is_some_and(|o| o.of_volume) {
            self.output = None;
        }
    }

    /// Bytes the kept output holds on the device.
    pub fn bytes(&self) -> u64 {
        self.output.as_ref().map_or(0, |o| o.image.allocated_bytes)
    }

    /// Makes this frame's output unless the cached one serves; `heap_left`
    /// is what the device-local heap has beside everything else kept.
    pub fn prepare(
        &mut self,
        device: &Arc<Device>,
        scene: &Scene,
        tables: &Tables,
        (dims, tf_map): ([u32; 3], [f64; 2]),
        heap_left: u64,
    ) -> Result<Pending> {
        let key = match &tables.tf2d {
            Some((baked, _)) => key(scene.classification, baked, tf_map),
            None if scene.classification == Classification::Preint => {
                let size = scene.tables.preint;
                key_sized(scene.classification, &tables.table, tf_map, size)
            }
            None => key(scene.classification, &tables.table, tf_map),
        };
        if tables.tf2d.is_none() && scene.classification == Classification::Post {
            self.output = None;
            return Ok(Pending::Nothing);
        }
        if self.output.as_ref().is_some_and(|o| o.key == key) {
            return Ok(Pending::Nothing);
        }
        self.output = None;
        if let (Some((baked, columns)), Some(t)) = (&tables.tf2d, &scene.tf2d) {
            let (image, staging) = tf2d_table(device, baked, [*columns as u32, t.rows as u32])?;
            let layout = ImageLayout::SHADER_READ_ONLY_OPTIMAL;
            let of_volume = false;
            self.output = Some(Output {
                key,
                image,
                layout,
                of_volume,
            });
            return Ok(Pending::Upload(staging));
        }
        let which = scene.classification;
        let (desc, label) = match which {
            Classification::Preint => (
                ImageDesc::layers(
                    [scene.tables.preint, scene.tables.preint, 2],
                    Format::R32G32B32A32_SFLOAT,
                    storage(),
                ),
                "pre-integrated table",
            ),
            _ => (classified_volume(dims), "pre-classified volume"),
        };
        // Lavapipe accepts allocations past its heap: check ourselves (and
        // `Image::new` its sides).
        if desc.bytes() > heap_left {
            return Err(Error::DeviceLimit {
                what: label.into(),
                detail: format!(
                    "needs {} bytes, {heap_left} are left in the device-local heap; try --classification post",
                    desc.bytes(),
                ),
            });
        }
        match which {
            Classification::Preint => {
                super::built(&mut self.preint, || ComputePipeline::new(device, &()))?;
            }
            _ => {
                super::built(&mut self.classify, || ComputePipeline::new(device, &()))?;
            }
        }
        let image = Image::new(device, desc, label)?;
        let layout = ImageLayout::GENERAL;
        let of_volume = which == Classification::Pre;
        self.output = Some(Output {
            key,
            image,
            layout,
            of_volume,
        });
        Ok(Pending::Dispatch(which))
    }

    /// Records what `prepare` left pending; returns whether a pass ran.
    pub fn record<'a>(
        &'a self,
        rec: &mut Recorder<'a>,
        pool: &'a DescriptorPool,
        pending: Pending,
        inputs: Inputs<'a>,
    ) -> Result<bool> {
        let (which, image) = match (pending, &self.output) {
            (Pending::Nothing, _) | (_, None) => return Ok(false),
            (Pending::Upload(staging), Some(out)) => {
                upload::record_staged(rec, staging, &out.image)?;
                return Ok(false);
            }
            (Pending::Dispatch(which), Some(out)) => (which, &out.image),
        };
        let missing = || Error::Internal("classification recorded before it was prepared".into());
        let lut = Sampled::read_only(inputs.lut, inputs.sampler);
        rec.transition(image, Transition::TO_STORAGE_WRITE);
        if which == Classification::Preint {
            let pipeline = self.preint.as_ref().ok_or_else(missing)?;
            let set = rec.bind(
                pool,
                pipeline,
                preint::Bindings {
                    tf: lut,
                    preint: image,
                },
            )?;
            let size = image.desc.extent[0];
            let push = preint::Push {
                size,
                tf_size: lut.image.desc.extent[0],
                max_steps: PREINT_MAX_STEPS.max(lut.image.desc.extent[0] / 8),
            };
            rec.dispatch(pipeline, set, &push, [size, size, 1])?;
        } else {
            let pipeline = self.classify.as_ref().ok_or_else(missing)?;
            let bindings = classify::Bindings {
                value: Sampled::read_only(inputs.value, inputs.sampler),
                tf: lut,
                classified: image,
            };
            let set = rec.bind(pool, pipeline, bindings)?;
            let dims = inputs.value.desc.extent;
            let [x, y] = inputs.tf_map;
            let push = classify::Push {
                dims: super::ivec4(dims, 0),
                tf_map: [x as f32, y as f32, 0.0, 0.0],
                tf_size: lut.image.desc.extent[0],
            };
            rec.dispatch(pipeline, set, &push, dims)?;
        }
        super::after_compute_writes(rec, false);
        Ok(true)
    }
}

/// The 2D TF's baked table as one columns × rows RGBA32F layer, staged.
fn tf2d_table(device: &Arc<Device>, baked: &[[f64; 4]], size: [u32; 2]) -> Result<(Image, Buffer)> {
    let desc = ImageDesc::layers(
        [size[0], size[1], 1],
        Format::R32G32B32A32_SFLOAT,
        ImageUsageFlags::SAMPLED,
    );
    upload::staged_image(device, desc, "2D TF table", |bytes| {
        upload::write_rgba32f(bytes, baked)
    })
}

fn storage() -> ImageUsageFlags {
    ImageUsageFlags::STORAGE | ImageUsageFlags::SAMPLED
}
