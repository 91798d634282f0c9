//! DICOM through dicom-rs: a folder of single-frame slices (sorted by Image
//! Position Patient along the slice normal, spacing from the positions) or
//! one enhanced multi-frame file; Rescale Slope/Intercept applied (CT → HU).
//! Native (uncompressed) little-endian transfer syntaxes; others get a clear error.

use std::path::{Path, PathBuf};

use dicom_dictionary_std::tags;
use dicom_object::mem::InMemDicomObject;
use dicom_object::{open_file, OpenFileOptions, Tag};
use glam::DVec3;

use super::load::{finish, Decoded, ReadOptions};
use super::orientation::Placement;
use super::raw::DType;
use super::{voxel_count, Volume};
use crate::error::{Error, Result};

const NATIVE: [&str; 2] = ["1.2.840.10008.1.2", "1.2.840.10008.1.2.1"];

/// One decoded frame: where it sits and its values.
struct Slice {
    position: DVec3,
    values: Vec<f32>,
}

struct Geometry {
    rows: u32,
    columns: u32,
    dtype: DType,
    /// (column spacing = x, row spacing = y)
    pixel_spacing: (f64, f64),
    /// Image Orientation Patient: the direction of a row (x) and a column (y).
    row: DVec3,
    column: DVec3,
    normal: DVec3,
    thickness: Option<f64>,
}

fn find(obj: &InMemDicomObject, tag: Tag) -> Option<&dicom_object::mem::InMemElement> {
    obj.element_opt(tag).ok().flatten()
}

fn floats(obj: &InMemDicomObject, tag: Tag) -> Option<Vec<f64>> {
    find(obj, tag).and_then(|e| e.to_multi_float64().ok())
}

/// The first item of sequence `seq`, then of `inner` inside it.
fn nested(obj: &InMemDicomObject, seq: Tag, inner: Tag) -> Option<&InMemDicomObject> {
    let outer = find(obj, seq)?.items()?.first()?;
    find(outer, inner)?.items()?.first()
}

fn geometry(path: &Path, obj: &InMemDicomObject) -> Result<Geometry> {
    let int = |tag: Tag, name: &str| -> Result<u32> {
        find(obj, tag)
            .and_then(|e| e.to_int::<u32>().ok())
            .ok_or_else(|| Error::volume(path, format!("DICOM lacks {name}")))
    };
    let rows = int(tags::ROWS, "Rows")?;
    let columns = int(tags::COLUMNS, "Columns")?;
    let samples = find(obj, tags::SAMPLES_PER_PIXEL)
        .and_then(|e| e.to_int::<u32>().ok())
        .unwrap_or(1);
    if samples != 1 {
        return Err(Error::volume(
            path,
            format!("DICOM with {samples} samples per pixel: voxray reads grey images"),
        ));
    }
    let bits = int(tags::BITS_ALLOCATED, "Bits Allocated")?;
    let signed =
        find(obj, tags::PIXEL_REPRESENTATION).and_then(|e| e.to_int::<u32>().ok()) == Some(1);
    let dtype = match (bits, signed) {
        (8, false) => DType::U8,
        (8, true) => DType::I8,
        (16, false) => DType::U16,
        (16, true) => DType::I16,
        (32, false) => DType::U32,
        (32, true) => DType::I32,
        _ => {
            return Err(Error::volume(
                path,
                format!("DICOM Bits Allocated {bits} is not supported"),
            ))
        }
    };
    // Enhanced multi-frame files keep spacing and orientation in the shared groups.
    let shared = |inner: Tag| nested(obj, tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE, inner);
    let pixel_spacing = floats(obj, tags::PIXEL_SPACING)
        .or_else(|| {
            shared(tags::PIXEL_MEASURES_SEQUENCE).and_then(|m| floats(m, tags::PIXEL_SPACING))
        })
        .filter(|v| v.len() == 2 && v.iter().all(|s| *s > 0.0))
        .map_or((1.0, 1.0), |v| (v[1], v[0]));
    let orientation = floats(obj, tags::IMAGE_ORIENTATION_PATIENT)
        .or_else(|| {
            shared(tags::PLANE_ORIENTATION_SEQUENCE)
                .and_then(|m| floats(m, tags::IMAGE_ORIENTATION_PATIENT))
        })
        .filter(|v| v.len() == 6)
        .unwrap_or_else(|| vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let row = DVec3::new(orientation[0], orientation[1], orientation[2]);
    let column = DVec3::new(orientation[3], orientation[4], orientation[5]);
    let normal = row.cross(column).normalize_or(DVec3::Z);
    let thickness = floats(obj, tags::SPACING_BETWEEN_SLICES)
        .or_else(|| floats(obj, tags::SLICE_THICKNESS))
        .or_else(|| {
            shared(tags::PIXEL_MEASURES_SEQUENCE).and_then(|m| floats(m, tags::SLICE_THICKNESS))
        })
        .and_then(|v| v.first().copied())
        .filter(|t| *t > 0.0);
    Ok(Geometry {
        rows,
        columns,
        dtype,
        pixel_spacing,
        row,
        column,
        normal,
        thickness,
    })
}

/// Pixel Data found by its tag in the file's bytes, for files whose trailing
/// elements dicom-rs cannot parse (seen in the shared MR series: 332 bytes
/// after the pixels). The last (7FE0,0010) whose length fits the file wins.
fn pixel_data_by_scan(path: &Path, explicit_vr: bool) -> Result<Vec<u8>> {
    let bytes =
        std::fs::read(path).map_err(|e| Error::volume(path, crate::output::io_message(&e)))?;
    let tag = [0xE0, 0x7F, 0x10, 0x00];
    let header = if explicit_vr { 12 } else { 8 };
    let found = (0..bytes.len().saturating_sub(header)).rev().find_map(|i| {
        if bytes[i..i + 4] != tag {
            return None;
        }
        let at = i + header - 4;
        let len =
            u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]) as usize;
        (len != u32::MAX as usize && i + header + len <= bytes.len()).then_some((i + header, len))
    });
    let (start, len) = found.ok_or_else(|| Error::volume(path, "DICOM Pixel Data not found"))?;
    Ok(bytes[start..start + len].to_vec())
}

/// The frames of one file, values rescaled.
fn frames(path: &Path) -> Result<(Geometry, Vec<Slice>)> {
    drop(crate::input::open_regular(path)?); // a FIFO would block dicom-rs
    let whole = open_file(path);
    let (obj, scanned) = match whole {
        Ok(obj) => (obj, None),
        Err(first) => {
            // Parse up to the pixels, then take them from the bytes.
            let obj = OpenFileOptions::new()
                .read_until(tags::PIXEL_DATA)
                .open_file(path)
                .map_err(|_| Error::volume(path, format!("not a readable DICOM file: {first}")))?;
            let explicit = obj.meta().transfer_syntax().trim_end_matches('\0') != NATIVE[0];
            let pixels = pixel_data_by_scan(path, explicit)?;
            (obj, Some(pixels))
        }
    };
    let syntax = obj
        .meta()
        .transfer_syntax()
        .trim_end_matches('\0')
        .to_string();
    if !NATIVE.contains(&syntax.as_str()) {
        return Err(Error::volume(
            path,
            format!("DICOM transfer syntax {syntax} (compressed or big-endian) is not supported; native little-endian only"),
        ));
    }
    let g = geometry(path, &obj)?;
    let frames = find(&obj, tags::NUMBER_OF_FRAMES)
        .and_then(|e| e.to_int::<u32>().ok())
        .unwrap_or(1)
        .max(1);
    let slope = floats(&obj, tags::RESCALE_SLOPE)
        .and_then(|v| v.first().copied())
        .unwrap_or(1.0);
    let intercept = floats(&obj, tags::RESCALE_INTERCEPT)
        .and_then(|v| v.first().copied())
        .unwrap_or(0.0);
    let pixels: std::borrow::Cow<[u8]> = match scanned {
        Some(bytes) => bytes.into(),
        None => find(&obj, tags::PIXEL_DATA)
            .ok_or_else(|| Error::volume(path, "DICOM has no Pixel Data"))?
            .to_bytes()
            .map_err(|e| Error::volume(path, format!("DICOM Pixel Data: {e}")))?,
    };
    let frame_bytes = (g.rows * g.columns) as usize * g.dtype.bytes();
    if pixels.len() < frame_bytes * frames as usize {
        return Err(Error::volume(
            path,
            format!(
                "{} bytes of Pixel Data, {frames} frame(s) of {}×{} need {}",
                pixels.len(),
                g.columns,
                g.rows,
                frame_bytes * frames as usize
            ),
        ));
    }
    let per_frame = find(&obj, tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE).and_then(|e| e.items());
    let base = floats(&obj, tags::IMAGE_POSITION_PATIENT);
    let mut slices = Vec::with_capacity(frames as usize);
    for f in 0..frames as usize {
        let position = per_frame
            .and_then(|items| items.get(f))
            .and_then(|item| find(item, tags::PLANE_POSITION_SEQUENCE)?.items()?.first())
            .and_then(|p| floats(p, tags::IMAGE_POSITION_PATIENT))
            .or_else(|| base.clone())
            .filter(|v| v.len() == 3)
            .map(|v| DVec3::new(v[0], v[1], v[2]))
            // No positions: frames one thickness apart along the normal.
            .unwrap_or(g.normal * f as f64 * g.thickness.unwrap_or(1.0));
        let mut values = Vec::with_capacity(frame_bytes / g.dtype.bytes());
        g.dtype.decode(
            &pixels[f * frame_bytes..(f + 1) * frame_bytes],
            false,
            &mut values,
        );
        if slope != 1.0 || intercept != 0.0 {
            for v in &mut values {
                *v = (*v as f64 * slope + intercept) as f32;
            }
        }
        slices.push(Slice { position, values });
    }
    Ok((g, slices))
}

/// Reads a series folder (every DICOM file in it) or a single file.
pub(crate) fn read(path: &Path, options: &ReadOptions) -> Result<Volume> {
    let files: Vec<PathBuf> = if path.is_dir() {
        let mut v: Vec<PathBuf> = std::fs::read_dir(path)
            .map_err(|e| Error::volume(path, crate::output::io_message(&e)))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file())
            .collect();
        v.sort();
        v
    } else {
        vec![path.to_path_buf()]
    };
    if files.is_empty() {
        return Err(Error::volume(path, "no DICOM files in this folder"));
    }
    let mut geometry = None;
    let mut slices = Vec::new();
    for file in &files {
        let (g, mut s) = frames(file)?;
        if let Some(first) = &geometry {
            let first: &Geometry = first;
            if (first.rows, first.columns, first.dtype) != (g.rows, g.columns, g.dtype) {
                return Err(Error::volume(
                    file,
                    "slice size or type differs from the rest of the series",
                ));
            }
        } else {
            geometry = Some(g);
        }
        slices.append(&mut s);
    }
    let Some(g) = geometry else {
        return Err(Error::volume(path, "no DICOM frames"));
    };
    // Sort along the slice normal; spacing from the positions.
    let depth = |s: &Slice| s.position.dot(g.normal);
    slices.sort_by(|a, b| depth(a).total_cmp(&depth(b)));
    let gaps: Vec<f64> = slices
        .windows(2)
        .map(|w| depth(&w[1]) - depth(&w[0]))
        .collect();
    if gaps.iter().any(|d| *d <= 1e-6) {
        return Err(Error::volume(
            path,
            "two slices share a position: more than one series in this folder?",
        ));
    }
    // The mean gap: first to last position over n − 1.
    let z_spacing = match (slices.first(), slices.last()) {
        (Some(a), Some(b)) if slices.len() > 1 => (depth(b) - depth(a)) / (slices.len() - 1) as f64,
        _ => g.thickness.unwrap_or(1.0),
    };
    let dims = [g.columns, g.rows, slices.len() as u32];
    voxel_count(dims).map_err(|e| Error::volume(path, e.to_string()))?;
    let origin = slices.first().map_or([0.0; 3], |s| s.position.to_array());
    let mut data = Vec::new();
    data.try_reserve_exact(slices.len() * (g.rows * g.columns) as usize)
        .map_err(|_| Error::volume(path, "cannot allocate the series in host memory"))?;
    for s in slices {
        data.extend_from_slice(&s.values);
    }
    let spacing = [g.pixel_spacing.0, g.pixel_spacing.1, z_spacing];
    let decoded = Decoded {
        placement: Placement {
            dims,
            spacing,
            origin,
        },
        directions: Some(([g.row, g.column, g.normal].map(|d| d.to_array()), true)),
        dtype: g.dtype,
        components: 1,
        data,
    };
    finish(path, decoded, options)
}
