//! The largest grid a caller can use, checked from a header before any
//! voxel is read: one size check that every reader and the phantoms share.

use std::path::Path;

use super::load::ReadOptions;
use crate::error::{Error, Result};

/// The largest grid a caller can use: every reader checks it from its
/// header before reading a voxel, the phantoms before building one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SizeLimit {
    /// The factor the caller will downsample by (1: none).
    pub downsample: u32,
    /// The most voxels the host can hold while reading, before downsampling.
    pub host_voxels: u64,
    /// The longest side the device takes, after downsampling.
    pub device_side: u32,
    /// The most voxels the device holds for the scene, after downsampling.
    pub device_voxels: u64,
    /// Device bytes a voxel takes in this scene's textures (for messages).
    pub device_bytes_per_voxel: u64,
}

impl SizeLimit {
    /// No limit but `downsample`'s.
    pub fn downsample(n: u32) -> SizeLimit {
        SizeLimit {
            downsample: n,
            host_voxels: u64::MAX,
            device_side: u32::MAX,
            device_voxels: u64::MAX,
            device_bytes_per_voxel: 0,
        }
    }

    /// This device limit with `host`'s downsampling and host memory.
    pub fn within(self, host: SizeLimit) -> SizeLimit {
        SizeLimit {
            downsample: host.downsample,
            host_voxels: host.host_voxels,
            ..self
        }
    }

    fn fits_device(&self, dims: [u32; 3], n: u32) -> bool {
        let d = dims.map(|d| d.div_ceil(n) as u64);
        d.iter().all(|&s| s <= self.device_side as u64)
            && d.iter().product::<u64>() <= self.device_voxels
    }

    /// Refuses `dims` (a header's, before downsampling) when they do not
    /// fit, naming the limit and the smallest `--downsample` that would.
    pub fn check(&self, dims: [u32; 3]) -> Result<()> {
        let voxels = super::voxel_count(dims)?;
        if voxels > self.host_voxels {
            return Err(Error::DeviceLimit {
                what: format!("volume {dims:?}"),
                detail: format!(
                    "{voxels} voxels as 32-bit floats need {} bytes of host memory, {} are available",
                    voxels.saturating_mul(HOST_BYTES_PER_VOXEL),
                    self.host_voxels.saturating_mul(HOST_BYTES_PER_VOXEL)
                ),
            });
        }
        let n = self.downsample.max(1);
        if self.fits_device(dims, n) {
            return Ok(());
        }
        let at = dims.map(|d| d.div_ceil(n));
        let limit = if at.iter().any(|&s| s > self.device_side) {
            format!(
                "its longest side, {}, is over maxImageDimension3D {}",
                at.iter().max().copied().unwrap_or(0),
                self.device_side
            )
        } else {
            format!(
                "{} voxels, the device holds at most {} of {} bytes each for this scene",
                at.iter().map(|&d| d as u64).product::<u64>(),
                self.device_voxels,
                self.device_bytes_per_voxel
            )
        };
        let fix = match (n..=4096).find(|&k| self.fits_device(dims, k)) {
            Some(k) => format!("; --downsample {k} would fit"),
            None => String::new(),
        };
        let what = match n {
            1 => format!("volume {dims:?}"),
            _ => format!("volume {dims:?} downsampled by {n} to {at:?}"),
        };
        Err(Error::DeviceLimit {
            what,
            detail: format!("{limit}{fix}"),
        })
    }
}

/// Host bytes a voxel needs while read: its f32 value and one copy (the
/// turn to LPS, the downsampled volume).
pub const HOST_BYTES_PER_VOXEL: u64 = 8;

/// The voxel count of a header's `dims`, refused (naming `path`) when it
/// overflows or is over `options.limit`: every reader's one size check.
/// Voxels left `in_place` in their file hold no host memory for the whole.
pub(crate) fn admit(
    dims: [u32; 3],
    options: &ReadOptions,
    path: &Path,
    in_place: bool,
) -> Result<u64> {
    let in_path = |e: Error| match e {
        Error::InvalidVolume(m) => Error::volume(path, m),
        other => other,
    };
    let voxels = super::voxel_count(dims).map_err(in_path)?;
    if let Some(mut limit) = options.limit {
        if in_place {
            limit.host_voxels = u64::MAX;
        }
        // Still a device limit (the caller may render in pieces), said as
        // the reader's line.
        limit.check(dims).map_err(|e| match e {
            Error::DeviceLimit { what, detail } => Error::DeviceLimit {
                what: format!("{}: {what}", path.display()),
                detail,
            },
            other => Error::volume(path, other.to_string()),
        })?;
    }
    Ok(voxels)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A device's limit within the host's: the host's downsampling and
    /// memory, the device's sides, voxels and bytes.
    #[test]
    fn a_device_limit_takes_the_hosts_downsampling_and_memory() {
        let device = SizeLimit {
            device_side: 100,
            device_voxels: 1000,
            device_bytes_per_voxel: 4,
            ..SizeLimit::downsample(1)
        };
        let host = SizeLimit {
            host_voxels: 500,
            ..SizeLimit::downsample(2)
        };
        let both = SizeLimit {
            downsample: 2,
            host_voxels: 500,
            device_side: 100,
            device_voxels: 1000,
            device_bytes_per_voxel: 4,
        };
        assert_eq!(device.within(host), both);
    }

    /// The refusal names the volume as read, and as downsampled when it is.
    #[test]
    fn a_refusal_names_the_volume_and_its_downsampling() {
        let limit = SizeLimit {
            device_voxels: 10,
            device_bytes_per_voxel: 4,
            ..SizeLimit::downsample(1)
        };
        let said = |l: SizeLimit| {
            l.check([4, 4, 4])
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default()
        };
        let plain = said(limit);
        assert!(
            plain.contains("volume [4, 4, 4]:") || plain.starts_with("volume [4, 4, 4] "),
            "{plain}"
        );
        assert!(
            !plain.contains("downsampled") && plain.contains("--downsample 2 would fit"),
            "{plain}"
        );
        // Sides within the device, the count over it: the count is named.
        assert!(
            plain.contains("64 voxels, the device holds at most 10 of 4 bytes")
                && !plain.contains("maxImageDimension3D"),
            "{plain}"
        );
        let narrow = said(SizeLimit {
            device_side: 3,
            device_voxels: 1000,
            ..limit
        });
        assert!(
            narrow.contains("its longest side, 4, is over maxImageDimension3D 3"),
            "{narrow}"
        );
        let halved = said(SizeLimit {
            downsample: 2,
            device_voxels: 7,
            ..limit
        });
        assert!(
            halved.contains("volume [4, 4, 4] downsampled by 2 to [2, 2, 2]"),
            "{halved}"
        );
    }
}
