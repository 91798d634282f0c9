//! The renderer: owns the volume's textures and pipelines, runs the passes
//! a scene needs (gradient only when it needs normals), reads the image back.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use super::camera::Camera;
use super::frame::Frame;
use super::gpu::Gpu;
use super::march::{self, MarchParams};
use super::scene::{Mode, Scene};
use super::texels::{Normalization, TexelFormat, GRADIENT_TEXEL_BYTES};
use super::transfer::LUT_SIZE;
use super::{gradient, upload};
use crate::error::{Error, Result};
use crate::vk::{
    AccessFlags, Binding, Buffer, BufferUsageFlags, ComputePipeline, DescriptorSet, Device, Format,
    FormatFeatureFlags, Image, ImageDesc, ImageLayout, ImageUsageFlags, PipelineDesc,
    PipelineStageFlags, QueryPool, Recorder, Sampler, Transition,
};
use crate::volume::Volume;

/// Largest image side voxray renders.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Device memory per resource, in bytes.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct MemoryUse {
    pub value_texture: u64,
    /// Transient: freed once the upload finished (0 when written in place).
    pub upload_staging: u64,
    pub gradient_texture: u64,
    pub transfer_function: u64,
    pub output_image: u64,
    pub readback_buffer: u64,
}

/// GPU times from timestamp queries, in milliseconds.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PassTimes {
    pub upload_ms: f64,
    pub gradient_ms: f64,
    pub tf_upload_ms: f64,
    pub march_ms: f64,
    pub readback_ms: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameStats {
    pub device: String,
    pub dims: [u32; 3],
    pub spacing: [f64; 3],
    pub texel_format: &'static str,
    pub mode: &'static str,
    pub shading: bool,
    pub step: f64,
    pub image: [u32; 2],
    pub gpu: PassTimes,
    pub wall_ms: f64,
    pub samples: u64,
    pub samples_per_second: f64,
    pub memory: MemoryUse,
    /// Bytes of device memory per voxel for this mode's textures.
    pub bytes_per_voxel: f64,
}

pub struct Renderer {
    device: Arc<Device>,
    dims: [u32; 3],
    spacing: [f64; 3],
    norm: Normalization,
    format: TexelFormat,
    upload_ms: f64,
    /// Staging memory the volume upload took (0 when written in place).
    staging_bytes: u64,
    pipelines: HashMap<[u32; 4], ComputePipeline>,
    gradient_pipeline: Option<ComputePipeline>,
    gradient_ms: f64,
    // Textures after the pipelines; the sampler last.
    gradient: Option<Image>,
    value: Image,
    sampler: Sampler,
}

fn timestamps_ms(queries: &QueryPool) -> Result<Vec<f64>> {
    let ns = queries.read_ns()?;
    Ok(ns
        .windows(2)
        .map(|w| (w[1] - w[0]).max(0.0) / 1e6)
        .collect())
}

impl Renderer {
    /// Uploads `volume`, normalised over its range, as `format` or (None) the
    /// most exact format that leaves room for a gradient texture in half the
    /// device-local heap.
    pub fn new(gpu: &Gpu, volume: &Volume, format: Option<TexelFormat>) -> Result<Renderer> {
        let device = Arc::clone(&gpu.device);
        let filterable = |f: Format| {
            device
                .format_features(f)
                .contains(FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR)
        };
        let budget = device.limits.device_local_heap_bytes / 2;
        let voxels = volume.voxels();
        let format = match format {
            Some(f) if filterable(f.vk()) => f,
            Some(f) => {
                return Err(Error::Unsupported(format!(
                    "{} cannot be filtered linearly on {}",
                    f.name(),
                    device.name()
                )))
            }
            None if filterable(Format::R32_SFLOAT)
                && voxels * (4 + GRADIENT_TEXEL_BYTES) <= budget =>
            {
                TexelFormat::R32F
            }
            None => TexelFormat::R16,
        };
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
        let upload_ms = timestamps_ms(&queries)?.first().copied().unwrap_or(0.0);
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

    fn min_spacing(&self) -> f64 {
        self.spacing.iter().copied().fold(f64::INFINITY, f64::min)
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
                     try --shading off or --format r16"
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
        let set = DescriptorSet::new(
            device,
            pipeline,
            &[
                Binding::Sampled(
                    &self.value,
                    &self.sampler,
                    ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                ),
                Binding::Storage(&image),
            ],
        )?;
        let queries = QueryPool::timestamps(device, 2)?;
        let mut rec = Recorder::begin(device)?;
        rec.reset_queries(&queries);
        rec.transition(
            &image,
            Transition {
                old: ImageLayout::UNDEFINED,
                new: ImageLayout::GENERAL,
                src_stage: PipelineStageFlags::TOP_OF_PIPE,
                src_access: AccessFlags::empty(),
                dst_stage: PipelineStageFlags::COMPUTE_SHADER,
                dst_access: AccessFlags::SHADER_WRITE,
            },
        );
        rec.timestamp(&queries, 0);
        let groups = self.dims.map(|d| d.div_ceil(gradient::GROUP));
        rec.dispatch(
            pipeline,
            &set,
            &gradient::push_constants(self.dims, self.spacing),
            groups,
        );
        rec.timestamp(&queries, 1);
        rec.memory_barrier(
            (
                PipelineStageFlags::COMPUTE_SHADER,
                AccessFlags::SHADER_WRITE,
            ),
            (PipelineStageFlags::COMPUTE_SHADER, AccessFlags::SHADER_READ),
        );
        rec.submit()?;
        self.gradient_ms = timestamps_ms(&queries)?.first().copied().unwrap_or(0.0);
        self.gradient = Some(image);
        Ok(())
    }

    fn pipeline(&mut self, scene: &Scene) -> Result<&ComputePipeline> {
        let key = march::specialization(scene);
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
        self.pipelines
            .get(&key)
            .ok_or_else(|| Error::Scene("pipeline cache".into()))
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
        check_scene(scene, width, height)?;
        let built_gradient = scene.needs_gradients() && self.gradient.is_none();
        if scene.needs_gradients() {
            self.ensure_gradient()?;
        }
        let extent = self.extent();
        let params = MarchParams::new(
            scene,
            camera.frame(extent, width, height),
            extent,
            self.min_spacing(),
            &self.norm,
            (width, height),
        );
        let device = Arc::clone(&self.device);

        // The table: opacity corrected for the step in composite mode only.
        let correction = (scene.mode == Mode::Composite).then_some(scene.step);
        let table = scene.tf.bake(correction);
        let lut_desc = ImageDesc::table(
            LUT_SIZE as u32,
            Format::R32G32B32A32_SFLOAT,
            ImageUsageFlags::SAMPLED,
        );
        let (lut, lut_staging) =
            upload::staged_image(&device, lut_desc, "transfer-function table", |bytes| {
                for (dst, v) in bytes.chunks_exact_mut(4).zip(table.iter().flatten()) {
                    dst.copy_from_slice(&(*v as f32).to_le_bytes());
                }
            })?;

        let out_desc = ImageDesc::plane(
            width,
            height,
            Format::R32G32B32A32_SFLOAT,
            ImageUsageFlags::STORAGE | ImageUsageFlags::TRANSFER_SRC,
        );
        let output = Image::new(&device, out_desc, "output image")?;
        let readback = Buffer::host(
            &device,
            out_desc.bytes(),
            BufferUsageFlags::TRANSFER_DST,
            "readback buffer",
        )?;
        let counters = Buffer::host(
            &device,
            height as u64 * 4,
            BufferUsageFlags::STORAGE_BUFFER | BufferUsageFlags::TRANSFER_DST,
            "sample counters",
        )?;
        let ubo_bytes = params.to_std140();
        let mut ubo = Buffer::host(
            &device,
            ubo_bytes.len() as u64,
            BufferUsageFlags::UNIFORM_BUFFER,
            "parameters",
        )?;
        ubo.write(&ubo_bytes);

        let gradient_layout = if self.gradient.is_some() && scene.needs_gradients() {
            ImageLayout::GENERAL
        } else {
            ImageLayout::SHADER_READ_ONLY_OPTIMAL
        };
        // Compile (or reuse) the pipeline before borrowing the textures for the set.
        let key = march::specialization(scene);
        self.pipeline(scene)?;
        let pipeline = self
            .pipelines
            .get(&key)
            .ok_or_else(|| Error::Scene("pipeline cache".into()))?;
        let gradient_view = match (&self.gradient, scene.needs_gradients()) {
            (Some(g), true) => g,
            _ => &self.value,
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
                Binding::Storage(&output),
                Binding::StorageBuffer(&counters),
                Binding::Uniform(&ubo),
            ],
        )?;

        let queries = QueryPool::timestamps(&device, 4)?;
        let mut rec = Recorder::begin(&device)?;
        rec.reset_queries(&queries);
        rec.timestamp(&queries, 0);
        upload::record_upload(&mut rec, &lut_staging, &lut);
        rec.fill_buffer(&counters, 0);
        rec.transition(
            &output,
            Transition {
                old: ImageLayout::UNDEFINED,
                new: ImageLayout::GENERAL,
                src_stage: PipelineStageFlags::TOP_OF_PIPE,
                src_access: AccessFlags::empty(),
                dst_stage: PipelineStageFlags::COMPUTE_SHADER,
                dst_access: AccessFlags::SHADER_WRITE,
            },
        );
        rec.memory_barrier(
            (PipelineStageFlags::TRANSFER, AccessFlags::TRANSFER_WRITE),
            (
                PipelineStageFlags::COMPUTE_SHADER,
                AccessFlags::SHADER_READ | AccessFlags::SHADER_WRITE,
            ),
        );
        rec.timestamp(&queries, 1);
        let groups = [
            width.div_ceil(march::TILE[0]),
            height.div_ceil(march::TILE[1]),
            1,
        ];
        rec.dispatch(pipeline, &set, &[], groups);
        rec.timestamp(&queries, 2);
        rec.transition(
            &output,
            Transition {
                old: ImageLayout::GENERAL,
                new: ImageLayout::TRANSFER_SRC_OPTIMAL,
                src_stage: PipelineStageFlags::COMPUTE_SHADER,
                src_access: AccessFlags::SHADER_WRITE,
                dst_stage: PipelineStageFlags::TRANSFER,
                dst_access: AccessFlags::TRANSFER_READ,
            },
        );
        rec.copy_image_to_buffer(&output, ImageLayout::TRANSFER_SRC_OPTIMAL, &readback);
        rec.memory_barrier(
            (PipelineStageFlags::TRANSFER, AccessFlags::TRANSFER_WRITE),
            (PipelineStageFlags::HOST, AccessFlags::HOST_READ),
        );
        rec.timestamp(&queries, 3);
        rec.submit()?;
        let times = timestamps_ms(&queries)?;

        let pixels: Vec<[f32; 4]> = readback
            .read()
            .chunks_exact(16)
            .map(|c| {
                let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
                [f(0), f(4), f(8), f(12)]
            })
            .collect();
        let samples: u64 = counters
            .read()
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as u64)
            .sum();

        let voxels: u64 = self.dims.iter().map(|&d| d as u64).product();
        let memory = MemoryUse {
            value_texture: self.value.allocated_bytes,
            upload_staging: self.staging_bytes,
            gradient_texture: if scene.needs_gradients() {
                self.gradient.as_ref().map_or(0, |g| g.allocated_bytes)
            } else {
                0
            },
            transfer_function: lut.allocated_bytes,
            output_image: output.allocated_bytes,
            readback_buffer: readback.size(),
        };
        let march_ms = times.get(1).copied().unwrap_or(0.0);
        let stats = FrameStats {
            device: device.name().to_string(),
            dims: self.dims,
            spacing: self.spacing,
            texel_format: self.format.name(),
            mode: scene.mode.name(),
            shading: scene.needs_gradients(),
            step: scene.step,
            image: [width, height],
            gpu: PassTimes {
                upload_ms: self.upload_ms,
                gradient_ms: if built_gradient {
                    self.gradient_ms
                } else {
                    0.0
                },
                tf_upload_ms: times.first().copied().unwrap_or(0.0),
                march_ms,
                readback_ms: times.get(2).copied().unwrap_or(0.0),
            },
            wall_ms: wall.elapsed().as_secs_f64() * 1e3,
            samples,
            samples_per_second: if march_ms > 0.0 {
                samples as f64 / (march_ms / 1e3)
            } else {
                0.0
            },
            bytes_per_voxel: (memory.value_texture + memory.gradient_texture) as f64
                / voxels as f64,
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

fn check_scene(scene: &Scene, width: u32, height: u32) -> Result<()> {
    if !(1..=MAX_IMAGE_SIDE).contains(&width) || !(1..=MAX_IMAGE_SIDE).contains(&height) {
        return Err(Error::Scene(format!(
            "image size {width}x{height}: each side must be 1..={MAX_IMAGE_SIDE}"
        )));
    }
    if !(scene.step.is_finite() && (1e-3..=64.0).contains(&scene.step)) {
        return Err(Error::Scene(format!(
            "step {} voxels: must be in [0.001, 64]",
            scene.step
        )));
    }
    if !scene.iso.is_finite() {
        return Err(Error::Scene("iso value must be finite".into()));
    }
    if !(scene.early_exit.is_finite() && scene.early_exit > 0.0) {
        return Err(Error::Scene("early-exit opacity must be in (0, 1]".into()));
    }
    let l = scene.lighting;
    if !(l.shininess > 0.0 && l.shininess.is_finite()) {
        return Err(Error::Scene("shininess must be positive".into()));
    }
    scene.tf.validate()
}
