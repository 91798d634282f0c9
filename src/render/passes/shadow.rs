//! The shadow volume (`--shadows volume`): the light's transmittance at every
//! voxel centre, swept slice by slice away from a directional light along
//! its dominant axis by `shadow.comp` (one dispatch per slice), then sampled
//! trilinearly by the march. View-independent except for the headlight;
//! rebuilt only when the light, the TF, the window or the step changes.
//! R32F: 4 bytes per voxel (storage images of 16-bit floats are optional).

use std::sync::Arc;

use glam::DVec3;

use super::classify::Inputs;
use super::march::MarchParams;
use super::shaders::{shadow, Shadow};
use super::Tables;
use crate::error::{Error, Result};
use crate::render::scene::{Classification, Scene, Shadows};
use crate::vk::{
    AccessFlags, ComputePipeline, DescriptorPool, Device, Format, Image, ImageDesc,
    ImageUsageFlags, PipelineStageFlags, Recorder, Sampled, Transition,
};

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

/// The pass' pipeline (built the first time a scene asks for shadows) and
/// the last volume with its key.
#[derive(Default)]
pub struct ShadowPass {
    pipeline: Option<ComputePipeline<Shadow>>,
    volume: Option<(u64, Image)>,
}

/// Push constants of one slice's dispatch (see shadow.comp).
fn push(
    dims: [u32; 3],
    slice: u32,
    axes: [usize; 3],
    step: i32,
    light: &Light,
    (tf_map, table_len): ([f64; 2], u32),
) -> shadow::Push {
    let toward = DVec3::from_array([0, 1, 2].map(|i| light.toward[i] / light.spacing[i]));
    let a = axes[0];
    let exponent = light.spacing[a] / (light.toward[a].abs() * light.world_step);
    shadow::Push {
        dims: super::ivec4(dims, slice as i32),
        axes: [a as i32, axes[1] as i32, axes[2] as i32, step],
        toward: super::vec4(toward.to_array(), exponent),
        tf_map: super::vec4([tf_map[0], tf_map[1], table_len as f64], 0.0),
    }
}

/// The axis the sweep runs along (the light's dominant one), the in-plane
/// axes after it, and the direction of the sweep (away from the light).
fn sweep_axes(toward: DVec3) -> ([usize; 3], i32) {
    let t = toward.abs();
    let a = if t.x >= t.y && t.x >= t.z {
        0
    } else if t.y >= t.z {
        1
    } else {
        2
    };
    let step = if toward[a] > 0.0 { -1 } else { 1 };
    ([a, (a + 1) % 3, (a + 2) % 3], step)
}

impl ShadowPass {
    /// The volume for binding `shadow` (in GENERAL).
    pub fn volume(&self) -> Option<&Image> {
        self.volume.as_ref().map(|(_, i)| i)
    }

    /// Drops the volume (a frame that failed may have left it unwritten).
    pub fn forget(&mut self) {
        self.volume = None;
    }

    /// Bytes the kept volume holds on the device.
    pub fn bytes(&self) -> u64 {
        self.volume().map_or(0, |i| i.allocated_bytes)
    }

    /// Makes this frame's volume unless the cached one serves; returns the
    /// light to sweep, if a sweep is pending. Drops the volume when shadows
    /// are off or by ray.
    pub fn prepare(
        &mut self,
        device: &Arc<Device>,
        scene: &Scene,
        (params, tables): (&MarchParams, &Tables),
        (dims, spacing): ([u32; 3], [f64; 3]),
        heap_left: u64,
    ) -> Result<Option<Light>> {
        if scene.shadows != Shadows::Volume {
            self.volume = None;
            return Ok(None);
        }
        let light = Light {
            toward: params.light,
            spacing,
            world_step: params.world_step,
        };
        let tf_map = [params.tf_map[0], params.tf_map[1]];
        let table_key = super::classify::key(Classification::Post, &tables.table, tf_map);
        let key = key(table_key, &light);
        if self.volume.as_ref().is_some_and(|(k, _)| *k == key) {
            return Ok(None);
        }
        self.volume = None;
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
        super::built(&mut self.pipeline, || ComputePipeline::new(device, &()))?;
        self.volume = Some((key, Image::new(device, desc, "shadow volume")?));
        Ok(Some(light))
    }

    /// Records the sweep `prepare` left pending; returns whether it ran.
    pub fn record<'a>(
        &'a self,
        rec: &mut Recorder<'a>,
        pool: &'a DescriptorPool,
        light: Option<Light>,
        inputs: Inputs<'a>,
    ) -> Result<bool> {
        let Inputs {
            value,
            lut,
            sampler,
            tf_map,
        } = inputs;
        let (Some(light), Some(image), Some(pipeline)) = (light, self.volume(), &self.pipeline)
        else {
            return Ok(false);
        };
        let set = rec.bind(
            pool,
            pipeline,
            shadow::Bindings {
                value: Sampled::read_only(value, sampler),
                tf: Sampled::read_only(lut, sampler),
                shadow: image,
            },
        )?;
        let dims = value.desc.extent;
        let (axes, step) = sweep_axes(light.toward);
        let n = dims[axes[0]];
        rec.transition(image, Transition::TO_STORAGE_WRITE);
        for i in 0..n {
            let slice = if step > 0 { i } else { n - 1 - i };
            let threads = [dims[axes[1]], dims[axes[2]], 1];
            let push = push(
                dims,
                slice,
                axes,
                step,
                &light,
                (tf_map, lut.desc.extent[0]),
            );
            rec.dispatch(pipeline, set, &push, threads)?;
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
        Ok(true)
    }
}
