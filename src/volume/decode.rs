//! Bytes to f32 voxels: an element type decoded chunk by chunk (no
//! whole-volume byte buffer), the component a vector volume keeps,
//! compressed streams read to their end so their checksums are checked,
//! and the bound on what deflate can expand to.

use std::io::Read;
use std::path::Path;

use super::load::Component;
use super::raw::DType;
use crate::error::{Error, Result};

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

/// How stored elements become values: their type and byte order, and a
/// linear scale (NIfTI's `scl_slope`, `scl_inter`) applied to each element
/// before a vector's magnitude is taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Stored {
    pub dtype: DType,
    pub big_endian: bool,
    pub scale: Option<(f32, f32)>,
}

impl From<(DType, bool)> for Stored {
    /// Unscaled.
    fn from((dtype, big_endian): (DType, bool)) -> Stored {
        Stored {
            dtype,
            big_endian,
            scale: None,
        }
    }
}

/// Decodes `voxels` voxels of `components` from `reader`, keeping the one
/// component (or the magnitude) `pick` asks for; never holds the other
/// components' values beyond one chunk.
pub(crate) fn decode_voxels(
    reader: &mut dyn Read,
    stored: impl Into<Stored>,
    voxels: u64,
    components: Components,
    pick: Component,
    path: &Path,
) -> Result<Vec<f32>> {
    let Stored {
        dtype,
        big_endian,
        scale,
    } = stored.into();
    let scaled = |x: f32| scale.map_or(x, |(slope, inter)| x * slope + inter);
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
        decode_chunks(reader, dtype, big_endian, 0..elements, c, path, |v| {
            match scale {
                // The common case stays a copy: no per-value closure.
                None => out.extend_from_slice(v),
                Some(_) => out.extend(v.iter().map(|&x| scaled(x))),
            }
        })?;
    } else if !components.planar {
        decode_chunks(reader, dtype, big_endian, 0..elements, c, path, |v| {
            out.extend(v.chunks_exact(c).map(|vector| {
                match pick {
                    Component::Index(n) => scaled(vector[n as usize]),
                    Component::Magnitude => vector
                        .iter()
                        .map(|&x| scaled(x).powi(2))
                        .sum::<f32>()
                        .sqrt(),
                }
            }))
        })?;
    } else {
        // Planes one after another: accumulate into `out` as they stream past.
        out.resize(voxels as usize, 0.0);
        let plane_len = voxels as usize;
        let mut at = 0usize;
        decode_chunks(reader, dtype, big_endian, 0..elements, 1, path, |mut v| {
            // A chunk may straddle two planes.
            while !v.is_empty() {
                let (plane, start) = (at / plane_len, at % plane_len);
                let n = v.len().min(plane_len - start);
                let (here, rest) = v.split_at(n);
                let target = &mut out[start..start + n];
                match pick {
                    Component::Index(i) if i as usize == plane => {
                        for (t, &x) in target.iter_mut().zip(here) {
                            *t = scaled(x);
                        }
                    }
                    Component::Index(_) => {}
                    Component::Magnitude => {
                        for (t, &x) in target.iter_mut().zip(here) {
                            *t += scaled(x).powi(2);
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

/// Deflate (gzip, zlib) expands data at most ~1032-fold: a header promising
/// more than that from the bytes at hand is refused before any allocation.
pub(crate) fn check_compressed_fits(path: &Path, decoded: u64, compressed: u64) -> Result<()> {
    if decoded > compressed.saturating_mul(1032) {
        return Err(Error::volume(
            path,
            format!("header promises {decoded} bytes of voxels, more than {compressed} compressed bytes can hold"),
        ));
    }
    Ok(())
}

/// Decodes the elements `elements` (their indices in the file; `reader` is
/// at the first) from `reader` in chunks (a multiple of `group` elements
/// each), handing each chunk's values to `each`; no whole-volume byte
/// buffer is ever held. Messages name elements by their index in the file.
pub(crate) fn decode_chunks(
    reader: &mut dyn Read,
    dtype: DType,
    big_endian: bool,
    elements: std::ops::Range<u64>,
    group: usize,
    path: &Path,
    mut each: impl FnMut(&[f32]),
) -> Result<()> {
    let chunk = group.max(1) << 18;
    let elem = dtype.bytes();
    let mut buf = vec![0u8; chunk * elem];
    let mut values = Vec::with_capacity(chunk);
    let mut at = elements.start;
    while at < elements.end {
        let n = (elements.end - at).min(chunk as u64) as usize;
        let bytes = &mut buf[..n * elem];
        reader.read_exact(bytes).map_err(|e| {
            let end = elements.end;
            Error::volume(
                path,
                format!("data ends early: {e} after {at} of {end} elements"),
            )
        })?;
        values.clear();
        dtype.decode(bytes, big_endian, &mut values);
        if dtype == DType::F64 {
            beyond_f32(bytes, big_endian, &values, at, path)?;
        }
        each(&values);
        at += n as u64;
    }
    Ok(())
}

/// Refuses a finite f64 that became ±Inf as f32 (|v| > 3.4e38), so it is
/// not counted with the file's own NaN/Inf voxels.
fn beyond_f32(
    bytes: &[u8],
    big_endian: bool,
    values: &[f32],
    first: u64,
    path: &Path,
) -> Result<()> {
    let original = |i: usize| {
        let a: [u8; 8] = bytes[8 * i..8 * i + 8].try_into().unwrap_or([0; 8]);
        if big_endian {
            f64::from_be_bytes(a)
        } else {
            f64::from_le_bytes(a)
        }
    };
    let overflow = (0..values.len()).find(|&i| values[i].is_infinite() && original(i).is_finite());
    match overflow {
        None => Ok(()),
        Some(i) => Err(Error::volume(
            path,
            format!(
                "element {} is {:e}, beyond the 32-bit float range voxray renders in (±3.4e38)",
                first + i as u64,
                original(i)
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// Deflate expands at most ~1032-fold: more from fewer bytes is refused
    /// by the guard itself (naming both sizes), not by a failed allocation.
    #[test]
    fn compressed_sizes_are_guarded() {
        let path = Path::new("v.nrrd");
        assert!(check_compressed_fits(path, 1032 * 20, 20).is_ok());
        let err = check_compressed_fits(path, 1032 * 20 + 1, 20)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            err.contains("promises 20641 bytes") && err.contains("than 20 compressed"),
            "{err}"
        );
    }
}
