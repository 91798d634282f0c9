//! The march pass: its bindings, specialization and per-frame parameters.

use std::sync::Arc;

use glam::DVec3;

use super::camera::RayFrame;
use super::classification::PREINT_SIZE;
use super::scene::{Compositing, Gradients, Mode, Sampling, Scene};
use super::texels::Normalization;
use super::transfer::LUT_SIZE;
use crate::error::Result;
use crate::vk::{
    AccessFlags, Buffer, BufferUsageFlags, DescriptorType, Device, Format, Image, ImageDesc,
    ImageLayout, ImageUsageFlags, PipelineStageFlags, Recorder, Transition,
};

pub const SPIRV: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/march.spv"));

/// Tile (workgroup) size: 8×8 pixels, one ray each.
pub const TILE: [u32; 2] = [8, 8];

pub const BINDINGS: [DescriptorType; 10] = [
    DescriptorType::COMBINED_IMAGE_SAMPLER, // value
    DescriptorType::COMBINED_IMAGE_SAMPLER, // gradient + value (or value again)
    DescriptorType::COMBINED_IMAGE_SAMPLER, // transfer-function table
    DescriptorType::STORAGE_IMAGE,          // output RGBA32F
    DescriptorType::STORAGE_BUFFER,         // samples per image row
    DescriptorType::UNIFORM_BUFFER,         // Params
    DescriptorType::STORAGE_BUFFER,         // brick ranges
    DescriptorType::STORAGE_BUFFER,         // brick occupancy
    DescriptorType::COMBINED_IMAGE_SAMPLER, // pre-integrated table or pre-classified volume
    DescriptorType::COMBINED_IMAGE_SAMPLER, // shadow volume
];

/// Counters per image row: samples, bricks visited, bricks skipped.
pub const ROW_COUNTERS: u64 = 3;

/// The march shader's specialization constants, also its pipeline's cache key.
pub type Specialization = [u32; 10];

/// march.comp's CLASSIFY for a 2D transfer function (after post, pre, preint).
const CLASSIFY_TF2D: u32 = 3;

/// Specialization constants: tile size, ray function, shading, skipping,
/// back-to-front compositing, gradient opacity, classification, shadows,
/// gradients on the fly.
pub fn specialization(scene: &Scene) -> Specialization {
    [
        TILE[0],
        TILE[1],
        scene.mode.shader_id(),
        scene.shaded() as u32,
        scene.skips() as u32,
        (scene.compositing == Compositing::Over) as u32,
        (scene.mode == Mode::Composite && scene.gradient_opacity.is_some()) as u32,
        if scene.tf2d.is_some() {
            CLASSIFY_TF2D
        } else {
            scene.classification as u32
        },
        scene.shadows as u32,
        (scene.gradients == Gradients::OnTheFly) as u32,
    ]
}

/// The affine maps from the shader's quantity q to table coordinates:
/// (exact u = q·x + y, sampler u = q·z + w). q is the normalised value, or
/// the world distance in `distance` mode.
pub fn tf_map(scene: &Scene, norm: &Normalization) -> [f64; 4] {
    let (d0, d1) = scene
        .tf2d
        .as_ref()
        .map_or_else(|| scene.tf.domain(), |t| t.value_range);
    let width = d1 - d0;
    let (x, y) = if scene.mode == Mode::Distance {
        (1.0 / width, -d0 / width)
    } else {
        (norm.span() / width, (norm.lo - d0) / width)
    };
    let n = LUT_SIZE as f64;
    let scale = (n - 1.0) / n;
    [x, y, x * scale, y * scale + 0.5 / n]
}

/// Where a ray's samples lie: t_k = start + (k + phase)·dt for k < n, given
/// its span [entry, exit]. Along the ray from the entry, or on planes
/// (`slices`): the ray then steps h/|cos θ| and starts at the first plane
/// inside. Mirrors `sample_lattice` in march.comp.
pub fn sample_lattice(
    p: &MarchParams,
    origin: DVec3,
    dir: DVec3,
    (entry, exit): (f64, f64),
    phase: f64,
) -> (f64, f64, f64, u32) {
    let Some((axis, anchor, h)) = p.slices else {
        let n = super::camera::sample_count(exit - entry, p.world_step, phase);
        return (entry, p.world_step, phase, n);
    };
    let c = dir.dot(axis);
    if c.abs() < 1e-6 {
        return (entry, p.world_step, 0.5, 0); // parallel to the planes: no sample
    }
    let dt = h / c.abs();
    let q_entry = (origin + entry * dir - anchor).dot(axis);
    let s = q_entry / h - 0.5;
    let k0 = if c > 0.0 { s.ceil() } else { s.floor() };
    let first = entry + ((k0 + 0.5) * h - q_entry) / c;
    let start = first - 0.5 * dt;
    (
        start,
        dt,
        0.5,
        super::camera::sample_count(exit - start, dt, 0.5),
    )
}

/// Everything the march shader's `Params` block holds, in f64 for the CPU reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarchParams {
    pub frame: RayFrame,
    pub extent: DVec3,
    pub world_step: f64,
    pub light: DVec3,
    pub material: [f64; 4],
    pub tf_map: [f64; 4],
    /// σ normalised, early-exit opacity (≥ 1 never stops: 2 is sent).
    pub surface: [f64; 2],
    pub width: u32,
    pub height: u32,
    pub refine_iterations: u32,
    /// Voxels per world unit along each axis.
    pub to_voxel: [f64; 3],
    /// Brick edges in voxels per axis.
    pub brick: [u32; 3],
    /// Bricks per axis.
    pub grid: [u32; 3],
    pub jitter: Option<u32>,
    /// The gradient-opacity ramp on |∇s| of stored (normalised) values: x, y.
    pub gradient_opacity: [f64; 2],
    /// The 2D TF's table map: value-axis texel scale and offset, gradient
    /// axis per |∇s| (stored units per world), rows.
    pub tf2d: [f64; 4],
    /// Sampling planes (unit normal, a point of plane −½, spacing), or None
    /// for samples every step along each ray.
    pub slices: Option<(DVec3, DVec3, f64)>,
}

impl MarchParams {
    pub fn new(
        scene: &Scene,
        frame: RayFrame,
        (dims, spacing): ([u32; 3], [f64; 3]),
        norm: &Normalization,
        size: (u32, u32),
    ) -> MarchParams {
        let l = scene.lighting;
        let extent = [0, 1, 2].map(|a| dims[a] as f64 * spacing[a]);
        let min_spacing = spacing.iter().copied().fold(f64::INFINITY, f64::min);
        let brick = scene.brick.edges(spacing);
        MarchParams {
            frame,
            extent: DVec3::from_array(extent),
            world_step: scene.step * min_spacing,
            light: l
                .toward_light
                .map_or(-frame.forward(), |d| DVec3::from_array(d).normalize()),
            material: [l.ambient, l.diffuse, l.specular, l.shininess].map(|v| v as f64),
            tf_map: tf_map(scene, norm),
            surface: [
                norm.to_unit(scene.iso),
                if scene.early_exit >= 1.0 {
                    2.0
                } else {
                    scene.early_exit
                },
            ],
            width: size.0,
            height: size.1,
            refine_iterations: scene.refine_iterations(),
            to_voxel: spacing.map(|s| 1.0 / s),
            brick,
            grid: super::bricks::brick_grid(dims, brick),
            jitter: scene.jitter,
            // |∇v| = |∇s|·span: the ramp on stored values is |∇s|·span/(HI−LO) − LO/(HI−LO).
            gradient_opacity: scene.gradient_opacity.map_or([0.0, 1.0], |[lo, hi]| {
                [norm.span() / (hi - lo), -lo / (hi - lo)]
            }),
            tf2d: scene.tf2d.as_ref().map_or([1.0, 0.0, 0.0, 1.0], |t| {
                let c = t.columns as f64;
                [
                    (c - 1.0) / c,
                    0.5 / c,
                    norm.span() / t.gradient_max,
                    t.rows as f64,
                ]
            }),
            slices: match scene.sampling {
                Sampling::Ray => None,
                Sampling::ViewSlices => {
                    Some((frame.forward(), frame.eye, scene.step * min_spacing))
                }
                Sampling::ObjectSlices => {
                    let f = frame.forward().abs();
                    let axis = if f.x >= f.y && f.x >= f.z {
                        DVec3::X
                    } else if f.y >= f.z {
                        DVec3::Y
                    } else {
                        DVec3::Z
                    };
                    Some((axis, DVec3::ZERO, scene.step * min_spacing))
                }
            },
        }
    }

    /// The std140 bytes of `Params` in shaders/include/params.glsl.
    pub fn to_std140(&self) -> Vec<u8> {
        let f = &self.frame;
        let v4 = |v: DVec3, w: f64| [v.x, v.y, v.z, w];
        let floats: [[f64; 4]; 11] = [
            v4(f.eye, 0.0),
            v4(f.origin_dx, 0.0),
            v4(f.origin_dy, 0.0),
            v4(f.dir, 0.0),
            v4(f.dir_dx, 0.0),
            v4(f.dir_dy, 0.0),
            v4(self.extent, self.world_step),
            v4(self.light, 0.0),
            self.material,
            self.tf_map,
            [self.surface[0], self.surface[1], 0.0, 0.0],
        ];
        let mut bytes: Vec<u8> = floats
            .iter()
            .flatten()
            .flat_map(|&x| (x as f32).to_le_bytes())
            .collect();
        let uints = [
            self.width,
            self.height,
            self.refine_iterations,
            LUT_SIZE as u32,
        ];
        bytes.extend(uints.iter().flat_map(|u| u.to_le_bytes()));
        let v = self.to_voxel;
        bytes.extend(
            [v[0], v[1], v[2], 0.0]
                .iter()
                .flat_map(|x| (*x as f32).to_le_bytes()),
        );
        bytes.extend(
            [self.grid[0], self.grid[1], self.grid[2], 0]
                .iter()
                .flat_map(|u| u.to_le_bytes()),
        );
        bytes.extend(
            [self.brick[0], self.brick[1], self.brick[2], 0]
                .iter()
                .flat_map(|&e| (e as f32).to_le_bytes()),
        );
        let jitter = [self.jitter.unwrap_or(0), self.jitter.is_some() as u32, 0, 0];
        bytes.extend(jitter.iter().flat_map(|u| u.to_le_bytes()));
        let g = [self.gradient_opacity[0], self.gradient_opacity[1], 0.0, 0.0];
        bytes.extend(g.iter().flat_map(|x| (*x as f32).to_le_bytes()));
        let n = PREINT_SIZE as f64;
        let preint = [(n - 1.0) / n, 0.5 / n, 0.0, 0.0];
        bytes.extend(preint.iter().flat_map(|x| (*x as f32).to_le_bytes()));
        let (axis, anchor, h) = self.slices.unwrap_or((DVec3::Z, DVec3::ZERO, 1.0));
        let on = self.slices.is_some() as u32 as f64;
        for v in [v4(axis, on), v4(anchor, h), self.tf2d] {
            bytes.extend(v.iter().flat_map(|x| (*x as f32).to_le_bytes()));
        }
        bytes
    }
}

/// What one frame writes: the RGBA32F image, its readback buffer, the
/// per-row sample counters and the parameter block.
pub struct Targets {
    pub output: Image,
    pub readback: Buffer,
    pub counters: Buffer,
    pub params: Buffer,
}

impl Targets {
    pub fn new(device: &Arc<Device>, params: &MarchParams) -> Result<Targets> {
        let desc = ImageDesc::plane(
            params.width,
            params.height,
            Format::R32G32B32A32_SFLOAT,
            ImageUsageFlags::STORAGE | ImageUsageFlags::TRANSFER_SRC,
        );
        let bytes = params.to_std140();
        let mut block = Buffer::host(
            device,
            bytes.len() as u64,
            BufferUsageFlags::UNIFORM_BUFFER,
            "parameters",
        )?;
        block.write(&bytes);
        Ok(Targets {
            output: Image::new(device, desc, "output image")?,
            readback: Buffer::host(
                device,
                desc.bytes(),
                BufferUsageFlags::TRANSFER_DST,
                "readback buffer",
            )?,
            counters: Buffer::host(
                device,
                params.height as u64 * 4 * ROW_COUNTERS,
                BufferUsageFlags::STORAGE_BUFFER | BufferUsageFlags::TRANSFER_DST,
                "sample counters",
            )?,
            params: block,
        })
    }

    /// Zeroes the counters and readies the output for the shader's writes.
    pub fn record_clear(&self, rec: &mut Recorder) {
        rec.fill_buffer(&self.counters, 0);
        rec.transition(&self.output, Transition::TO_STORAGE_WRITE);
    }

    /// Copies the finished image to the readback buffer, visible to the host.
    pub fn record_readback(&self, rec: &mut Recorder) {
        rec.transition(
            &self.output,
            Transition {
                old: ImageLayout::GENERAL,
                new: ImageLayout::TRANSFER_SRC_OPTIMAL,
                src_stage: PipelineStageFlags::COMPUTE_SHADER,
                src_access: AccessFlags::SHADER_WRITE,
                dst_stage: PipelineStageFlags::TRANSFER,
                dst_access: AccessFlags::TRANSFER_READ,
            },
        );
        rec.copy_image_to_buffer(
            &self.output,
            ImageLayout::TRANSFER_SRC_OPTIMAL,
            &self.readback,
        );
        rec.memory_barrier(
            (PipelineStageFlags::TRANSFER, AccessFlags::TRANSFER_WRITE),
            (PipelineStageFlags::HOST, AccessFlags::HOST_READ),
        );
    }

    /// The image, row 0 at the top, after the frame's submission finished.
    pub fn pixels(&self) -> Vec<[f32; 4]> {
        self.readback
            .read()
            .chunks_exact(16)
            .map(|c| {
                let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
                [f(0), f(4), f(8), f(12)]
            })
            .collect()
    }

    /// Samples taken, bricks visited and bricks skipped, summed over the rows.
    pub fn counts(&self) -> [u64; 3] {
        let mut total = [0u64; 3];
        for (i, c) in self.counters.read().chunks_exact(4).enumerate() {
            total[i % 3] += u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as u64;
        }
        total
    }
}
