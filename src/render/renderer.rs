//! The renderer: owns the volume's textures and pipelines, runs the passes
//! a scene needs (gradient only when it needs normals), reads the image back.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

use super::bricks::{self, BrickMap};
use super::camera::Camera;
use super::frame::Frame;
use super::gpu::Gpu;
use super::march::{self, MarchParams};
use super::scene::{Mode, Scene};
use super::scene_textures::{self, SceneTextures};
use super::stats::{FrameStats, MemoryUse, OneOffs, PassTimes};
use super::texels::{self, Normalization, TexelFormat};
use super::{gradient, upload};
use crate::error::{Error, Result};
use crate::vk::{
    AccessFlags, Binding, ComputePipeline, DescriptorSet, Device, Format, Image, ImageDesc,
    ImageLayout, ImageUsageFlags, PipelineDesc, PipelineStageFlags, QueryPool, Recorder, Sampler,
};
use crate::volume::Volume;

/// Largest image side voxray renders.
pub const MAX_IMAGE_SIDE: u32 = 16384;

pub struct Renderer {
    device: Arc<Device>,
    dims: [u32; 3],
    spacing: [f64; 3],
    norm: Normalization,
    format: TexelFormat,
    upload_ms: f64,
    /// Staging memory the volume upload took (0 when written in place).
    staging_bytes: u64,
    pipelines: HashMap<march::Specialization, ComputePipeline>,
    gradient_pipeline: Option<ComputePipeline>,
    gradient_ms: f64,
    brick_pipeline: Option<ComputePipeline>,
    bricks: Option<BrickMap>,
    /// Classification outputs and the shadow volume, cached per scene.
    scene_textures: SceneTextures,
    // Textures after the pipelines; the sampler last.
    gradient: Option<Image>,
    value: Image,
    sampler: Sampler,
}

impl Renderer {
    /// Uploads `volume`, normalised over its range, as `format` or (None) the
    /// most exact format that leaves room for a gradient texture in half the
    /// device-local heap.
    pub fn new(gpu: &Gpu, volume: &Volume, format: Option<TexelFormat>) -> Result<Renderer> {
        let device = Arc::clone(&gpu.device);
        let format = texels::choose_format(&device, volume, format)?;
        let norm = Normalization::of(volume);
        let desc = ImageDesc::volume(volume.dims, format.vk(), ImageUsageFlags::SAMPLED);
        let row_len = volume.dims[0] as usize;
        let upload = upload::volume_image(&device, desc, "value texture", |row, bytes| {
            let values = &volume.data[row * row_len..(row + 1) * row_len];
            match format {
                TexelFormat::R32F => {
                    for (dst, &v) in bytes.chunks_exact_mut(4).zip(values) {
                        dst.copy_from_slice(&norm.r32(v).to_le_bytes());
                    }
                }
                TexelFormat::R16 => {
                    for (dst, &v) in bytes.chunks_exact_mut(2).zip(values) {
                        dst.copy_from_slice(&norm.r16(v).to_le_bytes());
                    }
                }
            }
        })?;
        let queries = QueryPool::timestamps(&device, 2)?;
        let mut rec = Recorder::begin(&device)?;
        rec.reset_queries(&queries);
        rec.timestamp(&queries, 0);
        upload.record(&mut rec);
        rec.timestamp(&queries, 1);
        rec.submit()?;
        let upload_ms = queries.elapsed_ms()?.first().copied().unwrap_or(0.0);
        let staging_bytes = upload.staging_bytes();
        let value = upload.into_image();
        Ok(Renderer {
            sampler: Sampler::new(&device, true)?,
            device,
            dims: volume.dims,
            spacing: volume.spacing,
            norm,
            format,
            upload_ms,
            staging_bytes,
            pipelines: HashMap::new(),
            gradient_pipeline: None,
            gradient_ms: 0.0,
            brick_pipeline: None,
            bricks: None,
            scene_textures: SceneTextures::default(),
            gradient: None,
            value,
        })
    }

    pub fn format(&self) -> TexelFormat {
        self.format
    }

    pub fn normalization(&self) -> Normalization {
        self.norm
    }

    /// Whether the gradient texture exists (only after a scene needed normals).
    pub fn has_gradient_texture(&self) -> bool {
        self.gradient.is_some()
    }

    fn extent(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| self.dims[a] as f64 * self.spacing[a])
    }

    /// Builds the gradient texture once; later scenes reuse it.
    fn ensure_gradient(&mut self) -> Result<()> {
        if self.gradient.is_some() {
            return Ok(());
        }
        let device = &self.device;
        let desc = ImageDesc::volume(
            self.dims,
            Format::R16G16B16A16_SFLOAT,
            ImageUsageFlags::STORAGE | ImageUsageFlags::SAMPLED,
        );
        // Lavapipe accepts allocations past its heap: check the sum ourselves.
        let heap = device.limits.device_local_heap_bytes;
        let total = self.value.allocated_bytes + desc.bytes();
        if total > heap {
            return Err(Error::DeviceLimit {
                what: "gradient texture".into(),
                detail: format!(
                    "value + gradient textures need {total} bytes, the device-local heap holds {heap}; \
                     try --gradients on-the-fly, --shading off or --format r16"
                ),
            });
        }
        let image = Image::new(device, desc, "gradient texture")?;
        if self.gradient_pipeline.is_none() {
            self.gradient_pipeline = Some(ComputePipeline::new(
                device,
                &PipelineDesc {
                    spirv: gradient::SPIRV,
                    bindings: &gradient::BINDINGS,
                    push_constant_bytes: 32,
                    specialization: &[],
                },
            )?);
        }
        let Some(pipeline) = self.gradient_pipeline.as_ref() else {
            return Ok(());
        };
        self.gradient_ms = gradient::run(
            device,
            pipeline,
            &self.value,
            &self.sampler,
            &image,
            self.spacing,
        )?;
        self.gradient = Some(image);
        Ok(())
    }

    /// Builds (or rebuilds, for other edges) the brick map.
    fn build_bricks(&mut self, edges: [u32; 3]) -> Result<()> {
        if self.brick_pipeline.is_none() {
            self.brick_pipeline = Some(ComputePipeline::new(
                &self.device,
                &PipelineDesc {
                    spirv: bricks::SPIRV,
                    bindings: &bricks::BINDINGS,
                    push_constant_bytes: 48,
                    specialization: &[],
                },
            )?);
        }
        if let Some(pipeline) = &self.brick_pipeline {
            self.bricks = None;
            self.bricks = Some(BrickMap::build(
                &self.device,
                pipeline,
                &self.value,
                &self.sampler,
                edges,
            )?);
        }
        Ok(())
    }

    /// Compiles the march pipeline for `key` once; later scenes reuse it.
    fn ensure_pipeline(&mut self, key: march::Specialization) -> Result<()> {
        if !self.pipelines.contains_key(&key) {
            let p = ComputePipeline::new(
                &self.device,
                &PipelineDesc {
                    spirv: march::SPIRV,
                    bindings: &march::BINDINGS,
                    push_constant_bytes: 0,
                    specialization: &key,
                },
            )?;
            self.pipelines.insert(key, p);
        }
        Ok(())
    }

    /// Renders `scene` seen by `camera` into a `width` × `height` frame.
    pub fn render(
        &mut self,
        scene: &Scene,
        camera: &Camera,
        width: u32,
        height: u32,
    ) -> Result<(Frame, FrameStats)> {
        let wall = Instant::now();
        scene.validate()?;
        check_size(width, height)?;
        let built_gradient = scene.needs_gradient_texture() && self.gradient.is_none();
        if scene.needs_gradient_texture() {
            self.ensure_gradient()?;
        }
        let extent = self.extent();
        let params = MarchParams::new(
            scene,
            camera.frame(extent, width, height),
            (self.dims, self.spacing),
            &self.norm,
            (width, height),
        );
        let device = Arc::clone(&self.device);

        // The table: opacity corrected for the step in composite mode only.
        let correction = (scene.mode == Mode::Composite).then_some(scene.step);
        let table = scene.tf.bake(correction);
        let (lut, lut_staging) = upload::table_image(&device, &table)?;
        let targets = march::Targets::new(&device, &params)?;
        let tf2d_table = scene.tf2d.as_ref().map(|t| (t.bake(scene.step), t.columns));
        let edges = params.brick;
        let built_bricks = scene.skips() && self.bricks.as_ref().is_none_or(|b| b.edges != edges);
        if built_bricks {
            self.build_bricks(edges)?;
        }
        // Compile (or reuse) the pipeline before borrowing the textures for the set.
        let key = march::specialization(scene);
        self.ensure_pipeline(key)?;
        // The brick map and this scene's occupancy; without skipping the
        // shader never reads either binding, so both get a 16-byte stand-in.
        if let Some(b) = self.bricks.as_mut().filter(|_| scene.skips()) {
            b.prepare_occupancy(&device, scene, &params, &table, tf2d_table.as_ref())?;
        }
        // Scenes that do not skip never read either brick binding: the
        // counters buffer stands in for both, as the value texture does for
        // unused images.
        let bricks = self.bricks.as_ref().filter(|_| scene.skips());
        let occupancy = bricks
            .and_then(|b| b.occupancy_buffer())
            .unwrap_or(&targets.counters);
        let ranges = bricks.map_or(&targets.counters, |b| &b.ranges);

        let queries = QueryPool::timestamps(&device, 6)?;
        let mut rec = Recorder::begin(&device)?;
        rec.reset_queries(&queries);
        rec.timestamp(&queries, 0);
        upload::record_upload(&mut rec, &lut_staging, &lut);
        targets.record_clear(&mut rec);
        rec.memory_barrier(
            (PipelineStageFlags::TRANSFER, AccessFlags::TRANSFER_WRITE),
            (
                PipelineStageFlags::COMPUTE_SHADER,
                AccessFlags::SHADER_READ | AccessFlags::SHADER_WRITE,
            ),
        );
        rec.timestamp(&queries, 1);
        let inputs = scene_textures::Inputs {
            value: &self.value,
            lut: &lut,
            sampler: &self.sampler,
            table: &table,
            tf2d: tf2d_table.as_ref(),
            params: &params,
            spacing: self.spacing,
            used: self.value.allocated_bytes
                + self.gradient.as_ref().map_or(0, |g| g.allocated_bytes),
        };
        let classification_pass = self
            .scene_textures
            .record_classification(&device, scene, &inputs, &mut rec)?;
        rec.timestamp(&queries, 2);
        let shadow_pass = self
            .scene_textures
            .record_shadow(&device, scene, &inputs, &mut rec)?;
        let classified = self.scene_textures.classified();
        let shadow = self.scene_textures.shadow();

        let pipeline = self
            .pipelines
            .get(&key)
            .ok_or_else(|| Error::Scene("pipeline cache".into()))?;
        // The gradient pass leaves its texture in GENERAL; scenes without
        // normals bind the value texture, which their pipeline never reads.
        let (gradient_view, gradient_layout) =
            match (&self.gradient, scene.needs_gradient_texture()) {
                (Some(g), true) => (g, ImageLayout::GENERAL),
                _ => (&self.value, ImageLayout::SHADER_READ_ONLY_OPTIMAL),
            };
        // Likewise the classification pass' output, or the value texture.
        let (classified_view, classified_layout) = match classified {
            Some(pair) => pair,
            None => (&self.value, ImageLayout::SHADER_READ_ONLY_OPTIMAL),
        };
        let (shadow_view, shadow_layout) = match shadow {
            Some(image) => (image, ImageLayout::GENERAL),
            None => (&self.value, ImageLayout::SHADER_READ_ONLY_OPTIMAL),
        };
        let set = DescriptorSet::new(
            &device,
            pipeline,
            &[
                Binding::Sampled(
                    &self.value,
                    &self.sampler,
                    ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                ),
                Binding::Sampled(gradient_view, &self.sampler, gradient_layout),
                Binding::Sampled(&lut, &self.sampler, ImageLayout::SHADER_READ_ONLY_OPTIMAL),
                Binding::Storage(&targets.output),
                Binding::StorageBuffer(&targets.counters),
                Binding::Uniform(&targets.params),
                Binding::StorageBuffer(ranges),
                Binding::StorageBuffer(occupancy),
                Binding::Sampled(classified_view, &self.sampler, classified_layout),
                Binding::Sampled(shadow_view, &self.sampler, shadow_layout),
            ],
        )?;
        rec.timestamp(&queries, 3);
        let groups = [
            width.div_ceil(march::TILE[0]),
            height.div_ceil(march::TILE[1]),
            1,
        ];
        rec.dispatch(pipeline, &set, &[], groups);
        rec.timestamp(&queries, 4);
        targets.record_readback(&mut rec);
        rec.timestamp(&queries, 5);
        rec.submit()?;
        drop((classification_pass.sets, classification_pass.staging));
        drop((shadow_pass.sets, shadow_pass.staging));
        let times = queries.elapsed_ms()?;

        let pixels = targets.pixels();
        let [samples, bricks_visited, bricks_skipped] = targets.counts();

        let voxels: u64 = self.dims.iter().map(|&d| d as u64).product();
        let memory = MemoryUse {
            value_texture: self.value.allocated_bytes,
            upload_staging: self.staging_bytes,
            gradient_texture: if scene.needs_gradient_texture() {
                self.gradient.as_ref().map_or(0, |g| g.allocated_bytes)
            } else {
                0
            },
            transfer_function: lut.allocated_bytes,
            classification: classified.map_or(0, |(image, _)| image.allocated_bytes),
            shadow_volume: shadow.map_or(0, |image| image.allocated_bytes),
            output_image: targets.output.allocated_bytes,
            readback_buffer: targets.readback.size(),
        };
        let march_ms = times.get(3).copied().unwrap_or(0.0);
        let stats = FrameStats {
            device: device.name().to_string(),
            dims: self.dims,
            spacing: self.spacing,
            texel_format: self.format.name(),
            mode: scene.mode.name(),
            shading: scene.shaded(),
            classification: if scene.tf2d.is_some() {
                "2d-tf"
            } else {
                scene.classification.name()
            },
            step: scene.step,
            image: [width, height],
            gpu: PassTimes::from_intervals(
                &times,
                OneOffs {
                    upload_ms: self.upload_ms,
                    gradient_ms: built_gradient.then_some(self.gradient_ms),
                    brick_map_ms: self
                        .bricks
                        .as_ref()
                        .filter(|_| built_bricks)
                        .map(|b| b.build_ms),
                    classification: classification_pass.built,
                    shadow: shadow_pass.built,
                },
            ),
            wall_ms: wall.elapsed().as_secs_f64() * 1e3,
            samples,
            skip: scene.skips(),
            brick: edges,
            bricks: self
                .bricks
                .as_ref()
                .filter(|_| scene.skips())
                .map_or(0, |b| b.count() as u64),
            bricks_visited,
            bricks_skipped,
            samples_per_second: if march_ms > 0.0 {
                samples as f64 / (march_ms / 1e3)
            } else {
                0.0
            },
            bytes_per_voxel: memory.texture_bytes() as f64 / voxels as f64,
            memory,
        };
        Ok((
            Frame {
                width,
                height,
                pixels,
            },
            stats,
        ))
    }
}

fn check_size(width: u32, height: u32) -> Result<()> {
    if !(1..=MAX_IMAGE_SIDE).contains(&width) || !(1..=MAX_IMAGE_SIDE).contains(&height) {
        return Err(Error::Scene(format!(
            "image size {width}x{height}: each side must be 1..={MAX_IMAGE_SIDE}"
        )));
    }
    Ok(())
}
