//! DICOM through dicom-rs: a folder of single-frame slices (one series,
//! sorted by Image Position Patient along the slice normal, spacing from
//! the positions) or one enhanced multi-frame file; Rescale Slope/Intercept
//! applied (CT → HU). Native (uncompressed) little-endian transfer syntaxes.
//!
//! Headers first (every file read up to its Pixel Data and checked, the
//! series chosen, the size admitted), then the pixels.

mod header;

use std::path::{Path, PathBuf};

use glam::DVec3;

use self::header::Header;
use super::load::{admit, finish, Decoded, ReadOptions};
use super::orientation::Placement;
use super::Volume;
use crate::error::{Error, Result};

/// One frame of the series: where it sits, and where its pixels are.
struct Slice<'a> {
    position: DVec3,
    header: &'a Header,
    frame: usize,
}

/// Reads a series folder or a single file.
pub(crate) fn read(path: &Path, options: &ReadOptions) -> Result<Volume> {
    let (headers, mut warnings) = headers(path)?;
    let series = choose_series(path, &headers, options.series.as_deref())?;
    let first = series[0];
    for h in &series[1..] {
        consistent(first, h)?;
    }
    let slices = order(path, &series)?;
    let z_spacing = z_spacing(first, &slices);
    let dims = [first.columns, first.rows, slices.len() as u32];
    let voxels = admit(dims, options, path)?;
    let pixel_spacing = first.pixel_spacing.unwrap_or_else(|| {
        warnings.push(format!(
            "{}: DICOM gives no Pixel Spacing; assuming 1 × 1 mm",
            first.file.display()
        ));
        (1.0, 1.0)
    });
    let (row, column) = first.orientation.unwrap_or_else(|| {
        warnings.push(format!(
            "{}: DICOM gives no Image Orientation Patient; assuming axial (1\\0\\0\\0\\1\\0)",
            first.file.display()
        ));
        (DVec3::X, DVec3::Y)
    });
    let data = pixels(&slices, voxels)?;
    let decoded = Decoded {
        placement: Placement {
            dims,
            spacing: [pixel_spacing.0, pixel_spacing.1, z_spacing],
            origin: slices[0].position.to_array(),
        },
        directions: Some(([row, column, first.normal()].map(|d| d.to_array()), true)),
        dtype: first.dtype,
        components: 1,
        data,
        files: series.iter().map(|h| h.file.clone()).collect(),
    };
    let mut volume = finish(path, decoded, options)?;
    volume.warnings = warnings;
    Ok(volume)
}

/// Every DICOM file's header: the file itself, or a folder's files less
/// those that are not DICOM (counted in a warning).
fn headers(path: &Path) -> Result<(Vec<Header>, Vec<String>)> {
    if !path.is_dir() {
        drop(crate::input::open_regular(path)?); // a FIFO would block dicom-rs
        return Ok((vec![header::read(path)?], Vec::new()));
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| Error::volume(path, crate::output::io_message(&e)))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    let mut skipped = Vec::new();
    let mut headers = Vec::new();
    for file in files {
        let mut start = [0u8; 132];
        let dicom = crate::input::open_regular(&file)
            .and_then(|mut f| {
                std::io::Read::read_exact(&mut f, &mut start)
                    .map_err(|e| Error::volume(&file, crate::output::io_message(&e)))
            })
            .is_ok_and(|()| header::is_dicom(&start));
        match dicom {
            true => headers.push(header::read(&file)?),
            false => skipped.push(file),
        }
    }
    if headers.is_empty() {
        return Err(Error::volume(path, "no DICOM files in this folder"));
    }
    let warnings = match skipped.as_slice() {
        [] => Vec::new(),
        [one] => vec![format!("skipped {}: not a DICOM file", one.display())],
        [one, rest @ ..] => vec![format!(
            "skipped {} files that are not DICOM ({} and {} more)",
            rest.len() + 1,
            one.display(),
            rest.len()
        )],
    };
    Ok((headers, warnings))
}

/// The files of one series: the only one, or the one `choice` names (a
/// Series Instance UID, or its number in the list the error prints).
fn choose_series<'a>(
    path: &Path,
    headers: &'a [Header],
    choice: Option<&str>,
) -> Result<Vec<&'a Header>> {
    let mut uids: Vec<&str> = headers.iter().map(|h| h.series.as_str()).collect();
    uids.sort();
    uids.dedup();
    let pick = match choice {
        None if uids.len() == 1 => uids[0],
        None => {
            return Err(Error::volume(
                path,
                format!(
                    "holds {} series; choose one with --series N or UID: {}",
                    uids.len(),
                    list(headers, &uids)
                ),
            ))
        }
        Some(n) if n.bytes().all(|b| b.is_ascii_digit()) => {
            match n
                .parse::<usize>()
                .ok()
                .and_then(|i| uids.get(i.checked_sub(1)?))
            {
                Some(uid) => uid,
                None => {
                    return Err(Error::volume(
                        path,
                        format!(
                            "--series {n}: the folder holds series 1 to {}: {}",
                            uids.len(),
                            list(headers, &uids)
                        ),
                    ))
                }
            }
        }
        Some(uid) => match uids.iter().find(|u| **u == uid) {
            Some(u) => u,
            None => {
                return Err(Error::volume(
                    path,
                    format!(
                        "--series {uid}: no such Series Instance UID here: {}",
                        list(headers, &uids)
                    ),
                ))
            }
        },
    };
    Ok(headers.iter().filter(|h| h.series == pick).collect())
}

/// "1: UID 'description' (N files); 2: …" on one line.
fn list(headers: &[Header], uids: &[&str]) -> String {
    let entry = |(i, uid): (usize, &&str)| {
        let files: Vec<&Header> = headers.iter().filter(|h| h.series == **uid).collect();
        let uid = if uid.is_empty() { "(no UID)" } else { uid };
        format!(
            "{}: {uid} '{}' ({} files)",
            i + 1,
            files[0].description,
            files.len()
        )
    };
    uids.iter()
        .enumerate()
        .map(entry)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Refuses a slice whose size, type, spacing or orientation differs from
/// the series' first.
fn consistent(first: &Header, h: &Header) -> Result<()> {
    let differs = |what: &str| {
        Err(Error::volume(
            &h.file,
            format!(
                "{what} differs from the rest of the series ({})",
                first.file.display()
            ),
        ))
    };
    if (first.rows, first.columns, first.dtype) != (h.rows, h.columns, h.dtype) {
        return differs("slice size or type");
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-4 * a.abs().max(b.abs()).max(1.0);
    match (first.pixel_spacing, h.pixel_spacing) {
        (Some(a), Some(b)) if close(a.0, b.0) && close(a.1, b.1) => {}
        (None, None) => {}
        _ => return differs("Pixel Spacing"),
    }
    let same = |a: DVec3, b: DVec3| (a - b).length() <= 1e-4;
    match (first.orientation, h.orientation) {
        (Some(a), Some(b)) if same(a.0, b.0) && same(a.1, b.1) => Ok(()),
        (None, None) => Ok(()),
        _ => differs("Image Orientation Patient"),
    }
}

/// Every frame of the series in order along the slice normal. Frames of
/// one file with no positions sit one slice thickness apart; a series of
/// several files needs every position (to order them).
fn order<'a>(path: &Path, series: &[&'a Header]) -> Result<Vec<Slice<'a>>> {
    let normal = series[0].normal();
    let mut slices = Vec::new();
    for h in series {
        for (frame, position) in h.positions.iter().enumerate() {
            let position = match (position, series.len()) {
                (Some(p), _) => *p,
                (None, 1) => normal * frame as f64 * h.thickness.unwrap_or(1.0),
                (None, n) => {
                    return Err(Error::volume(
                        &h.file,
                        format!("DICOM lacks Image Position Patient, which orders the {n} files of the series"),
                    ))
                }
            };
            slices.push(Slice {
                position,
                header: h,
                frame,
            });
        }
    }
    let depth = |s: &Slice| s.position.dot(normal);
    slices.sort_by(|a, b| depth(a).total_cmp(&depth(b)));
    if let Some(w) = slices
        .windows(2)
        .find(|w| depth(&w[1]) - depth(&w[0]) <= 1e-6)
    {
        return Err(Error::volume(
            path,
            format!(
                "{} and {} share a slice position: two series in one folder?",
                w[0].header.file.display(),
                w[1].header.file.display()
            ),
        ));
    }
    Ok(slices)
}

/// The mean gap along the normal (first to last over n − 1), or the slice
/// thickness for a single slice.
fn z_spacing(first: &Header, slices: &[Slice]) -> f64 {
    let depth = |s: &Slice| s.position.dot(first.normal());
    match (slices.first(), slices.last()) {
        (Some(a), Some(b)) if slices.len() > 1 => (depth(b) - depth(a)) / (slices.len() - 1) as f64,
        _ => first.thickness.unwrap_or(1.0),
    }
}

/// The slices' values, rescaled, in order; each file read once.
fn pixels(slices: &[Slice], voxels: u64) -> Result<Vec<f32>> {
    let mut data = Vec::new();
    data.try_reserve_exact(voxels as usize).map_err(|_| {
        Error::volume(
            &slices[0].header.file,
            "cannot allocate the series in host memory",
        )
    })?;
    let mut cache: Option<(&Path, Vec<u8>)> = None;
    for s in slices {
        let h = s.header;
        if cache.as_ref().is_none_or(|(f, _)| *f != h.file.as_path()) {
            cache = Some((&h.file, file_bytes(&h.file)?));
        }
        let bytes = cache.as_ref().map_or(&[][..], |(_, b)| b.as_slice());
        let need = h.frame_bytes() * h.positions.len() as u64;
        let pixels = pixel_data(&h.file, bytes, h.explicit_vr, need)?;
        let at = s.frame * h.frame_bytes() as usize;
        let start = data.len();
        h.dtype
            .decode(&pixels[at..at + h.frame_bytes() as usize], false, &mut data);
        let (slope, intercept) = h.rescale;
        if (slope, intercept) != (1.0, 0.0) {
            for v in &mut data[start..] {
                *v = (*v as f64 * slope + intercept) as f32;
            }
        }
    }
    Ok(data)
}

fn file_bytes(path: &Path) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(&mut crate::input::open_regular(path)?, &mut bytes)
        .map_err(|e| Error::volume(path, crate::output::io_message(&e)))?;
    Ok(bytes)
}

/// The Pixel Data of a whole file's `bytes`: the last (7FE0,0010) element
/// header (in the file's VR encoding) whose length covers `need` bytes and
/// fits the file. Found by scanning rather than parsing, so that a length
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
    let mut declared = None;
    for (start, len) in candidates {
        if len >= need && start as u64 + len <= bytes.len() as u64 {
            return Ok(&bytes[start..start + len as usize]);
        }
        declared.get_or_insert((start, len));
    }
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
