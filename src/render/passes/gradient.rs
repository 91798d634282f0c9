//! The gradient pass (`gradient.comp`): (∇s, s) per voxel into an RGBA16F
//! volume, once per volume, the first time a scene needs normals.

use std::sync::Arc;

use super::shaders::{gradient, Gradient};
use super::OneOff;
use crate::error::{Error, Result};
use crate::vk::{
    ComputePipeline, Device, Format, Image, ImageDesc, ImageUsageFlags, Sampled, Sampler,
    Transition,
};

/// The pass, its pipeline and its output, built on first use.
#[derive(Default)]
pub struct GradientPass {
    pipeline: Option<ComputePipeline<Gradient>>,
    texture: Option<Image>,
    /// GPU time of the pass that built the texture.
    pub ms: f64,
}

impl GradientPass {
    /// The RGBA16F texture (in GENERAL layout), once built.
    pub fn texture(&self) -> Option<&Image> {
        self.texture.as_ref()
    }

    /// Builds the texture from `value` unless it exists; `heap_used` is what
    /// the device-local heap already holds. Returns whether it ran now.
    pub fn ensure(
        &mut self,
        device: &Arc<Device>,
        (value, sampler): (&Image, &Sampler),
        spacing: [f64; 3],
        heap_used: u64,
    ) -> Result<bool> {
        if self.texture.is_some() {
            return Ok(false);
        }
        let dims = value.desc.extent;
        let desc = ImageDesc::volume(
            dims,
            Format::R16G16B16A16_SFLOAT,
            ImageUsageFlags::STORAGE | ImageUsageFlags::SAMPLED,
        );
        // Lavapipe accepts allocations past its heap: check the sum ourselves.
        let heap = device.limits.device_local_heap_bytes;
        let total = heap_used + desc.bytes();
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
        let pipeline = super::built(&mut self.pipeline, || ComputePipeline::new(device, &()))?;
        let one = OneOff::new(device)?;
        let mut rec = one.begin()?;
        rec.transition(&image, Transition::TO_STORAGE_WRITE);
        let set = rec.bind(
            &one.pool,
            pipeline,
            gradient::Bindings {
                value: Sampled::read_only(value, sampler),
                gradient: &image,
            },
        )?;
        let push = gradient::Push {
            dims: super::ivec4(dims, 0),
            spacing: super::vec4(relative_spacing(spacing), 0.0),
        };
        one.dispatch(&mut rec, (pipeline, set), &push, dims)?;
        super::after_compute_writes(&mut rec, false);
        self.ms = one.finish(rec)?;
        self.texture = Some(image);
        Ok(true)
    }
}

/// World units per gradient unit: the finest spacing. Gradients are
/// stored per finest voxel (spacing relative to the finest axis), so their
/// size is the same whatever unit the file's spacing is in (f16 holds
/// neither 10^6 per µm nor 10^-6 per m) and shading cannot depend on it.
pub fn gradient_unit(spacing: [f64; 3]) -> f64 {
    crate::volume::finest_spacing(spacing)
}

/// The spacing gradients are differenced over: in finest voxels.
pub fn relative_spacing(spacing: [f64; 3]) -> [f64; 3] {
    let unit = gradient_unit(spacing);
    spacing.map(|s| s / unit)
}

/// The gradient the pass computes at voxel (i, j, k) of `values` (x fastest),
/// in f64: central differences over `spacing` (the pass uses
/// [`relative_spacing`]), one-sided at borders, zero across a single voxel.
pub fn central_difference(
    values: &[f64],
    dims: [u32; 3],
    spacing: [f64; 3],
    p: [usize; 3],
) -> [f64; 3] {
    let d = dims.map(|d| d as usize);
    let at = |q: [usize; 3]| values[(q[2] * d[1] + q[1]) * d[0] + q[0]];
    [0, 1, 2].map(|axis| {
        let mut lo = p;
        let mut hi = p;
        lo[axis] = p[axis].saturating_sub(1);
        hi[axis] = (p[axis] + 1).min(d[axis] - 1);
        let span = (hi[axis] - lo[axis]) as f64 * spacing[axis];
        if span > 0.0 {
            (at(hi) - at(lo)) / span
        } else {
            0.0
        }
    })
}
