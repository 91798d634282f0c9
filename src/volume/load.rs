//! What every reader shares once its bytes are decoded: the choice among a
//! vector volume's components, the policy for NaN/Inf voxels, and turning
//! the grid to LPS.

use std::io::Read;
use std::path::{Path, PathBuf};

use super::limit::SizeLimit;
use super::orientation::{place, Orientation, Placement};
use super::raw::{decode_chunks, DType, RawLayout};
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

/// Where a file keeps a vector's components.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Components {
    pub count: u32,
    /// Each component's whole volume after the other (NIfTI's 5th dimension)
    /// rather than interleaved per voxel (NRRD, MetaImage, raw).
    pub planar: bool,
}

impl Components {
    pub const SCALAR: Components = Components {
        count: 1,
        planar: false,
    };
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
    pub data: Vec<f32>,
    /// Every file the reader read: the header, a detached data file.
    pub files: Vec<PathBuf>,
}

/// A multi-member gzip stream (every member read, as zcat does) that ends,
/// as gzip(1) does, at bytes after a member that are not another member
/// (padding); each member's CRC-32 and length are checked by flate2.
pub(crate) struct GzStream<R: Read> {
    inner: flate2::read::MultiGzDecoder<R>,
    ended: bool,
}

impl<R: Read> GzStream<R> {
    pub fn new(reader: R) -> Self {
        GzStream {
            inner: flate2::read::MultiGzDecoder::new(reader),
            ended: false,
        }
    }
}

impl<R: Read> Read for GzStream<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.ended {
            return Ok(0);
        }
        match self.inner.read(buf) {
            Err(e) if e.to_string().contains("invalid gzip header") => {
                self.ended = true;
                Ok(0)
            }
            other => other,
        }
    }
}

/// Reads a compressed stream to its end after its voxels, so that the
/// checksums (gzip's CRC-32 and length of every member, zlib's Adler-32)
/// are checked; refuses more than `limit` further decoded bytes (data the
/// header does not describe). ([`GzStream`] ends at padding after the last
/// gzip member.)
pub(crate) fn drain_compressed(reader: &mut dyn Read, limit: u64, path: &Path) -> Result<()> {
    let mut rest = reader.take(limit.saturating_add(1));
    let rest = match std::io::copy(&mut rest, &mut std::io::sink()) {
        Ok(n) => n,
        Err(e) => {
            let message = crate::output::io_message(&e);
            return Err(Error::volume(
                path,
                format!("compressed data are damaged: {message}"),
            ));
        }
    };
    if rest > limit {
        return Err(Error::volume(
            path,
            "the compressed data hold more than the header's sizes describe",
        ));
    }
    Ok(())
}

/// Decodes `voxels` voxels of `components` from `reader`, keeping the one
/// component (or the magnitude) `pick` asks for; never holds the other
/// components' values beyond one chunk.
pub(crate) fn decode_voxels(
    reader: &mut dyn Read,
    (dtype, big_endian): (DType, bool),
    voxels: u64,
    components: Components,
    pick: Component,
    path: &Path,
) -> Result<Vec<f32>> {
    let c = components.count.max(1) as usize;
    if let Component::Index(n) = pick {
        if n as usize >= c {
            return Err(Error::volume(
                path,
                format!(
                    "--component {n}: the volume has {c} component(s), 0..{}",
                    c - 1
                ),
            ));
        }
    }
    let mut out = Vec::new();
    out.try_reserve_exact(voxels as usize).map_err(|_| {
        Error::volume(
            path,
            format!("cannot allocate {voxels} voxels in host memory"),
        )
    })?;
    let elements = voxels
        .checked_mul(c as u64)
        .ok_or_else(|| Error::volume(path, format!("{voxels} voxels × {c} components overflow")))?;
    if c == 1 {
        decode_chunks(reader, dtype, big_endian, elements, c, path, |v| {
            out.extend_from_slice(v)
        })?;
    } else if !components.planar {
        decode_chunks(reader, dtype, big_endian, elements, c, path, |v| {
            out.extend(v.chunks_exact(c).map(|vector| match pick {
                Component::Index(n) => vector[n as usize],
                Component::Magnitude => vector.iter().map(|x| x * x).sum::<f32>().sqrt(),
            }))
        })?;
    } else {
        // Planes one after another: accumulate into `out` as they stream past.
        out.resize(voxels as usize, 0.0);
        let plane_len = voxels as usize;
        let mut at = 0usize;
        decode_chunks(reader, dtype, big_endian, elements, 1, path, |mut v| {
            // A chunk may straddle two planes.
            while !v.is_empty() {
                let (plane, start) = (at / plane_len, at % plane_len);
                let n = v.len().min(plane_len - start);
                let (here, rest) = v.split_at(n);
                let target = &mut out[start..start + n];
                match pick {
                    Component::Index(i) if i as usize == plane => target.copy_from_slice(here),
                    Component::Index(_) => {}
                    Component::Magnitude => {
                        for (t, x) in target.iter_mut().zip(here) {
                            *t += x * x;
                        }
                    }
                }
                at += n;
                v = rest;
            }
        })?;
        if pick == Component::Magnitude {
            out.iter_mut().for_each(|t| *t = t.sqrt());
        }
    }
    Ok(out)
}

/// Applies the NaN policy, turns the grid to LPS and checks the result.
pub(crate) fn finish(path: &Path, decoded: Decoded, options: &ReadOptions) -> Result<Volume> {
    let in_path = |e: Error| match e {
        Error::InvalidVolume(m) => Error::volume(path, m),
        other => other,
    };
    let Decoded {
        placement,
        directions,
        dtype,
        components,
        mut data,
        mut files,
    } = decoded;
    let non_finite = map_non_finite(&mut data, options.nan).map_err(in_path)?;
    let orientation = directions
        .map(|(d, anatomical)| {
            Orientation::from_directions(d).map(|o| Orientation { anatomical, ..o })
        })
        .transpose()
        .map_err(in_path)?;
    let mut volume = place(data, placement, dtype, orientation).map_err(in_path)?;
    volume.components = components;
    volume.non_finite = non_finite;
    files.dedup();
    volume.files = files;
    Ok(volume)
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

    #[test]
    fn components_interleaved_and_planar() {
        // Two voxels of (3, 4): magnitudes 5.
        let interleaved: Vec<u8> = [3f32, 4., 6., 8.]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let planar: Vec<u8> = [3f32, 6., 4., 8.]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let path = Path::new("t");
        for (bytes, is_planar) in [(interleaved, false), (planar, true)] {
            let comps = Components {
                count: 2,
                planar: is_planar,
            };
            let read = |pick| {
                decode_voxels(&mut &bytes[..], (DType::F32, false), 2, comps, pick, path)
                    .unwrap_or_default()
            };
            assert_eq!(
                read(Component::Magnitude),
                [5.0, 10.0],
                "planar {is_planar}"
            );
            assert_eq!(read(Component::Index(1)), [4.0, 8.0], "planar {is_planar}");
            assert!(decode_voxels(
                &mut &bytes[..],
                (DType::F32, false),
                2,
                comps,
                Component::Index(2),
                path
            )
            .is_err());
        }
    }
}
