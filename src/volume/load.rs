//! What every reader shares once its bytes are decoded: the choice among a
//! vector volume's components, the policy for NaN/Inf voxels, and turning
//! the grid to LPS.

use std::path::{Path, PathBuf};

use super::limit::SizeLimit;
use super::orientation::{place, Orientation, Placement};
use super::raw::{DType, RawLayout};
use super::stored::{InPlace, Unscanned};
use super::Volume;
use crate::error::{Error, Result};

/// What to render of a multi-component (vector) volume.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Component {
    /// The Euclidean length of the vector (the default; a scalar's own value).
    #[default]
    Magnitude,
    /// One component, counted from 0.
    Index(u32),
}

impl Component {
    /// `magnitude` or a component number.
    pub fn parse(text: &str) -> Option<Component> {
        match text.trim() {
            "magnitude" | "mag" => Some(Component::Magnitude),
            n => n.parse().ok().map(Component::Index),
        }
    }

    /// `magnitude`, or the component's number.
    pub fn label(self) -> String {
        match self {
            Component::Magnitude => "magnitude".into(),
            Component::Index(i) => i.to_string(),
        }
    }
}

/// What to do with NaN and ±Inf voxels.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum NanPolicy {
    /// Refuse the file, saying how many there are (the default).
    #[default]
    Reject,
    /// NaN becomes this value.
    Value(f32),
    /// NaN becomes the smallest finite value (background for most TFs).
    Min,
}

impl NanPolicy {
    /// `reject`, `zero`, `min`, or a number.
    pub fn parse(text: &str) -> Option<NanPolicy> {
        match text.trim() {
            "reject" => Some(NanPolicy::Reject),
            "zero" => Some(NanPolicy::Value(0.0)),
            "min" => Some(NanPolicy::Min),
            n => n
                .parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .map(NanPolicy::Value),
        }
    }
}

/// How a file is to be read: the raw layout when it has no header, the
/// component of a vector volume, the NaN policy, the DICOM series, and the
/// largest grid the caller can use.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReadOptions {
    pub layout: Option<RawLayout>,
    pub component: Component,
    pub nan: NanPolicy,
    /// A DICOM folder's series: its Series Instance UID, or its number
    /// (from 1) in the list a folder of several series is refused with.
    pub series: Option<String>,
    /// Checked from the header, before any voxel is read.
    pub limit: Option<SizeLimit>,
    /// Refuse data files a header names outside the header's own folder
    /// (links followed): for services that read uploaded files.
    pub confine_data: bool,
    /// Leave the voxels of an uncompressed scalar raw, NRRD or NIfTI file
    /// in it, read by box ([`super::open`] returns a [`super::Stored`]).
    pub in_place: bool,
}

/// The data file a header names: relative to the header's folder (or
/// absolute); under `options.confine_data` refused unless it resolves,
/// links followed, inside that folder.
pub(crate) fn detached(header: &Path, name: &str, options: &ReadOptions) -> Result<PathBuf> {
    let folder = match header.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let file = folder.join(name);
    if options.confine_data {
        // The resolved path is what is opened: no link swapped in later.
        let real = match (folder.canonicalize(), file.canonicalize()) {
            (Ok(root), Ok(real)) if real.starts_with(&root) => Some(real),
            _ => None,
        };
        return real.ok_or_else(|| {
            Error::volume(
                header,
                format!("names the data file '{name}', which is not inside the header's folder (--confine-data)"),
            )
        });
    }
    Ok(file)
}

/// Unit directions of the i, j, k axes, and whether they are in LPS (an
/// anatomical frame) rather than a file's own x, y, z.
pub(crate) type Directions = ([[f64; 3]; 3], bool);

/// A reader's findings before the shared steps.
pub(crate) struct Decoded {
    pub placement: Placement,
    /// Index-axis directions in LPS (or the file's own frame when
    /// `anatomical` is false); None when the file gives none.
    pub directions: Option<Directions>,
    pub dtype: DType,
    pub components: u32,
    pub data: Data,
    /// Every file the reader read: the header, a detached data file.
    pub files: Vec<PathBuf>,
}

/// A file as a reader leaves it: read into memory, or its voxels left in
/// place, to be scanned ([`Unscanned::scan`]).
pub(crate) enum Opened {
    Memory(Volume),
    Disk(Unscanned),
}

impl Opened {
    /// The files and the warnings, for a reader to add to.
    pub(crate) fn notes_mut(&mut self) -> (&mut Vec<PathBuf>, &mut Vec<String>) {
        match self {
            Opened::Memory(v) => (&mut v.files, &mut v.warnings),
            Opened::Disk(u) => (&mut u.files, &mut u.warnings),
        }
    }
}

/// A reader's voxels: decoded, or where they lie in the file.
pub(crate) enum Data {
    Values(Vec<f32>),
    InPlace(InPlace),
}

/// Applies the NaN policy, turns the grid to LPS and checks the result:
/// of the decoded voxels, or of the voxels left in place (scanned once).
pub(crate) fn finish(path: &Path, decoded: Decoded, options: &ReadOptions) -> Result<Opened> {
    let in_path = |e: Error| match e {
        Error::InvalidVolume(m) => Error::volume(path, m),
        other => other,
    };
    let Decoded {
        placement,
        directions,
        dtype,
        components,
        data,
        mut files,
    } = decoded;
    files.dedup();
    let orientation = directions
        .map(|(d, anatomical)| {
            Orientation::from_directions(d).map(|o| Orientation { anatomical, ..o })
        })
        .transpose()
        .map_err(in_path)?;
    let warnings: Vec<String> = orientation
        .as_ref()
        .and_then(|o| snapped(path, o))
        .into_iter()
        .collect();
    let mut data = match data {
        Data::Values(values) => values,
        Data::InPlace(at) => {
            return Ok(Opened::Disk(Unscanned {
                path: path.to_path_buf(),
                at,
                grid: (placement, dtype),
                orientation,
                nan: options.nan,
                files,
                warnings,
            }))
        }
    };
    let non_finite = map_non_finite(&mut data, options.nan).map_err(in_path)?;
    let mut volume = place(data, placement, dtype, orientation).map_err(in_path)?;
    volume.components = components;
    volume.non_finite = non_finite;
    volume.files = files;
    volume.warnings = warnings;
    Ok(Opened::Memory(volume))
}

/// Grids more than this far from their nearest axes are said to be
/// snapped (scanner round-off stays far below it).
const SNAP_WARNING_DEGREES: f64 = 0.1;

/// The warning that an oblique grid is shown snapped to its nearest axes,
/// not resampled (README: Orientation), where it is oblique.
fn snapped(path: &Path, o: &Orientation) -> Option<String> {
    (o.tilt_degrees > SNAP_WARNING_DEGREES).then(|| {
        format!(
            "{}: the grid is oblique, {:.2}° from its nearest axes, and is shown snapped to them (not resampled)",
            path.display(),
            o.tilt_degrees
        )
    })
}

/// Whether a reader leaves the voxels in their file ([`Data::InPlace`]):
/// when `options` asks and the file allows, uncompressed and one value a
/// voxel (the component asked for is the only one).
pub(crate) fn leaves(options: &ReadOptions, components: u32, uncompressed: bool) -> bool {
    let one = matches!(
        options.component,
        Component::Magnitude | Component::Index(0)
    );
    options.in_place && components == 1 && one && uncompressed
}

/// [`finish`] of voxels a reader decoded (it never leaves them in place).
pub(crate) fn finish_values(
    path: &Path,
    decoded: Decoded,
    options: &ReadOptions,
) -> Result<Volume> {
    match finish(path, decoded, options)? {
        Opened::Memory(volume) => Ok(volume),
        Opened::Disk(_) => Err(Error::Internal("decoded voxels left in place".into())),
    }
}

/// Maps NaN per `policy` and ±Inf to the largest/smallest finite value;
/// returns how many voxels changed. `Reject` refuses any.
fn map_non_finite(data: &mut [f32], policy: NanPolicy) -> Result<u64> {
    let count = data.iter().filter(|v| !v.is_finite()).count() as u64;
    if count == 0 {
        return Ok(0);
    }
    if policy == NanPolicy::Reject {
        let first = data.iter().position(|v| !v.is_finite()).unwrap_or(0);
        return Err(Error::InvalidVolume(format!(
            "{count} NaN/Inf voxel(s), the first at index {first} (see --nan)"
        )));
    }
    let (lo, hi) = data
        .iter()
        .filter(|v| v.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return Err(Error::InvalidVolume(
            "every voxel is NaN or Inf".to_string(),
        ));
    }
    let nan = match policy {
        NanPolicy::Value(v) => v,
        NanPolicy::Min | NanPolicy::Reject => lo,
    };
    for v in data.iter_mut() {
        if v.is_nan() {
            *v = nan;
        } else if *v == f32::INFINITY {
            *v = hi;
        } else if *v == f32::NEG_INFINITY {
            *v = lo;
        }
    }
    Ok(count)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A component's label is what `--component` parses back to it.
    #[test]
    fn component_labels_parse_back() {
        for c in [
            Component::Magnitude,
            Component::Index(0),
            Component::Index(2),
        ] {
            assert_eq!(Component::parse(&c.label()), Some(c), "{}", c.label());
        }
        assert_eq!(Component::Index(2).label(), "2");
    }

    /// A header named without a folder (`vol.nhdr`) is in the working
    /// folder, and so, confined, is a data file beside it (the tests run in
    /// the crate's root: Cargo.toml beside Cargo.lock).
    #[test]
    fn a_header_without_a_folder_confines_to_the_working_one() {
        let options = ReadOptions {
            confine_data: true,
            ..ReadOptions::default()
        };
        let file = detached(Path::new("Cargo.toml"), "Cargo.lock", &options);
        let want = Path::new("Cargo.lock").canonicalize().ok();
        assert_eq!(file.ok(), want);
        assert!(detached(Path::new("Cargo.toml"), "../x", &options).is_err());
    }

    #[test]
    fn nan_policies() {
        let raw = [1.0, f32::NAN, 3.0, f32::INFINITY, f32::NEG_INFINITY];
        let mut v = raw;
        assert!(map_non_finite(&mut v, NanPolicy::Reject).is_err());
        let mut v = raw;
        assert_eq!(map_non_finite(&mut v, NanPolicy::Min).ok(), Some(3));
        assert_eq!(v, [1.0, 1.0, 3.0, 3.0, 1.0]);
        let mut v = raw;
        assert_eq!(map_non_finite(&mut v, NanPolicy::Value(-5.0)).ok(), Some(3));
        assert_eq!(v, [1.0, -5.0, 3.0, 3.0, 1.0]);
        assert_eq!(NanPolicy::parse("zero"), Some(NanPolicy::Value(0.0)));
        assert_eq!(NanPolicy::parse("nan"), None);
    }
}
