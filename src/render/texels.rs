//! How values are stored on the device: normalised to [0, 1] over the data
//! range, as R32_SFLOAT (exact) or R16_UNORM (half the bytes).

use crate::error::{Error, Result};
use crate::render::scene::Gradients;
use crate::vk::{Device, Format, FormatFeatureFlags, Limits};
use crate::volume::SizeLimit;
use crate::volume::{Volume, Voxels};

named_enum! {
    /// How the value texture stores each voxel.
    pub enum TexelFormat {
        /// 32-bit float: exact.
        R32F = 0 => "r32f": "32-bit float (exact)",
        /// 16-bit unsigned normalised: half the memory, steps of 1/65535 of the range.
        R16 = 1 => "r16": "16-bit normalised (half the memory)",
    }
}

impl TexelFormat {
    pub fn bytes(self) -> u64 {
        match self {
            TexelFormat::R32F => 4,
            TexelFormat::R16 => 2,
        }
    }

    pub fn vk(self) -> Format {
        match self {
            TexelFormat::R32F => Format::R32_SFLOAT,
            TexelFormat::R16 => Format::R16_UNORM,
        }
    }
}

/// The gradient texture `gradients` makes: its format and bytes per
/// voxel (None: gradients on the fly, no texture).
pub fn gradient_texels(gradients: Gradients) -> Option<(Format, u64)> {
    match gradients {
        Gradients::Texture => Some((Format::R16G16B16A16_SFLOAT, 8)),
        Gradients::TextureF32 => Some((Format::R32G32B32A32_SFLOAT, 16)),
        Gradients::OnTheFly => None,
    }
}

/// The largest 16-bit integer: R16 texels are k / R16_STEPS, and exact
/// integration's words hold integers k = v − lo up to it.
pub const R16_STEPS: f64 = 65535.0;

/// Bytes per voxel of the default gradient texture (RGBA16F).
pub const GRADIENT_TEXEL_BYTES: u64 = 8;

/// The affine map from data values to stored [0, 1] values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalization {
    pub lo: f64,
    pub hi: f64,
}

impl Normalization {
    /// Over the volume's range; a constant volume gets a unit span (all zeros).
    pub fn of(volume: &dyn Voxels) -> Normalization {
        let (lo, hi) = volume.value_range();
        Normalization {
            lo,
            hi: if hi > lo { hi } else { lo + 1.0 },
        }
    }

    pub fn span(&self) -> f64 {
        self.hi - self.lo
    }

    /// Data value to normalised value, unclamped.
    pub fn to_unit(&self, v: f64) -> f64 {
        (v - self.lo) / self.span()
    }

    pub fn r32(&self, v: f32) -> f32 {
        self.to_unit(v as f64) as f32
    }

    pub fn r16(&self, v: f32) -> u16 {
        (self.to_unit(v as f64).clamp(0.0, 1.0) * R16_STEPS).round() as u16
    }

    /// The value the device holds for `v`, as the sampler returns it.
    pub fn stored(&self, v: f32, format: TexelFormat) -> f64 {
        match format {
            TexelFormat::R32F => self.r32(v) as f64,
            TexelFormat::R16 => self.r16(v) as f64 / R16_STEPS,
        }
    }
}

/// `requested`, or (None) the most exact format that leaves room for a
/// gradient texture in half the device-local heap; then checks the volume
/// fits the device at all.
pub fn choose_format(
    device: &Device,
    volume: &Volume,
    requested: Option<TexelFormat>,
) -> Result<TexelFormat> {
    let filterable = |f: Format| {
        device
            .format_features(f)
            .contains(FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR)
    };
    let budget = device.limits.device_local_heap_bytes / 2;
    let format = match requested {
        Some(f) if filterable(f.vk()) => f,
        Some(f) => {
            return Err(Error::Unsupported(format!(
                "{} cannot be filtered linearly on {}",
                f.name(),
                device.name()
            )))
        }
        None if filterable(Format::R32_SFLOAT)
            && volume.voxels() * (4 + GRADIENT_TEXEL_BYTES) <= budget =>
        {
            TexelFormat::R32F
        }
        None => TexelFormat::R16,
    };
    fits_device(device, volume.dims, format)?;
    Ok(format)
}

/// What a device holds of a volume: values as `format` (None: R16, the
/// smallest `choose_format` falls back to) and textures of `beside` bytes
/// per voxel each (a gradient, a pre-classified volume; 0: none) beside them
/// in the device-local heap, each within maxMemoryAllocationSize and every
/// side within maxImageDimension3D (lavapipe would accept more). Host and
/// downsampling are left unlimited for the caller to set.
pub fn size_limit(limits: &Limits, format: Option<TexelFormat>, beside: [u64; 2]) -> SizeLimit {
    let value = format.unwrap_or(TexelFormat::R16).bytes();
    let per_voxel = value + beside.iter().sum::<u64>();
    let largest = beside.into_iter().fold(value, u64::max);
    let allocation = limits
        .max_allocation_bytes
        .min(limits.device_local_heap_bytes);
    SizeLimit {
        device_side: limits.max_image_dimension_3d,
        device_voxels: (allocation / largest).min(limits.device_local_heap_bytes / per_voxel),
        device_bytes_per_voxel: per_voxel,
        ..SizeLimit::downsample(1)
    }
}

/// Refuses a volume whose value texture alone does not fit the device.
fn fits_device(device: &Device, dims: [u32; 3], format: TexelFormat) -> Result<()> {
    size_limit(&device.limits, Some(format), [0, 0]).check(dims)
}
