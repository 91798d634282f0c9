//! The pixels of a DICOM series: each file read once (bounded by what its
//! frames need), its Pixel Data found by walking its elements, frames
//! decoded, rescaled and put in slice order.

use std::path::Path;

use super::header::Header;
use super::{walk, Slice};
use crate::error::{Error, Result};

/// Bytes a DICOM file may hold beyond its pixels (header, trailing
/// elements) before it is refused rather than read.
const MAX_NON_PIXEL_BYTES: u64 = 256 << 20;

/// The slices' values, rescaled, in order; each file read once.
pub(super) fn pixels(series: &[&Header], slices: &[Slice], voxels: u64) -> Result<Vec<f32>> {
    let first = series[0];
    let frame = first.rows as usize * first.columns as usize;
    let mut data = Vec::new();
    data.try_reserve_exact(voxels as usize)
        .map_err(|_| Error::volume(&first.file, "cannot allocate the series in host memory"))?;
    data.resize(voxels as usize, 0.0);
    for h in series {
        let need = h.frame_bytes() * h.positions.len() as u64;
        let bytes = file_bytes(&h.file, need)?;
        let pixels = pixel_data(&h.file, &bytes, h.explicit_vr, need)?;
        let mut values = Vec::with_capacity(frame);
        for (slot, s) in slices
            .iter()
            .enumerate()
            .filter(|(_, s)| std::ptr::eq(s.header, *h))
        {
            let at = s.frame * h.frame_bytes() as usize;
            values.clear();
            h.dtype.decode(
                &pixels[at..at + h.frame_bytes() as usize],
                false,
                &mut values,
            );
            let (slope, intercept) = h.rescale;
            let target = &mut data[slot * frame..(slot + 1) * frame];
            for (t, v) in target.iter_mut().zip(&values) {
                *t = (*v as f64 * slope + intercept) as f32;
            }
        }
    }
    Ok(data)
}

/// A whole file, refused when it holds far more than its pixels need.
fn file_bytes(path: &Path, need: u64) -> Result<Vec<u8>> {
    let file = crate::input::open_regular(path)?;
    let size = file.metadata().map_or(0, |m| m.len());
    if size > need.saturating_add(MAX_NON_PIXEL_BYTES) {
        return Err(Error::volume(
            path,
            format!(
                "the file holds {size} bytes, {} more than its {need} bytes of pixels",
                size - need
            ),
        ));
    }
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(&mut std::io::Read::take(file, size), &mut bytes)
        .map_err(|e| Error::volume(path, crate::output::io_message(&e)))?;
    Ok(bytes)
}
/// The pixels of a whole file's `bytes`: its top-level Pixel Data, found
/// by walking the elements, holding at least `need` bytes within the file.
fn pixel_data<'a>(path: &Path, bytes: &'a [u8], explicit_vr: bool, need: u64) -> Result<&'a [u8]> {
    let refuse = |why: String| Error::volume(path, format!("DICOM {why}"));
    let found = walk::pixel_data(bytes, explicit_vr).map_err(refuse)?;
    let Some(walk::Value { start, len }) = found else {
        return Err(refuse("Pixel Data not found".into()));
    };
    let left = bytes.len() - start;
    if len > left as u64 {
        return Err(refuse(format!(
            "Pixel Data declares {len} bytes, the file holds {left} after it"
        )));
    }
    if len < need {
        return Err(refuse(format!(
            "Pixel Data holds {len} bytes, the header's frames need {need}"
        )));
    }
    Ok(&bytes[start..start + len as usize])
}
