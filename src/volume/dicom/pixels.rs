//! The pixels of a DICOM series: of each file, the bytes its frames need,
//! read where the walk of its header found the Pixel Data; frames decoded,
//! rescaled and put in slice order.

use std::io::{Read, Seek, SeekFrom};

use super::header::Header;
use super::walk::Pixels;
use super::Slice;
use crate::error::{Error, Result};
use crate::volume::raw::DType;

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
        let pixels = pixel_bytes(h, need)?;
        let mut values = Vec::with_capacity(frame);
        // Bits Stored below the cell: (bits, signed), applied with the rescale.
        let cell = h.dtype.bytes() as u32 * 8;
        let signed = matches!(h.dtype, DType::I8 | DType::I16);
        let masked = (h.bits_stored < cell).then_some((h.bits_stored, signed));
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
            for (t, &v) in target.iter_mut().zip(&values) {
                let v = masked.map_or(v, |(bits, signed)| stored_value(v, bits, signed));
                *t = (v as f64 * slope + intercept) as f32;
            }
        }
    }
    Ok(data)
}

/// A pixel decoded from its whole cell, as its low `bits` hold it: the
/// bits above masked off, the sign extended from bit `bits − 1` where the
/// pixels are signed (cells of 8 and 16 bits: exact in f32).
fn stored_value(cell: f32, bits: u32, signed: bool) -> f32 {
    let raw = (cell as i64 as u64) & ((1 << bits) - 1);
    let negative = signed && raw >> (bits - 1) == 1;
    let value = raw as i64 - if negative { 1 << bits } else { 0 };
    value as f32
}

/// The bytes of `need` of a file's Pixel Data, read at its offset; refused
/// when the walk found none, or one the file or the frames contradict.
fn pixel_bytes(h: &Header, need: u64) -> Result<Vec<u8>> {
    let refuse = |why: String| Error::volume(&h.file, format!("DICOM {why}"));
    let Some(Pixels { start, len }) = h.pixels else {
        return Err(refuse("Pixel Data not found".into()));
    };
    let len = len.ok_or_else(|| refuse("Pixel Data is encapsulated (compressed)".into()))?;
    let mut file = crate::input::open_regular(&h.file)?;
    let size = file.metadata().map_or(0, |m| m.len());
    let left = size.saturating_sub(start);
    if len > left {
        return Err(refuse(format!(
            "Pixel Data declares {len} bytes, the file holds {left} after it"
        )));
    }
    if len < need {
        return Err(refuse(format!(
            "Pixel Data holds {len} bytes, the header's frames need {need}"
        )));
    }
    let mut bytes = vec![0; need as usize];
    file.seek(SeekFrom::Start(start))
        .and_then(|_| file.read_exact(&mut bytes))
        .map_err(|e| Error::volume(&h.file, crate::output::io_message(&e)))?;
    Ok(bytes)
}
