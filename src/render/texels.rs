//! How values are stored on the device: normalised to [0, 1] over the data
//! range, as R32_SFLOAT (exact) or R16_UNORM (half the bytes).

use crate::vk::Format;
use crate::volume::Volume;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TexelFormat {
    R32F,
    R16,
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

    pub fn name(self) -> &'static str {
        match self {
            TexelFormat::R32F => "r32f",
            TexelFormat::R16 => "r16",
        }
    }

    pub fn parse(s: &str) -> Option<TexelFormat> {
        match s {
            "r32f" => Some(TexelFormat::R32F),
            "r16" => Some(TexelFormat::R16),
            _ => None,
        }
    }
}

/// Bytes per voxel of the gradient texture (RGBA16F).
pub const GRADIENT_TEXEL_BYTES: u64 = 8;

/// The affine map from data values to stored [0, 1] values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalization {
    pub lo: f64,
    pub hi: f64,
}

impl Normalization {
    /// Over the volume's range; a constant volume gets a unit span (all zeros).
    pub fn of(volume: &Volume) -> Normalization {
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
        (self.to_unit(v as f64).clamp(0.0, 1.0) * 65535.0).round() as u16
    }

    /// The value the device holds for `v`, as the sampler returns it.
    pub fn stored(&self, v: f32, format: TexelFormat) -> f64 {
        match format {
            TexelFormat::R32F => self.r32(v) as f64,
            TexelFormat::R16 => self.r16(v) as f64 / 65535.0,
        }
    }
}
