//! Scalar volumes on a regular grid: the data, its readers and the phantoms.
#![forbid(unsafe_code)]

mod decode;
mod dicom;
pub mod histogram;
mod limit;
mod load;
mod metaimage;
mod nifti;
mod nrrd;
mod orientation;
mod phantom;
mod raw;
mod share;
mod stored;
mod voxels;

use std::path::Path;

pub use limit::{SizeLimit, HOST_BYTES_PER_VOXEL};
pub use load::{Component, NanPolicy, ReadOptions};
pub use orientation::{Orientation, Placement, SignedAxis};
pub use phantom::Phantom;
pub use raw::{DType, RawLayout};
pub use share::{Alone, Share};
pub use stored::Stored;
pub use voxels::{Source, Voxels};

use crate::error::{Error, Result};
use load::Opened;

/// The extensions [`Volume::read`] reads by (and `.nii.gz`).
const EXTENSIONS: [&str; 10] = [
    "nrrd", "nhdr", "nii", "hdr", "mha", "mhd", "json", "raw", "dcm", "dicom",
];

/// A volume file's name less its extensions (`scan.nii.gz` → `scan`); a
/// folder's name.
pub fn file_stem(path: &Path) -> String {
    let name = path
        .file_name()
        .map_or_else(|| "volume".into(), |n| n.to_string_lossy().into_owned());
    let has = |e: &String| {
        let at = name.len().saturating_sub(e.len());
        at > 0 && name.is_char_boundary(at) && name[at..].eq_ignore_ascii_case(e)
    };
    let cut = std::iter::once("nii.gz")
        .chain(EXTENSIONS)
        .map(|e| format!(".{e}"))
        .find(has)
        .map_or(0, |e| e.len());
    name[..name.len() - cut].to_string()
}

/// Refuse volumes over this many voxels before allocating (2^34 ≈ 17 G voxels).
pub const MAX_VOXELS: u64 = 1 << 34;

/// A scalar field sampled at voxel centres `(i + ½, j + ½, k + ½) · spacing`,
/// x fastest. Values are the file's, converted to f32; a file with an
/// anatomical frame has its axes turned to LPS (see [`Orientation`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Volume {
    pub dims: [u32; 3],
    pub spacing: [f64; 3],
    pub dtype: DType,
    pub data: Vec<f32>,
    /// The value the phantom's surface sits at, when it has one.
    pub natural_iso: Option<f64>,
    /// Where the file puts the first voxel's centre in its patient/world
    /// space (NRRD space origin, NIfTI qoffset, MetaImage Offset, DICOM Image
    /// Position Patient), after turning to LPS; reported by `info`,
    /// rendering uses [0, dims·spacing].
    pub origin: [f64; 3],
    /// How the file's index axes lay before turning, when it says.
    pub orientation: Option<Orientation>,
    /// Components per voxel in the file (a vector volume has more than one).
    pub components: u32,
    /// NaN/Inf voxels the `--nan` policy replaced.
    pub non_finite: u64,
    /// What the reader assumed or skipped (a default spacing, files that
    /// are not DICOM), one line each, for the caller to show.
    pub warnings: Vec<String>,
    /// Every file read (header, data file, sidecar, slices); none for a
    /// volume built in memory.
    pub files: Vec<std::path::PathBuf>,
}

impl Volume {
    /// Builds a volume after checking that dims, spacing and data agree.
    pub fn new(dims: [u32; 3], spacing: [f64; 3], dtype: DType, data: Vec<f32>) -> Result<Self> {
        check_geometry(dims, spacing)?;
        let expected = voxel_count(dims)?;
        if data.len() as u64 != expected {
            return Err(Error::InvalidVolume(format!(
                "{} values for dims {dims:?} ({expected} voxels)",
                data.len()
            )));
        }
        if !all_finite(&data) {
            let bad = data.iter().position(|v| !v.is_finite()).unwrap_or_default();
            let count = data.iter().filter(|v| !v.is_finite()).count();
            return Err(Error::InvalidVolume(format!(
                "{count} NaN/Inf voxel(s), the first at index {bad}"
            )));
        }
        Ok(Volume {
            dims,
            spacing,
            dtype,
            data,
            natural_iso: None,
            origin: [0.0; 3],
            orientation: None,
            components: 1,
            non_finite: 0,
            warnings: Vec::new(),
            files: Vec::new(),
        })
    }

    /// Reads a volume by extension: `.nrrd`/`.nhdr`, `.nii`/`.nii.gz`/`.hdr`,
    /// `.mha`/`.mhd`, `.dcm` (or a folder: a DICOM series), a raw file with
    /// `options.layout`, or a raw file's JSON sidecar (`.json`, or found
    /// beside a `.raw` of the same stem).
    pub fn read(path: &Path, options: &ReadOptions) -> Result<Volume> {
        let options = ReadOptions {
            in_place: false,
            ..options.clone()
        };
        match open(path, &options)? {
            Source::Memory(volume) => Ok(volume),
            Source::Disk(_) => Err(Error::Internal("a volume read in place".into())),
        }
    }
}

/// Opens a volume as [`Volume::read`] reads it, but with `options.in_place`
/// leaves an uncompressed scalar raw, NRRD or NIfTI file's voxels where they
/// are ([`Source::Disk`]): only its header read and its values scanned once.
pub fn open(path: &Path, options: &ReadOptions) -> Result<Source> {
    open_shared(path, options, &Alone)
}

/// [`open`] by processes that share the scan of a volume left in place,
/// each its part of the file ([`Share`]).
pub fn open_shared(path: &Path, options: &ReadOptions, share: &dyn Share) -> Result<Source> {
    Ok(match opened(path, options)? {
        Opened::Memory(volume) => Source::Memory(volume),
        Opened::Disk(unscanned) => Source::Disk(unscanned.scan(share)?),
    })
}

/// The reader for `path`'s format, by its extension (or a folder's DICOM).
fn opened(path: &Path, options: &ReadOptions) -> Result<Opened> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let ext = if name.ends_with(".nii.gz") {
        "nii".to_string()
    } else {
        path.extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .unwrap_or_default()
    };
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::volume(path, "no such file"),
        _ => Error::volume(path, crate::output::io_message(&e)),
    })?;
    // A folder is a DICOM series unless it is named like a file.
    let known = &EXTENSIONS[..8];
    if meta.is_dir() && known.contains(&ext.as_str()) {
        return Err(Error::volume(
            path,
            format!("is a folder, not a .{ext} file"),
        ));
    }
    if meta.is_dir() {
        return dicom::read(path, options).map(Opened::Memory);
    }
    let sidecar = path.with_extension("json");
    match (ext.as_str(), &options.layout) {
        (_, Some(layout)) => raw::read(path, layout, options),
        ("json", None) => raw::read_sidecar(path, options),
        ("nrrd" | "nhdr", None) => nrrd::read(path, options),
        ("nii" | "hdr", None) => nifti::read(path, options),
        ("mha" | "mhd", None) => metaimage::read(path, options).map(Opened::Memory),
        ("dcm" | "dicom", None) => dicom::read(path, options).map(Opened::Memory),
        ("raw", None) if sidecar.is_file() => raw::read_sidecar(&sidecar, options),
        ("raw", None) => Err(Error::volume(
            path,
            "a .raw volume needs --dims X,Y,Z and --dtype (and --spacing if not 1,1,1), or a JSON sidecar of the same name",
        )),
        _ => Err(Error::volume(
            path,
            "unknown volume format (expected .nrrd, .nhdr, .nii, .nii.gz, .hdr, .mha, .mhd, .dcm, a DICOM folder, a .json sidecar, or .raw with --dims/--dtype)",
        )),
    }
}

impl Volume {
    /// Smallest and largest value.
    pub fn value_range(&self) -> (f64, f64) {
        let (lo, hi) = self
            .data
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        (lo as f64, hi as f64)
    }

    /// The box the volume fills in world space: `[0, dims · spacing]`.
    pub fn extent(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| self.dims[a] as f64 * self.spacing[a])
    }

    /// The smallest voxel spacing: the unit of the ray step.
    pub fn min_spacing(&self) -> f64 {
        finest_spacing(self.spacing)
    }

    pub fn voxels(&self) -> u64 {
        self.data.len() as u64
    }

    /// A box-filtered copy: each output voxel is the mean of an n³ block
    /// (partial blocks at the far edges), spacing × n.
    pub fn downsample(&self, n: u32) -> Result<Volume> {
        if n == 0 {
            return Err(Error::InvalidVolume(
                "--downsample must be at least 1".into(),
            ));
        }
        if n == 1 {
            return Ok(self.clone());
        }
        let [nx, ny, nz] = self.dims.map(|d| d as usize);
        let out_dims = self.dims.map(|d| d.div_ceil(n));
        let [ox, oy, oz] = out_dims.map(|d| d as usize);
        let n = n as usize;
        let mut sum = vec![0f64; ox * oy * oz];
        let mut count = vec![0u32; ox * oy * oz];
        for z in 0..nz {
            for y in 0..ny {
                let row = &self.data[(z * ny + y) * nx..(z * ny + y + 1) * nx];
                let base = ((z / n) * oy + y / n) * ox;
                for (x, &v) in row.iter().enumerate() {
                    sum[base + x / n] += v as f64;
                    count[base + x / n] += 1;
                }
            }
        }
        let data = sum
            .iter()
            .zip(&count)
            .map(|(s, &c)| (s / c as f64) as f32)
            .collect();
        let spacing = self.spacing.map(|s| s * n as f64);
        let mut out = Volume::new(out_dims, spacing, self.dtype, data)?;
        // The first block's centre is (n − 1)/2 voxels in from the old first voxel.
        let shift = (n - 1) as f64 / 2.0;
        out.origin = [0, 1, 2].map(|a| self.origin[a] + shift * self.spacing[a]);
        out.natural_iso = self.natural_iso;
        out.orientation = self.orientation;
        out.components = self.components;
        out.non_finite = self.non_finite;
        out.warnings = self.warnings.clone();
        out.files = self.files.clone();
        Ok(out)
    }

    /// The value at voxel (i, j, k).
    pub fn at(&self, i: usize, j: usize, k: usize) -> f32 {
        let [nx, ny, _] = self.dims.map(|d| d as usize);
        self.data[(k * ny + j) * nx + i]
    }
}

/// The smallest of three spacings: the unit of the ray step, of brick
/// edges and of stored gradients.
pub fn finest_spacing(spacing: [f64; 3]) -> f64 {
    spacing.iter().copied().fold(f64::INFINITY, f64::min)
}

/// Exactly three numbers from a header, or None.
pub(crate) fn triple(values: &[f64]) -> Option<[f64; 3]> {
    match values {
        &[x, y, z] => Some([x, y, z]),
        _ => None,
    }
}

/// Three whole, positive sizes from a header's numbers, or None.
pub(crate) fn dims_from(sizes: &[f64]) -> Option<[u32; 3]> {
    let whole = |s: f64| s >= 1.0 && s.fract() == 0.0 && s <= u32::MAX as f64;
    match sizes {
        &[x, y, z] if whole(x) && whole(y) && whole(z) => Some([x as u32, y as u32, z as u32]),
        _ => None,
    }
}

/// Voxel count with overflow and sanity checks.
pub fn voxel_count(dims: [u32; 3]) -> Result<u64> {
    if dims.contains(&0) {
        return Err(Error::InvalidVolume(format!("zero dimension in {dims:?}")));
    }
    // Checked: three u32 sides can hold 2^96 voxels, past any u64.
    let n = dims
        .iter()
        .try_fold(1u64, |n, &d| n.checked_mul(d as u64))
        .unwrap_or(u64::MAX);
    if n > MAX_VOXELS {
        return Err(Error::InvalidVolume(format!(
            "dims {dims:?} give {:.3e} voxels, over the {MAX_VOXELS} voxray reads",
            dims.iter().map(|&d| d as f64).product::<f64>()
        )));
    }
    Ok(n)
}

fn check_geometry(dims: [u32; 3], spacing: [f64; 3]) -> Result<()> {
    voxel_count(dims)?;
    if spacing.iter().any(|s| !s.is_finite() || *s <= 0.0) {
        return Err(Error::InvalidVolume(format!(
            "spacing {spacing:?} must be positive and finite"
        )));
    }
    Ok(())
}

/// Whether no value is NaN or ±∞: a block at a time, without an exit per
/// value that keeps the loop scalar (the chest CT: 8.7 → 4.3 ms).
fn all_finite(data: &[f32]) -> bool {
    data.chunks(4096)
        .all(|block| block.iter().fold(true, |ok, v| ok & v.is_finite()))
}
