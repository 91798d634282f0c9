//! The shadow volume (`--shadows volume`): the light's transmittance at every
//! voxel centre, swept slice by slice away from a directional light along
//! its dominant axis by `shadow.comp` (one dispatch per slice), then sampled
//! trilinearly by the march. View-independent except for the headlight;
//! rebuilt only when the light, the TF, the window or the step changes.
//! R32F: 4 bytes per voxel (storage images of 16-bit floats are optional).

use std::sync::Arc;

use glam::DVec3;

use super::transfer::LUT_SIZE;
use crate::error::{Error, Result};
use crate::vk::{
    AccessFlags, Binding, ComputePipeline, DescriptorSet, DescriptorType, Device, Format, Image,
    ImageDesc, ImageLayout, ImageUsageFlags, PipelineDesc, PipelineStageFlags, Recorder, Sampler,
    Transition,
};

const SPIRV: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/shadow.spv"));

const BINDINGS: [DescriptorType; 3] = [
    DescriptorType::COMBINED_IMAGE_SAMPLER,
    DescriptorType::COMBINED_IMAGE_SAMPLER,
    DescriptorType::STORAGE_IMAGE,
];

/// Where the light comes from, in what the pass needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Unit world vector toward the light.
    pub toward: DVec3,
    pub spacing: [f64; 3],
    /// The render step in world units, which the TF table's opacity is for.
    pub world_step: f64,
}

/// What the volume depends on beyond the table: the light and the step.
pub fn key(table_key: u64, light: &Light) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    table_key.hash(&mut h);
    for v in light
        .toward
        .to_array()
        .iter()
        .chain(&light.spacing)
        .chain(&[light.world_step])
    {
        v.to_bits().hash(&mut h);
    }
    h.finish()
}

/// The pass' pipeline, compiled the first time a scene asks for shadows.
#[derive(Default)]
pub struct Pipeline(Option<ComputePipeline>);

impl Pipeline {
    fn get(&mut self, device: &Arc<Device>) -> Result<&ComputePipeline> {
        if self.0.is_none() {
            self.0 = Some(ComputePipeline::new(
                device,
                &PipelineDesc {
                    spirv: SPIRV,
                    bindings: &BINDINGS,
                    push_constant_bytes: 64,
                    specialization: &[],
                },
            )?);
        }
        self.0
            .as_ref()
            .ok_or_else(|| Error::Scene("shadow pipeline".into()))
    }
}

/// Push constants of one slice's dispatch (see shadow.comp).
fn push(
    dims: [u32; 3],
    slice: u32,
    axes: [usize; 3],
    step: i32,
    light: &Light,
    tf_map: [f64; 2],
) -> Vec<u8> {
    let toward = DVec3::from_array([0, 1, 2].map(|i| light.toward[i] / light.spacing[i]));
    let a = axes[0];
    let exponent = light.spacing[a] / (light.toward[a].abs() * light.world_step);
    let ints = [
        dims[0] as i32,
        dims[1] as i32,
        dims[2] as i32,
        slice as i32,
        a as i32,
        axes[1] as i32,
        axes[2] as i32,
        step,
    ];
    let floats = [
        toward.x,
        toward.y,
        toward.z,
        exponent,
        tf_map[0],
        tf_map[1],
        LUT_SIZE as f64,
        0.0,
    ];
    let mut bytes: Vec<u8> = ints.iter().flat_map(|v| v.to_le_bytes()).collect();
    bytes.extend(floats.iter().flat_map(|v| (*v as f32).to_le_bytes()));
    bytes
}

/// Records the sweep into `rec`: the transmittance image (left in GENERAL)
/// and the descriptor set, which must live until the submission finishes.
pub fn record(
    device: &Arc<Device>,
    pipeline: &mut Pipeline,
    (value, lut, sampler): (&Image, &Image, &Sampler),
    light: &Light,
    tf_map: [f64; 2],
    heap_left: u64,
    rec: &mut Recorder,
) -> Result<(Image, DescriptorSet)> {
    let pipeline = pipeline.get(device)?;
    let dims = value.desc.extent;
    let desc = ImageDesc::volume(
        dims,
        Format::R32_SFLOAT,
        ImageUsageFlags::STORAGE | ImageUsageFlags::SAMPLED,
    );
    if desc.bytes() > heap_left {
        return Err(Error::DeviceLimit {
            what: "shadow volume".into(),
            detail: format!(
                "needs {} bytes, {heap_left} are left in the device-local heap; try --shadows ray",
                desc.bytes()
            ),
        });
    }
    let image = Image::new(device, desc, "shadow volume")?;
    let read = ImageLayout::SHADER_READ_ONLY_OPTIMAL;
    let set = DescriptorSet::new(
        device,
        pipeline,
        &[
            Binding::Sampled(value, sampler, read),
            Binding::Sampled(lut, sampler, read),
            Binding::Storage(&image),
        ],
    )?;
    // Sweep along the light's dominant axis, starting at the face it lights.
    let t = light.toward.abs();
    let a = if t.x >= t.y && t.x >= t.z {
        0
    } else if t.y >= t.z {
        1
    } else {
        2
    };
    let axes = [a, (a + 1) % 3, (a + 2) % 3];
    let step: i32 = if light.toward[a] > 0.0 { -1 } else { 1 };
    let n = dims[a];
    let groups = [dims[axes[1]].div_ceil(8), dims[axes[2]].div_ceil(8), 1];
    rec.transition(&image, Transition::TO_STORAGE_WRITE);
    for i in 0..n {
        let slice = if step > 0 { i } else { n - 1 - i };
        rec.dispatch(
            pipeline,
            &set,
            &push(dims, slice, axes, step, light, tf_map),
            groups,
        );
        rec.memory_barrier(
            (
                PipelineStageFlags::COMPUTE_SHADER,
                AccessFlags::SHADER_WRITE,
            ),
            (
                PipelineStageFlags::COMPUTE_SHADER,
                AccessFlags::SHADER_READ | AccessFlags::SHADER_WRITE,
            ),
        );
    }
    Ok((image, set))
}
