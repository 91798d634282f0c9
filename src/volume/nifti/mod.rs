//! NIfTI-1 and NIfTI-2 (`.nii`, `.nii.gz`, or a `.hdr` + `.img` pair):
//! datatype, byte order, `pixdim` spacing, `scl_slope`/`scl_inter`, the
//! sform (else qform) orientation turned from RAS to LPS, and vector volumes
//! (components along dim 5, intent 1007) or RGB(A) voxels.
//!
//! The header is parsed here (`header`) rather than by the `nifti` crate,
//! which reads NIfTI-1 only; the two versions differ in field widths, not
//! in meaning.

use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::limit::admit;
mod header;

use self::header::{directions, parse_header, Header, Shape};
use super::decode::{check_compressed_fits, decode_voxels, drain_compressed, GzStream, Stored};
use super::load::{detached, finish, leaves, Data, Decoded, Opened, ReadOptions};
use super::orientation::Placement;
use super::stored::InPlace;
use crate::error::{Error, Result};

/// The file, through gzip when its name ends in `.gz`.
fn open(path: &Path) -> Result<Box<dyn Read>> {
    let file = crate::input::open_regular(path)?;
    Ok(if gzipped(path) {
        Box::new(GzStream::new(BufReader::new(file)))
    } else {
        Box::new(BufReader::new(file))
    })
}

fn gzipped(path: &Path) -> bool {
    path.to_string_lossy().to_lowercase().ends_with(".gz")
}

/// Reads the first 540 bytes (or fewer, of a short file) and parses the
/// header from them; the reader goes on after them.
fn read_header(path: &Path) -> Result<(Header, Vec<u8>, Box<dyn Read>)> {
    let mut reader = open(path)?;
    let mut head = vec![0u8; 540];
    let mut got = 0;
    while got < head.len() {
        match reader.read(&mut head[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) => return Err(Error::volume(path, format!("unreadable NIfTI header: {e}"))),
        }
    }
    head.truncate(got);
    let h =
        parse_header(&head).map_err(|m| Error::volume(path, format!("not a NIfTI file: {m}")))?;
    Ok((h, head, reader))
}

pub(crate) fn read(path: &Path, options: &ReadOptions) -> Result<Opened> {
    let (h, head, reader) = read_header(path)?;
    let bad = |m: String| Error::volume(path, m);
    let shape = h.shape().map_err(bad)?;
    let (dims, dtype, components) = (shape.dims, shape.dtype, shape.components);
    let data_path = data_file(path, &h, options)?;
    // Gzip or not by the name of the file opened (a link's target, confined).
    let compressed = gzipped(&data_path);
    let leave = leaves(options, components.count, !compressed);
    let count = admit(dims, options, path, leave)?;
    let vox_offset = h.data_offset().map_err(bad)?;
    check_length(&data_path, (compressed, vox_offset), count, &shape)?;
    let spacing = h.spacing(dims).map_err(bad)?;
    let decoded = |data| Decoded {
        placement: Placement {
            dims,
            spacing,
            origin: lps(h.origin_ras()),
        },
        directions: directions(&h).map(|d| (d.map(lps), true)),
        dtype,
        components: components.count,
        data,
        files: vec![path.to_path_buf(), data_path.clone()],
    };
    let scale = h.scale();
    if leave {
        let at = InPlace {
            path: data_path.clone(),
            start: vox_offset,
            big_endian: h.big_endian,
            scale,
        };
        return finish(path, decoded(Data::InPlace(at)), options);
    }
    let mut data = voxel_stream(&h, (head, reader), vox_offset, &data_path)?;
    let pick = options.component;
    let stored = Stored {
        dtype,
        big_endian: h.big_endian,
        scale,
    };
    let values = decode_voxels(&mut data, stored, count, components, pick, &data_path)?;
    if compressed {
        drain_compressed(&mut data, 0, &data_path)?;
    }
    finish(path, decoded(Data::Values(values)), options)
}

/// The file holding the voxels: this one, or the pair's `.img` (confined
/// like every detached data file).
fn data_file(path: &Path, h: &Header, options: &ReadOptions) -> Result<PathBuf> {
    if h.single_file {
        return Ok(path.to_path_buf());
    }
    let image = image_file(path)?;
    let name = image.file_name().map(|n| n.to_string_lossy().into_owned());
    detached(path, &name.unwrap_or_default(), options)
}

/// The voxels' stream, at the first voxel: they follow the header (past
/// extensions up to `vox_offset`) or sit in the `.img` from `vox_offset`.
fn voxel_stream(
    h: &Header,
    (head, reader): (Vec<u8>, Box<dyn Read>),
    vox_offset: u64,
    data_path: &Path,
) -> Result<Box<dyn Read>> {
    let (mut data, skip): (Box<dyn Read>, u64) = match h.single_file {
        true => {
            let rest = head.get(vox_offset as usize..).unwrap_or_default().to_vec();
            let skip = vox_offset.saturating_sub(head.len() as u64);
            (Box::new(std::io::Cursor::new(rest).chain(reader)), skip)
        }
        false => (open(data_path)?, vox_offset),
    };
    std::io::copy(&mut (&mut data).take(skip), &mut std::io::sink())
        .map_err(|e| Error::volume(data_path, crate::output::io_message(&e)))?;
    Ok(data)
}

/// RAS → LPS: x and y change sign.
fn lps(v: [f64; 3]) -> [f64; 3] {
    [-v[0], -v[1], v[2]]
}

/// Refuses a data file too short for its voxels after `vox_offset` (or,
/// compressed, too short to expand to them).
fn check_length(
    data_path: &Path,
    (compressed, vox_offset): (bool, u64),
    voxels: u64,
    shape: &Shape,
) -> Result<()> {
    let (c, dtype) = (shape.components.count, shape.dtype);
    let bytes = voxels.saturating_mul(c as u64 * dtype.bytes() as u64);
    let on_disk = std::fs::metadata(data_path).map_or(0, |m| m.len());
    if compressed {
        return check_compressed_fits(data_path, bytes, on_disk);
    }
    if on_disk < vox_offset.saturating_add(bytes) {
        let dims = shape.dims;
        return Err(Error::volume(
            data_path,
            format!(
                "{on_disk} bytes, but dims {dims:?} × {c} of {} need {bytes} after vox_offset {vox_offset}",
                dtype.name(),
            ),
        ));
    }
    Ok(())
}

/// The `.img` beside a `.hdr` (also `.img.gz`).
fn image_file(header: &Path) -> Result<PathBuf> {
    let name = header.to_string_lossy();
    let stem = name.strip_suffix(".gz").unwrap_or(&name);
    let stem = stem.strip_suffix(".hdr").unwrap_or(stem);
    [".img", ".img.gz"]
        .iter()
        .map(|ext| PathBuf::from(format!("{stem}{ext}")))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            Error::volume(
                header,
                "a two-file NIfTI (ni1/ni2) needs its .img beside the .hdr",
            )
        })
}
