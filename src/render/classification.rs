//! The passes composite runs before marching when it does not classify
//! interpolated values: the pre-integrated segment table (`preint.comp`) and
//! the pre-classified RGBA volume (`classify.comp`). Both read the baked TF
//! table, which already holds the step's opacity, so both are rebuilt when
//! the TF, window or step changes (see [`key`]); the table costs 256² short
//! integrals, the volume one pass over it.

use std::sync::Arc;

use super::scene::Classification;
use super::transfer::LUT_SIZE;
use crate::error::{Error, Result};
use crate::vk::{
    AccessFlags, Binding, ComputePipeline, DescriptorSet, DescriptorType, Device, Format, Image,
    ImageDesc, ImageLayout, ImageUsageFlags, PipelineDesc, PipelineStageFlags, Recorder, Sampler,
    Transition,
};

const PREINT_SPIRV: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/preint.spv"));
const CLASSIFY_SPIRV: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/classify.spv"));

/// Entries per axis of the pre-integrated table.
pub const PREINT_SIZE: u32 = 256;
/// Sub-steps of a segment that crosses the whole TF table.
pub const PREINT_MAX_STEPS: u32 = 512;

const PREINT_BINDINGS: [DescriptorType; 2] = [
    DescriptorType::COMBINED_IMAGE_SAMPLER,
    DescriptorType::STORAGE_IMAGE,
];
const CLASSIFY_BINDINGS: [DescriptorType; 3] = [
    DescriptorType::COMBINED_IMAGE_SAMPLER,
    DescriptorType::COMBINED_IMAGE_SAMPLER,
    DescriptorType::STORAGE_IMAGE,
];

/// The two pipelines, compiled the first time a scene asks for them.
#[derive(Default)]
pub struct Pipelines {
    preint: Option<ComputePipeline>,
    classify: Option<ComputePipeline>,
}

impl Pipelines {
    fn get(&mut self, device: &Arc<Device>, which: Classification) -> Result<&ComputePipeline> {
        let (slot, spirv, bindings): (_, _, &[DescriptorType]) = match which {
            Classification::Preint => (&mut self.preint, PREINT_SPIRV, &PREINT_BINDINGS),
            _ => (&mut self.classify, CLASSIFY_SPIRV, &CLASSIFY_BINDINGS),
        };
        if slot.is_none() {
            *slot = Some(ComputePipeline::new(
                device,
                &PipelineDesc {
                    spirv,
                    bindings,
                    push_constant_bytes: 48,
                    specialization: &[],
                },
            )?);
        }
        slot.as_ref()
            .ok_or_else(|| Error::Scene("classification pipeline".into()))
    }
}

/// A recorded classification pass: its output (left in GENERAL) and the
/// descriptor set, which must live until the frame's submission finishes.
pub struct Pass {
    pub image: Image,
    pub set: DescriptorSet,
}

/// What a pass' output depends on: the method and the baked table with its
/// coordinate map (which fold in the TF, the window and the step). A frame
/// whose key matches the last one reuses its output.
pub fn key(which: Classification, table: &[[f64; 4]], tf_map: [f64; 2]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    which.hash(&mut h);
    for v in table.iter().flatten().chain(&tf_map) {
        v.to_bits().hash(&mut h);
    }
    h.finish()
}

/// What the passes read: the value texture, the baked TF table and its
/// exact-coordinate map (u = q·x + y).
pub struct Inputs<'a> {
    pub value: &'a Image,
    pub lut: &'a Image,
    pub sampler: &'a Sampler,
    pub tf_map: [f64; 2],
    /// Bytes the device-local heap has left for this pass' output.
    pub heap_left: u64,
}

/// Records the pass `which` needs into `rec` (after the TF table's upload);
/// `None` for post-classification.
pub fn record(
    device: &Arc<Device>,
    pipelines: &mut Pipelines,
    which: Classification,
    inputs: &Inputs,
    rec: &mut Recorder,
) -> Result<Option<Pass>> {
    if which == Classification::Post {
        return Ok(None);
    }
    let pipeline = pipelines.get(device, which)?;
    let storage = ImageUsageFlags::STORAGE | ImageUsageFlags::SAMPLED;
    let (desc, label, push, groups) = match which {
        Classification::Preint => {
            let desc = ImageDesc::volume(
                [PREINT_SIZE, PREINT_SIZE, 1],
                Format::R32G32B32A32_SFLOAT,
                storage,
            );
            let push: Vec<u8> = [PREINT_SIZE, LUT_SIZE as u32, PREINT_MAX_STEPS]
                .iter()
                .flat_map(|u| u.to_le_bytes())
                .collect();
            let groups = [PREINT_SIZE.div_ceil(8), PREINT_SIZE.div_ceil(8), 1];
            (desc, "pre-integrated table", push, groups)
        }
        _ => {
            let dims = inputs.value.desc.extent;
            let desc = ImageDesc::volume(dims, Format::R16G16B16A16_SFLOAT, storage);
            let mut push: Vec<u8> = dims
                .iter()
                .chain(&[0])
                .flat_map(|d| (*d as i32).to_le_bytes())
                .collect();
            let map = [inputs.tf_map[0], inputs.tf_map[1], 0.0, 0.0];
            push.extend(map.iter().flat_map(|x| (*x as f32).to_le_bytes()));
            push.extend((LUT_SIZE as u32).to_le_bytes());
            (
                desc,
                "pre-classified volume",
                push,
                dims.map(|d| d.div_ceil(4)),
            )
        }
    };
    // Lavapipe accepts allocations past its heap: check ourselves.
    if desc.bytes() > inputs.heap_left {
        return Err(Error::DeviceLimit {
            what: label.into(),
            detail: format!(
                "needs {} bytes, {} are left in the device-local heap; try --classification post",
                desc.bytes(),
                inputs.heap_left
            ),
        });
    }
    let image = Image::new(device, desc, label)?;
    let read = ImageLayout::SHADER_READ_ONLY_OPTIMAL;
    let bindings = match which {
        Classification::Preint => vec![
            Binding::Sampled(inputs.lut, inputs.sampler, read),
            Binding::Storage(&image),
        ],
        _ => vec![
            Binding::Sampled(inputs.value, inputs.sampler, read),
            Binding::Sampled(inputs.lut, inputs.sampler, read),
            Binding::Storage(&image),
        ],
    };
    let set = DescriptorSet::new(device, pipeline, &bindings)?;
    rec.transition(&image, Transition::TO_STORAGE_WRITE);
    rec.dispatch(pipeline, &set, &push, groups);
    rec.memory_barrier(
        (
            PipelineStageFlags::COMPUTE_SHADER,
            AccessFlags::SHADER_WRITE,
        ),
        (PipelineStageFlags::COMPUTE_SHADER, AccessFlags::SHADER_READ),
    );
    Ok(Some(Pass { image, set }))
}
