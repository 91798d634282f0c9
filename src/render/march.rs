//! The march pass: its bindings, specialization and per-frame parameters.

use glam::DVec3;

use super::camera::RayFrame;
use super::scene::{Mode, Scene};
use super::texels::Normalization;
use super::transfer::LUT_SIZE;
use crate::vk::DescriptorType;

pub const SPIRV: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/march.spv"));

/// Tile (workgroup) size: 8×8 pixels, one ray each.
pub const TILE: [u32; 2] = [8, 8];

pub const BINDINGS: [DescriptorType; 6] = [
    DescriptorType::COMBINED_IMAGE_SAMPLER, // value
    DescriptorType::COMBINED_IMAGE_SAMPLER, // gradient + value (or value again)
    DescriptorType::COMBINED_IMAGE_SAMPLER, // transfer-function table
    DescriptorType::STORAGE_IMAGE,          // output RGBA32F
    DescriptorType::STORAGE_BUFFER,         // samples per image row
    DescriptorType::UNIFORM_BUFFER,         // Params
];

/// Specialization constants: tile size, ray function, shading.
pub fn specialization(scene: &Scene) -> [u32; 4] {
    [
        TILE[0],
        TILE[1],
        scene.mode.shader_id(),
        scene.needs_gradients() as u32,
    ]
}

/// The affine maps from the shader's quantity q to table coordinates:
/// (exact u = q·x + y, sampler u = q·z + w). q is the normalised value, or
/// the world distance in `distance` mode.
pub fn tf_map(scene: &Scene, norm: &Normalization) -> [f64; 4] {
    let (d0, d1) = scene.tf.domain();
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
}

impl MarchParams {
    pub fn new(
        scene: &Scene,
        frame: RayFrame,
        extent: [f64; 3],
        min_spacing: f64,
        norm: &Normalization,
        size: (u32, u32),
    ) -> MarchParams {
        let l = scene.lighting;
        MarchParams {
            frame,
            extent: DVec3::from_array(extent),
            world_step: scene.step * min_spacing,
            light: -frame.forward(),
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
        bytes
    }
}
