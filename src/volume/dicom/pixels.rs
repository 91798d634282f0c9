//! The pixels of a DICOM series: each file read once (bounded by what its
//! frames need), its Pixel Data found by scanning, frames decoded, rescaled
//! and put in slice order.

use std::path::Path;

use super::header::Header;
use super::Slice;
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
/// The Pixel Data of a whole file's `bytes`: the last (7FE0,0010) element
/// header (in the file's VR encoding) whose length is `need` (or one more,
/// padded to even), else the last that covers `need` bytes, and fits the
/// file. Found by scanning rather than parsing, so that a length
/// the file cannot hold is never allocated, and elements after the pixels
/// that dicom-rs cannot parse (seen in the shared MR series) do no harm;
/// the last, so that an icon's pixels inside a sequence are not taken.
fn pixel_data<'a>(path: &Path, bytes: &'a [u8], explicit_vr: bool, need: u64) -> Result<&'a [u8]> {
    const TAG: [u8; 4] = [0xE0, 0x7F, 0x10, 0x00];
    let header = if explicit_vr { 12 } else { 8 };
    let length_at = |i: usize| -> Option<u64> {
        let h = bytes.get(i..i + header)?;
        if explicit_vr && !(matches!(&h[4..6], b"OB" | b"OW") && h[6..8] == [0, 0]) {
            return None;
        }
        let l = &h[header - 4..];
        Some(u32::from_le_bytes([l[0], l[1], l[2], l[3]]) as u64)
    };
    let candidates = (0..bytes.len().saturating_sub(header))
        .rev()
        .filter(|&i| bytes[i..i + 4] == TAG)
        .filter_map(|i| Some((i + header, length_at(i)?)));
    let candidates: Vec<(usize, u64)> = candidates.collect();
    let fits =
        |&&(start, len): &&(usize, u64)| len >= need && start as u64 + len <= bytes.len() as u64;
    // The exact length (even-padded) first: bytes inside the pixels that
    // look like an element header rarely declare exactly that. Before it,
    // one that ends the data set: tags ascend, so the top-level Pixel Data
    // is last but for trailing signatures (FFFA,FFFA) or padding (FFFC,FFFC).
    let exact = |&&(_, len): &&(usize, u64)| len <= need + 1;
    let ends = |&&(start, len): &&(usize, u64)| {
        let end = start as u64 + len;
        let next = bytes.get(end as usize..).and_then(|b| b.get(..4));
        end == bytes.len() as u64
            || matches!(
                next,
                Some([0xFA, 0xFF, 0xFA, 0xFF] | [0xFC, 0xFF, 0xFC, 0xFF])
            )
    };
    let mut found = candidates.iter().filter(fits);
    let ending = found.clone().filter(exact).find(ends);
    if let Some(&(start, len)) = ending
        .or_else(|| found.clone().find(exact))
        .or_else(|| found.next())
    {
        return Ok(&bytes[start..start + len as usize]);
    }
    let declared = candidates.first().copied();
    Err(Error::volume(
        path,
        match declared {
            Some((start, len)) if start as u64 + len > bytes.len() as u64 => format!(
                "DICOM Pixel Data declares {len} bytes, the file holds {} after it",
                bytes.len() - start
            ),
            Some((_, len)) => {
                format!("DICOM Pixel Data holds {len} bytes, the header's frames need {need}")
            }
            None => "DICOM Pixel Data not found".to_string(),
        },
    ))
}
