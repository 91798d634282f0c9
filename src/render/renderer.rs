//! The renderer: owns the volume's texture, the passes and the resources a
//! frame reuses. A frame is prepare (build what the scene needs that is not
//! cached, mutably) → record (one command buffer, borrowing everything it
//! uses) → submit (wait) → statistics.

use std::sync::Arc;
use std::time::Instant;

mod inputs;
mod pieces;

use super::bricked::{Piece, PiecePass};
use super::camera::Camera;
use super::frame::Frame;
use super::gpu::Gpu;
use super::passes::bricks::{BrickPass, PieceMap};
use super::passes::classify::{self, ClassifyPass};
use super::passes::gradient::{Cover, GradientPass};
use super::passes::march::{self, MarchParams, MarchPass, Targets};
use super::passes::shaders;
use super::passes::shadow::{self, ShadowPass};
use super::passes::upload::{self, TableImage, ValueTexture};
use super::passes::voxels::VoxelBuffer;
use super::passes::Tables;
use super::scene::Scene;
use super::stats::{FrameStats, Measured, MemoryUse, OneOffs};
use super::texels::{gradient_texels, Normalization, TexelFormat};
use super::transfer::LUT_SIZE;
use crate::error::{Error, Result};
use crate::vk::{
    AccessFlags, Buffer, BufferUsageFlags, DescriptorPool, Device, Format, Image, ImageDesc,
    ImageUsageFlags, PipelineStageFlags, QueryPool, Recorder, Sampler, TexelBuffer,
};
use crate::volume::Volume;

/// Largest image side voxray renders.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Timestamps per frame: around the TF upload, classification, shadow, march, readback.
const FRAME_TIMESTAMPS: u32 = 6;

/// What every frame uses and no frame changes the size of.
struct FrameResources {
    table: TableImage,
    params: Buffer,
    /// The targets of the last image size.
    targets: Option<Targets>,
    queries: QueryPool,
    descriptors: DescriptorPool,
}

/// What `prepare` left for `record`.
struct Plan {
    spec: shaders::march::Spec,
    classify: classify::Pending,
    shadow: Option<shadow::Light>,
    built_gradient: bool,
    built_bricks: bool,
    built_voxels: bool,
}

pub struct Renderer {
    device: Arc<Device>,
    value: ValueTexture,
    gradient: GradientPass,
    bricks: BrickPass,
    classify: ClassifyPass,
    shadow: ShadowPass,
    march: MarchPass,
    voxels: VoxelBuffer,
    frame: FrameResources,
    sampler: Sampler,
    /// A 1 × 1 layer bound where no scene reads a 2D table (`u_table`).
    table_stand_in: Image,
    /// One texel bound where no scene reads the texel buffer (`u_voxels`).
    texel_stand_in: TexelBuffer,
    /// The piece of a volume rendered in pieces that the textures hold
    /// (render::bricked); None: the whole volume.
    piece: Option<Piece>,
    /// For pieces: the whole volume's brick ranges, once gathered.
    whole_ranges: Option<Vec<[f32; 2]>>,
}

impl Renderer {
    /// Uploads `volume`, normalised over its range, as `format` or (None) the
    /// most exact format that leaves room for a gradient texture in half the
    /// device-local heap.
    pub fn new(gpu: &Gpu, volume: &Volume, format: Option<TexelFormat>) -> Result<Renderer> {
        let value = ValueTexture::upload(&gpu.device, volume, format, Normalization::of(volume))?;
        Renderer::holding(gpu, value, None)
    }

    fn holding(gpu: &Gpu, value: ValueTexture, piece: Option<Piece>) -> Result<Renderer> {
        let device = Arc::clone(&gpu.device);
        let frame = FrameResources {
            table: TableImage::new(&device, LUT_SIZE)?,
            params: Buffer::host(
                &device,
                std::mem::size_of::<shaders::march::Params>() as u64,
                BufferUsageFlags::UNIFORM_BUFFER,
                "parameters",
            )?,
            targets: None,
            queries: QueryPool::timestamps(&device, FRAME_TIMESTAMPS)?,
            descriptors: DescriptorPool::new(&device, 4, 16)?,
        };
        Ok(Renderer {
            sampler: Sampler::new(&device, true)?,
            table_stand_in: table_stand_in(&device)?,
            texel_stand_in: TexelBuffer::device_local(
                &device,
                (Format::R32_UINT, 4),
                1,
                BufferUsageFlags::empty(),
                "texel buffer stand-in",
            )?,
            device,
            value,
            gradient: GradientPass::default(),
            bricks: BrickPass::default(),
            classify: ClassifyPass::default(),
            shadow: ShadowPass::default(),
            march: MarchPass::default(),
            voxels: VoxelBuffer::default(),
            frame,
            piece,
            whole_ranges: None,
        })
    }

    pub fn format(&self) -> TexelFormat {
        self.value.format
    }

    pub fn normalization(&self) -> Normalization {
        self.value.norm
    }

    /// Whether the gradient texture exists (only after a scene needed normals).
    pub fn has_gradient_texture(&self) -> bool {
        self.gradient.texture().is_some()
    }

    /// The whole volume's voxels (a piece's textures hold part of them).
    fn dims(&self) -> [u32; 3] {
        self.piece.map_or(self.value.dims(), |p| p.whole)
    }

    fn extent(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| self.dims()[a] as f64 * self.value.spacing[a])
    }

    /// Renders `scene` seen by `camera` into a `width` × `height` frame.
    pub fn render(
        &mut self,
        scene: &Scene,
        camera: &Camera,
        width: u32,
        height: u32,
    ) -> Result<(Frame, FrameStats)> {
        self.render_carried(scene, camera, (width, height), None)
    }

    /// `render`; for a piece, `pass`: how to march it (render::bricked;
    /// None: from zeros, every pixel, the image itself).
    pub(crate) fn render_carried(
        &mut self,
        scene: &Scene,
        camera: &Camera,
        (width, height): (u32, u32),
        pass: Option<PiecePass>,
    ) -> Result<(Frame, FrameStats)> {
        let wall = Instant::now();
        scene.validate()?;
        check_size(width, height)?;
        let mut params = MarchParams::new(
            scene,
            camera.frame(self.extent(), width, height),
            (self.dims(), self.value.spacing),
            &self.value.norm,
            (width, height),
        );
        params.piece = self.piece.map(|piece| {
            pass.unwrap_or(PiecePass {
                piece,
                carried: false,
                pixels: [0, 0, width, height],
                states: false,
            })
        });
        let tables = Tables::bake(scene);
        let plan = self.prepare(scene, &params, &tables);
        let ran = plan.and_then(|plan| {
            let built = (plan.built_gradient, plan.built_bricks, plan.built_voxels);
            Ok((built, self.record(scene, &params, plan)?))
        });
        let (built, ran) = match ran {
            Ok(done) => done,
            Err(e) => {
                // Outputs prepared for this frame may be unwritten: keep none.
                self.classify.forget();
                self.shadow.forget();
                return Err(e);
            }
        };
        let targets = self.targets()?;
        let measured = Measured {
            times: self.frame.queries.elapsed_ms()?,
            once: self.one_offs(built, ran),
            counts: targets.counts(),
            bricks: self
                .bricks
                .map()
                .filter(|_| scene.skips())
                .map_or(0, |b| b.count() as u64),
            memory: self.memory_use(scene),
            pipelines: self.device.take_pipeline_builds(),
            gradient_coverage: self.gradient.coverage(),
            wall_ms: wall.elapsed().as_secs_f64() * 1e3,
        };
        let stats = FrameStats::collect(
            self.device.name(),
            (self.dims(), self.value.spacing, self.value.format),
            scene,
            params.brick,
            [width, height],
            measured,
        );
        let frame = Frame {
            width,
            height,
            pixels: targets.pixels(),
        };
        Ok((frame, stats))
    }

    /// The one-off passes' times: those that ran this frame (`built`:
    /// gradient, bricks, voxel words; `ran`: classification, shadow), not reused.
    fn one_offs(&self, built: (bool, bool, bool), ran: (bool, bool)) -> OneOffs {
        OneOffs {
            upload_ms: self.value.upload_ms,
            gradient_ms: built.0.then_some(self.gradient.ms),
            brick_map_ms: self.bricks.map().filter(|_| built.1).map(|b| b.build_ms),
            voxel_copy_ms: built.2.then_some(self.voxels.copy_ms),
            classification: ran.0,
            shadow: ran.1,
        }
    }

    /// Builds, or finds cached, everything `scene` needs before its frame is
    /// recorded: one-off passes (their own submissions), this frame's
    /// outputs, the march pipeline, and the frame's parameters and table.
    fn prepare(&mut self, scene: &Scene, params: &MarchParams, tables: &Tables) -> Result<Plan> {
        let device = Arc::clone(&self.device);
        let value = (&self.value.image, &self.sampler);
        let mut built_bricks = false;
        if scene.skips() {
            let whole = self.whole_ranges.as_deref();
            let piece = self.piece.map(|piece| PieceMap { piece, whole });
            built_bricks = self.bricks.ensure(&device, value, params.brick, piece)?;
            self.bricks
                .prepare_occupancy(&device, scene, params, tables)?;
        }
        let mut built_gradient = false;
        if let Some((format, _)) =
            gradient_texels(scene.gradients).filter(|_| scene.needs_gradients())
        {
            let cover = Cover::of(&self.bricks, scene);
            let used = self.value.image.allocated_bytes;
            let data = self.piece.map_or(self.value.dims(), |p| p.data());
            built_gradient = self.gradient.ensure(
                &device,
                value,
                (self.value.spacing, data, used),
                cover,
                format,
            )?;
        }
        let built_voxels = scene.integration.closed_form()
            && self.voxels.ensure(&device, (&self.value, &self.sampler))?;
        // (Read as the texture unless the buffer exists; only exact scenes use it.)
        let (texels, divisor) = self.voxels.read();
        let spec = march::specialization(scene, texels, self.piece.is_some());
        self.march.ensure(&device, spec)?;

        let heap = device.limits.device_local_heap_bytes;
        let used = self.value.image.allocated_bytes
            + self.gradient.texture().map_or(0, |g| g.allocated_bytes)
            + self.voxels.bytes();
        let tf_map = [params.tf_map[0], params.tf_map[1]];
        let classify_left = heap.saturating_sub(used + self.shadow.bytes());
        let classify = self.classify.prepare(
            &device,
            scene,
            tables,
            (self.value.dims(), tf_map),
            classify_left,
        )?;
        let shadow_left = heap.saturating_sub(used + self.classify.bytes());
        let shadow = self.shadow.prepare(
            &device,
            scene,
            (params, tables),
            (self.value.dims(), self.value.spacing),
            shadow_left,
        )?;

        let f = &mut self.frame;
        if f.targets
            .as_ref()
            .is_none_or(|t| t.size() != (params.width, params.height))
        {
            f.targets = None;
            let size = (params.width, params.height);
            f.targets = Some(Targets::new(&device, size, self.piece.is_some())?);
        }
        if f.table.len() != tables.table.len() {
            f.table = TableImage::new(&device, tables.table.len())?;
        }
        f.table.write(&tables.table)?;
        let mut gpu_params = params.to_gpu();
        gpu_params.texel_buffer[0] = divisor;
        f.params.write(bytemuck::bytes_of(&gpu_params));
        f.descriptors.reset()?;
        Ok(Plan {
            spec,
            classify,
            shadow,
            built_gradient,
            built_bricks,
            built_voxels,
        })
    }

    /// Records the frame into one command buffer and submits it; returns
    /// whether the classification and shadow passes ran (not reused).
    fn record(&self, scene: &Scene, params: &MarchParams, plan: Plan) -> Result<(bool, bool)> {
        let f = &self.frame;
        let targets = self.targets()?;
        let (value, sampler, lut) = (&self.value.image, &self.sampler, &f.table.image);
        let tf_map = [params.tf_map[0], params.tf_map[1]];
        let mut rec = Recorder::begin(&self.device)?;
        rec.reset_queries(&f.queries);
        rec.timestamp(&f.queries, 0)?;
        f.table.record(&mut rec)?;
        targets.record_clear(&mut rec, params.piece.is_some_and(|q| q.carried));
        rec.memory_barrier(
            (PipelineStageFlags::TRANSFER, AccessFlags::TRANSFER_WRITE),
            (
                PipelineStageFlags::COMPUTE_SHADER,
                AccessFlags::SHADER_READ | AccessFlags::SHADER_WRITE,
            ),
        );
        rec.timestamp(&f.queries, 1)?;
        let inputs = classify::Inputs {
            value,
            lut,
            sampler,
            tf_map,
        };
        let classified = self
            .classify
            .record(&mut rec, &f.descriptors, plan.classify, inputs)?;
        rec.timestamp(&f.queries, 2)?;
        let shadowed = self
            .shadow
            .record(&mut rec, &f.descriptors, plan.shadow, inputs)?;
        rec.timestamp(&f.queries, 3)?;
        let inputs = self.march_inputs(scene, targets, params);
        self.march
            .record(&mut rec, &f.descriptors, plan.spec, inputs)?;
        rec.timestamp(&f.queries, 4)?;
        targets.record_readback(&mut rec)?;
        rec.timestamp(&f.queries, 5)?;
        rec.submit()?;
        Ok((classified, shadowed))
    }

    fn targets(&self) -> Result<&Targets> {
        self.frame
            .targets
            .as_ref()
            .ok_or_else(|| Error::Internal("a frame recorded before its targets exist".into()))
    }

    fn memory_use(&self, scene: &Scene) -> MemoryUse {
        let targets = self.frame.targets.as_ref();
        MemoryUse {
            value_texture: self.value.image.allocated_bytes,
            upload_staging: self.value.staging_bytes,
            gradient_texture: self.scene_gradient(scene).map_or(0, |g| g.allocated_bytes),
            transfer_function: self.frame.table.image.allocated_bytes,
            classification: self.classify.bytes(),
            shadow_volume: self.shadow.bytes(),
            voxel_buffer: self.scene_voxels(scene).map_or(0, |t| t.buffer.size()),
            output_image: targets.map_or(0, |t| t.output.allocated_bytes),
            readback_buffer: targets.map_or(0, |t| t.readback.size()),
        }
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

/// The 2D-array stand-in for `u_table`, uploaded (a descriptor's image must
/// be in the layout it names even where no code path samples it).
fn table_stand_in(device: &Arc<Device>) -> Result<Image> {
    let desc = ImageDesc::layers(
        [1, 1, 1],
        Format::R32G32B32A32_SFLOAT,
        ImageUsageFlags::SAMPLED,
    );
    let (image, staging) =
        upload::staged_image(device, desc, "2D table stand-in", |bytes| bytes.fill(0))?;
    let mut rec = Recorder::begin(device)?;
    upload::record_copy(&mut rec, &staging, &image)?;
    rec.submit()?;
    Ok(image)
}
