//! The textures a scene may need beside the volume, each cached by what it
//! depends on: the classification output (pre-integrated table,
//! pre-classified volume, or 2D TF table) and the shadow volume. A frame
//! whose TF, window, step and light match the last one reuses them.

use std::sync::Arc;

use super::classification;
use super::march::MarchParams;
use super::scene::{Classification, Scene, Shadows};
use super::shadows;
use super::upload;
use crate::error::Result;
use crate::vk::{
    Buffer, DescriptorSet, Device, Format, Image, ImageDesc, ImageLayout, ImageUsageFlags,
    Recorder, Sampler,
};

/// What the passes read this frame.
pub struct Inputs<'a> {
    pub value: &'a Image,
    pub lut: &'a Image,
    pub sampler: &'a Sampler,
    /// The baked 1D table, and the 2D TF's baked table with its columns.
    pub table: &'a [[f64; 4]],
    pub tf2d: Option<&'a (Vec<[f64; 4]>, usize)>,
    pub params: &'a MarchParams,
    pub spacing: [f64; 3],
    /// Device-local bytes already taken (value and gradient textures).
    pub used: u64,
}

impl Inputs<'_> {
    fn tf_map(&self) -> [f64; 2] {
        [self.params.tf_map[0], self.params.tf_map[1]]
    }
}

/// Objects a recorded pass reads until the frame's submission finishes.
#[derive(Default)]
pub struct Transient {
    pub sets: Vec<DescriptorSet>,
    pub staging: Vec<Buffer>,
    /// Whether a pass ran (its GPU time counts) rather than a cached output.
    pub built: bool,
}

#[derive(Default)]
pub struct SceneTextures {
    classification_pipelines: classification::Pipelines,
    /// The classification output (or 2D TF table), its key and layout.
    classified: Option<(u64, Image, ImageLayout)>,
    shadow_pipeline: shadows::Pipeline,
    shadow: Option<(u64, Image)>,
}

impl SceneTextures {
    /// The classification output for binding 8, with its layout.
    pub fn classified(&self) -> Option<(&Image, ImageLayout)> {
        self.classified.as_ref().map(|(_, i, l)| (i, *l))
    }

    /// The shadow volume for binding 9 (in GENERAL).
    pub fn shadow(&self) -> Option<&Image> {
        self.shadow.as_ref().map(|(_, i)| i)
    }

    /// What the device-local heap has left beside the volume's textures and
    /// the outputs kept here (lavapipe would not refuse an allocation past it).
    fn heap_left(&self, device: &Device, inputs: &Inputs) -> u64 {
        let kept = self.classified().map_or(0, |(i, _)| i.allocated_bytes)
            + self.shadow().map_or(0, |i| i.allocated_bytes);
        device
            .limits
            .device_local_heap_bytes
            .saturating_sub(inputs.used + kept)
    }

    /// Records the classification pass or the 2D TF table's upload when the
    /// scene needs one that is not cached; drops what it no longer needs.
    pub fn record_classification(
        &mut self,
        device: &Arc<Device>,
        scene: &Scene,
        inputs: &Inputs,
        rec: &mut Recorder,
    ) -> Result<Transient> {
        let mut out = Transient::default();
        let key = match inputs.tf2d {
            Some((baked, _)) => classification::key(scene.classification, baked, inputs.tf_map()),
            None => classification::key(scene.classification, inputs.table, inputs.tf_map()),
        };
        if inputs.tf2d.is_none() && scene.classification == Classification::Post {
            self.classified = None;
            return Ok(out);
        }
        if self.classified.as_ref().is_some_and(|(k, _, _)| *k == key) {
            return Ok(out);
        }
        self.classified = None;
        if let (Some((baked, columns)), Some(t)) = (inputs.tf2d, &scene.tf2d) {
            let desc = ImageDesc::volume(
                [*columns as u32, t.rows as u32, 1],
                Format::R32G32B32A32_SFLOAT,
                ImageUsageFlags::SAMPLED,
            );
            let (image, staging) = upload::staged_image(device, desc, "2D TF table", |bytes| {
                for (dst, v) in bytes.chunks_exact_mut(4).zip(baked.iter().flatten()) {
                    dst.copy_from_slice(&(*v as f32).to_le_bytes());
                }
            })?;
            upload::record_upload(rec, &staging, &image);
            out.staging.push(staging);
            self.classified = Some((key, image, ImageLayout::SHADER_READ_ONLY_OPTIMAL));
            return Ok(out);
        }
        let heap_left = self.heap_left(device, inputs);
        let pass = classification::record(
            device,
            &mut self.classification_pipelines,
            scene.classification,
            &classification::Inputs {
                value: inputs.value,
                lut: inputs.lut,
                sampler: inputs.sampler,
                tf_map: inputs.tf_map(),
                heap_left,
            },
            rec,
        )?;
        if let Some(p) = pass {
            out.sets.push(p.set);
            out.built = true;
            self.classified = Some((key, p.image, ImageLayout::GENERAL));
        }
        Ok(out)
    }

    /// Records the shadow-volume sweep when the scene asks for one that is
    /// not cached; drops the volume when shadows are off or by ray.
    pub fn record_shadow(
        &mut self,
        device: &Arc<Device>,
        scene: &Scene,
        inputs: &Inputs,
        rec: &mut Recorder,
    ) -> Result<Transient> {
        let mut out = Transient::default();
        if scene.shadows != Shadows::Volume {
            self.shadow = None;
            return Ok(out);
        }
        let light = shadows::Light {
            toward: inputs.params.light,
            spacing: inputs.spacing,
            world_step: inputs.params.world_step,
        };
        let table_key = classification::key(Classification::Post, inputs.table, inputs.tf_map());
        let key = shadows::key(table_key, &light);
        if self.shadow.as_ref().is_some_and(|(k, _)| *k == key) {
            return Ok(out);
        }
        self.shadow = None;
        let heap_left = self.heap_left(device, inputs);
        let (image, set) = shadows::record(
            device,
            &mut self.shadow_pipeline,
            (inputs.value, inputs.lut, inputs.sampler),
            &light,
            inputs.tf_map(),
            heap_left,
            rec,
        )?;
        out.sets.push(set);
        out.built = true;
        self.shadow = Some((key, image));
        Ok(out)
    }
}
