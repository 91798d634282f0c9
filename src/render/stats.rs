//! What `--stats` reports about a frame.

use serde::Serialize;

use super::scene::Scene;
use super::texels::TexelFormat;
use crate::vk::PipelineBuild;

/// Device memory per resource, in bytes.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct MemoryUse {
    pub value_texture: u64,
    /// Transient: freed once the upload finished (0 when written in place).
    pub upload_staging: u64,
    pub gradient_texture: u64,
    pub transfer_function: u64,
    /// The pre-integrated table or the pre-classified volume (0 for post).
    pub classification: u64,
    /// The light's transmittance per voxel (0 without `--shadows volume`).
    pub shadow_volume: u64,
    /// The texels as a texel buffer, for `--integration exact` or `voxels` (0 otherwise).
    pub voxel_buffer: u64,
    pub output_image: u64,
    pub readback_buffer: u64,
}

/// GPU times from timestamp queries, in milliseconds.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PassTimes {
    pub upload_ms: f64,
    pub gradient_ms: f64,
    pub brick_map_ms: f64,
    /// The value texels copied into the voxel buffer (exact integration, once).
    pub voxel_copy_ms: f64,
    pub tf_upload_ms: f64,
    /// The pre-integration or pre-classification pass (0 for post).
    pub classification_ms: f64,
    /// The shadow-volume sweep (0 when reused or without `--shadows volume`).
    pub shadow_ms: f64,
    pub march_ms: f64,
    pub readback_ms: f64,
}

impl MemoryUse {
    /// Bytes of the textures that scale with the volume.
    pub fn texture_bytes(&self) -> u64 {
        self.value_texture
            + self.gradient_texture
            + self.classification
            + self.shadow_volume
            + self.voxel_buffer
    }
}

/// The passes a frame may run once and reuse: their times when they ran
/// this frame (None, or false, when an earlier frame's output was reused).
pub(crate) struct OneOffs {
    pub upload_ms: f64,
    pub gradient_ms: Option<f64>,
    pub brick_map_ms: Option<f64>,
    pub voxel_copy_ms: Option<f64>,
    pub classification: bool,
    pub shadow: bool,
}

impl PassTimes {
    /// From the frame's timestamp intervals, in recording order: TF upload,
    /// classification, shadow volume, march, readback.
    pub(crate) fn from_intervals(times: &[f64], once: OneOffs) -> PassTimes {
        let at = |i: usize| times.get(i).copied().unwrap_or(0.0);
        PassTimes {
            upload_ms: once.upload_ms,
            gradient_ms: once.gradient_ms.unwrap_or(0.0),
            brick_map_ms: once.brick_map_ms.unwrap_or(0.0),
            voxel_copy_ms: once.voxel_copy_ms.unwrap_or(0.0),
            tf_upload_ms: at(0),
            classification_ms: if once.classification { at(1) } else { 0.0 },
            shadow_ms: if once.shadow { at(2) } else { 0.0 },
            march_ms: at(3),
            readback_ms: at(4),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameStats {
    pub device: String,
    pub dims: [u32; 3],
    pub spacing: [f64; 3],
    pub texel_format: &'static str,
    pub mode: &'static str,
    pub shading: bool,
    pub classification: &'static str,
    pub step: f64,
    pub image: [u32; 2],
    pub gpu: PassTimes,
    /// Host milliseconds of the whole frame: building what it needs
    /// (pipelines included), recording, waiting for the device, reading back.
    pub wall_ms: f64,
    /// Pipelines built on this frame's device since its last frame: the
    /// first frame builds what it uses, later ones reuse them.
    pub pipelines: Vec<PipelineBuild>,
    pub samples: u64,
    pub skip: bool,
    /// Brick edges in voxels per axis.
    pub brick: [u32; 3],
    /// Bricks in the map (0 without skipping).
    pub bricks: u64,
    /// Steps of the rays' brick walks (a useful brick, or a cube of empty
    /// ones jumped at once), and how many of those were jumps; for MIP and
    /// MinIP, which walk in passes, the bricks each ray left out.
    pub bricks_visited: u64,
    pub bricks_skipped: u64,
    /// The fraction of the volume's gradient blocks (4³ voxels) the
    /// gradient texture holds after this frame: with skipping, only the
    /// blocks the useful bricks of the scenes so far touch.
    pub gradient_coverage: f64,
    pub samples_per_second: f64,
    pub memory: MemoryUse,
    /// Bytes of device memory per voxel for this mode's textures.
    pub bytes_per_voxel: f64,
}

/// What a frame measured, for [`FrameStats::collect`].
pub(crate) struct Measured {
    /// The frame's timestamp intervals (see [`PassTimes::from_intervals`]).
    pub times: Vec<f64>,
    pub once: OneOffs,
    /// Samples, brick-walk steps and jumps, from the row counters.
    pub counts: [u64; 3],
    /// Bricks in the map (0 without skipping).
    pub bricks: u64,
    pub memory: MemoryUse,
    pub wall_ms: f64,
    pub pipelines: Vec<PipelineBuild>,
    pub gradient_coverage: f64,
}

impl FrameStats {
    /// The statistics of one frame of `scene` on a volume of `dims` voxels.
    pub(crate) fn collect(
        device: &str,
        (dims, spacing, format): ([u32; 3], [f64; 3], TexelFormat),
        scene: &Scene,
        brick: [u32; 3],
        image: [u32; 2],
        m: Measured,
    ) -> FrameStats {
        let [samples, bricks_visited, bricks_skipped] = m.counts;
        let gpu = PassTimes::from_intervals(&m.times, m.once);
        let voxels: u64 = dims.iter().map(|&d| d as u64).product();
        FrameStats {
            device: device.to_string(),
            dims,
            spacing,
            texel_format: format.name(),
            mode: scene.mode.name(),
            shading: scene.shaded(),
            classification: if scene.tf2d.is_some() {
                "2d-tf"
            } else {
                scene.classification.name()
            },
            step: scene.step,
            image,
            samples_per_second: if gpu.march_ms > 0.0 {
                samples as f64 / (gpu.march_ms / 1e3)
            } else {
                0.0
            },
            gpu,
            wall_ms: m.wall_ms,
            pipelines: m.pipelines,
            samples,
            skip: scene.skips(),
            brick,
            bricks: m.bricks,
            bricks_visited,
            bricks_skipped,
            gradient_coverage: m.gradient_coverage,
            bytes_per_voxel: m.memory.texture_bytes() as f64 / voxels as f64,
            memory: m.memory,
        }
    }
}

impl FrameStats {
    /// Adds the next piece of a frame rendered in pieces (render::bricked):
    /// times, samples and walks add up; memory is the most any piece held.
    pub(crate) fn add_piece(&mut self, piece: &FrameStats) {
        let (g, p) = (&mut self.gpu, &piece.gpu);
        for (total, part) in [
            (&mut g.upload_ms, p.upload_ms),
            (&mut g.gradient_ms, p.gradient_ms),
            (&mut g.brick_map_ms, p.brick_map_ms),
            (&mut g.voxel_copy_ms, p.voxel_copy_ms),
            (&mut g.tf_upload_ms, p.tf_upload_ms),
            (&mut g.classification_ms, p.classification_ms),
            (&mut g.shadow_ms, p.shadow_ms),
            (&mut g.march_ms, p.march_ms),
            (&mut g.readback_ms, p.readback_ms),
            (&mut self.wall_ms, piece.wall_ms),
        ] {
            *total += part;
        }
        self.pipelines.extend(piece.pipelines.iter().cloned());
        self.samples += piece.samples;
        self.bricks_visited += piece.bricks_visited;
        self.bricks_skipped += piece.bricks_skipped;
        self.samples_per_second = if self.gpu.march_ms > 0.0 {
            self.samples as f64 / (self.gpu.march_ms / 1e3)
        } else {
            0.0
        };
        let (m, q) = (&mut self.memory, &piece.memory);
        for (most, part) in [
            (&mut m.value_texture, q.value_texture),
            (&mut m.upload_staging, q.upload_staging),
            (&mut m.gradient_texture, q.gradient_texture),
            (&mut m.transfer_function, q.transfer_function),
            (&mut m.classification, q.classification),
            (&mut m.shadow_volume, q.shadow_volume),
            (&mut m.voxel_buffer, q.voxel_buffer),
            (&mut m.output_image, q.output_image),
            (&mut m.readback_buffer, q.readback_buffer),
        ] {
            *most = (*most).max(part);
        }
        let voxels: u64 = self.dims.iter().map(|&d| d as u64).product();
        self.bytes_per_voxel = self.memory.texture_bytes() as f64 / voxels as f64;
    }
}
