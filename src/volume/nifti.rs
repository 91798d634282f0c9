//! NIfTI-1 and NIfTI-2 (`.nii`, `.nii.gz`, or a `.hdr` + `.img` pair):
//! datatype, byte order, `pixdim` spacing, `scl_slope`/`scl_inter`, the
//! sform (else qform) orientation turned from RAS to LPS, and vector volumes
//! (components along dim 5, intent 1007) or RGB(A) voxels.
//!
//! The header is parsed here rather than by the `nifti` crate, which reads
//! NIfTI-1 only; the two versions differ in field widths, not in meaning.

use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::limit::admit;
use super::load::{
    decode_voxels, detached, drain_compressed, finish, Components, Decoded, GzStream, ReadOptions,
};
use super::orientation::Placement;
use super::raw::{check_compressed_fits, DType};
use super::Volume;
use crate::error::{Error, Result};

/// The fields voxray uses, in the widths of NIfTI-2.
#[derive(Debug, Clone, PartialEq)]
struct Header {
    version: u8,
    big_endian: bool,
    dim: [i64; 8],
    datatype: i16,
    pixdim: [f64; 8],
    vox_offset: u64,
    scl_slope: f64,
    scl_inter: f64,
    qform_code: i32,
    sform_code: i32,
    quatern: [f64; 3],
    qoffset: [f64; 3],
    srow: [[f64; 4]; 3],
    /// Whether voxels follow the header in the same file (`n+1`/`n+2`).
    single_file: bool,
}

/// Little helper over the header bytes in the file's byte order.
struct Fields<'a> {
    bytes: &'a [u8],
    big: bool,
}

impl Fields<'_> {
    fn get<const N: usize>(&self, at: usize) -> [u8; N] {
        let mut b = [0u8; N];
        b.copy_from_slice(&self.bytes[at..at + N]);
        if self.big {
            b.reverse();
        }
        b
    }
    fn i16(&self, at: usize) -> i16 {
        i16::from_le_bytes(self.get(at))
    }
    fn i32(&self, at: usize) -> i32 {
        i32::from_le_bytes(self.get(at))
    }
    fn i64(&self, at: usize) -> i64 {
        i64::from_le_bytes(self.get(at))
    }
    fn f32(&self, at: usize) -> f64 {
        f32::from_le_bytes(self.get(at)) as f64
    }
    fn f64(&self, at: usize) -> f64 {
        f64::from_le_bytes(self.get(at))
    }
}

/// Parses a NIfTI-1 (348-byte) or NIfTI-2 (540-byte) header; the size
/// field, read in both byte orders, tells version and endianness.
fn parse_header(bytes: &[u8]) -> std::result::Result<Header, String> {
    if bytes.len() < 348 {
        return Err(format!(
            "{} bytes is too short for a NIfTI header",
            bytes.len()
        ));
    }
    let size = |big: bool| {
        let b: [u8; 4] = [bytes[0], bytes[1], bytes[2], bytes[3]];
        if big {
            i32::from_be_bytes(b)
        } else {
            i32::from_le_bytes(b)
        }
    };
    let (version, big) = match (size(false), size(true)) {
        (348, _) => (1, false),
        (_, 348) => (1, true),
        (540, _) => (2, false),
        (_, 540) => (2, true),
        (n, _) => {
            return Err(format!(
                "header size {n} is neither NIfTI-1 (348) nor NIfTI-2 (540)"
            ))
        }
    };
    // vox_offset is a byte count (a float in NIfTI-1): whole and ≥ 0.
    let offset = |v: f64| {
        if v.is_finite() && v >= 0.0 && v.fract() == 0.0 {
            Ok(v as u64)
        } else {
            Err(format!(
                "vox_offset {v} must be a whole number of bytes ≥ 0"
            ))
        }
    };
    let f = Fields { bytes, big };
    if version == 1 {
        let magic = &bytes[344..348];
        if magic != b"n+1\0" && magic != b"ni1\0" {
            return Err("no NIfTI-1 magic (n+1 / ni1)".into());
        }
        Ok(Header {
            version,
            big_endian: big,
            dim: std::array::from_fn(|i| f.i16(40 + 2 * i) as i64),
            datatype: f.i16(70),
            pixdim: std::array::from_fn(|i| f.f32(76 + 4 * i)),
            vox_offset: offset(f.f32(108))?,
            scl_slope: f.f32(112),
            scl_inter: f.f32(116),
            qform_code: f.i16(252) as i32,
            sform_code: f.i16(254) as i32,
            quatern: std::array::from_fn(|i| f.f32(256 + 4 * i)),
            qoffset: std::array::from_fn(|i| f.f32(268 + 4 * i)),
            srow: std::array::from_fn(|r| std::array::from_fn(|c| f.f32(280 + 16 * r + 4 * c))),
            single_file: magic == b"n+1\0",
        })
    } else {
        if bytes.len() < 540 {
            return Err(format!(
                "{} bytes is too short for a NIfTI-2 header",
                bytes.len()
            ));
        }
        let magic = &bytes[4..12];
        if &magic[..3] != b"n+2" && &magic[..3] != b"ni2" {
            return Err("no NIfTI-2 magic (n+2 / ni2)".into());
        }
        Ok(Header {
            version,
            big_endian: big,
            dim: std::array::from_fn(|i| f.i64(16 + 8 * i)),
            datatype: f.i16(12),
            pixdim: std::array::from_fn(|i| f.f64(104 + 8 * i)),
            vox_offset: offset(f.i64(168) as f64)?,
            scl_slope: f.f64(176),
            scl_inter: f.f64(184),
            qform_code: f.i32(344),
            sform_code: f.i32(348),
            quatern: std::array::from_fn(|i| f.f64(352 + 8 * i)),
            qoffset: std::array::from_fn(|i| f.f64(376 + 8 * i)),
            srow: std::array::from_fn(|r| std::array::from_fn(|c| f.f64(400 + 32 * r + 8 * c))),
            single_file: &magic[..3] == b"n+2",
        })
    }
}

/// The element type and values per voxel of a NIfTI datatype code.
fn datatype(code: i16) -> Option<(DType, u32)> {
    Some(match code {
        2 => (DType::U8, 1),
        4 => (DType::I16, 1),
        8 => (DType::I32, 1),
        16 => (DType::F32, 1),
        64 => (DType::F64, 1),
        128 => (DType::U8, 3), // RGB24
        256 => (DType::I8, 1),
        512 => (DType::U16, 1),
        768 => (DType::U32, 1),
        2304 => (DType::U8, 4), // RGBA32
        _ => return None,
    })
}

/// Index-axis directions in RAS: the sform's columns when it is set, else
/// the qform's quaternion (with qfac = pixdim[0] flipping k); None for
/// method 1 (no orientation).
fn directions(h: &Header) -> Option<[[f64; 3]; 3]> {
    if h.sform_code > 0 {
        let columns: [[f64; 3]; 3] = std::array::from_fn(|c| std::array::from_fn(|r| h.srow[r][c]));
        if columns.iter().all(|d| d.iter().any(|x| *x != 0.0)) {
            return Some(columns);
        }
    }
    if h.qform_code > 0 {
        let [b, c, d] = h.quatern;
        let a = (1.0 - (b * b + c * c + d * d)).max(0.0).sqrt();
        let r = [
            [
                a * a + b * b - c * c - d * d,
                2.0 * (b * c - a * d),
                2.0 * (b * d + a * c),
            ],
            [
                2.0 * (b * c + a * d),
                a * a + c * c - b * b - d * d,
                2.0 * (c * d - a * b),
            ],
            [
                2.0 * (b * d - a * c),
                2.0 * (c * d + a * b),
                a * a + d * d - c * c - b * b,
            ],
        ];
        let qfac = if h.pixdim[0] < 0.0 { -1.0 } else { 1.0 };
        return Some(std::array::from_fn(|col| {
            std::array::from_fn(|row| r[row][col] * if col == 2 { qfac } else { 1.0 })
        }));
    }
    None
}

fn open(path: &Path) -> Result<Box<dyn Read>> {
    let file = crate::input::open_regular(path)?;
    let gz = path.to_string_lossy().to_lowercase().ends_with(".gz");
    Ok(if gz {
        Box::new(GzStream::new(BufReader::new(file)))
    } else {
        Box::new(BufReader::new(file))
    })
}

pub(crate) fn read(path: &Path, options: &ReadOptions) -> Result<Volume> {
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
    let header_len = if h.version == 1 { 348 } else { 540 };

    let rank = h.dim[0];
    if !(1..=7).contains(&rank) {
        return Err(Error::volume(
            path,
            format!("NIfTI dim[0] = {rank} is invalid"),
        ));
    }
    let size = |a: usize| if a as i64 <= rank { h.dim[a] } else { 1 };
    if (1..=7).any(|a| size(a) < 1) {
        return Err(Error::volume(
            path,
            format!(
                "NIfTI dims {:?} must be positive",
                &h.dim[1..=rank as usize]
            ),
        ));
    }
    let (dtype, per_voxel) = datatype(h.datatype).ok_or_else(|| {
        Error::volume(
            path,
            format!("NIfTI datatype {} is not a type voxray reads", h.datatype),
        )
    })?;
    // A vector volume keeps its components along dim 5 (time, dim 4, is 1).
    let planar = size(5);
    if size(4) > 1 || size(6) > 1 || size(7) > 1 {
        return Err(Error::volume(
            path,
            format!(
                "{rank}D NIfTI {:?}: voxray reads 3D volumes and vector volumes (components in dim 5)",
                &h.dim[1..=rank as usize]
            ),
        ));
    }
    if planar > 1 && per_voxel > 1 {
        return Err(Error::volume(
            path,
            "NIfTI RGB voxels with a vector dimension",
        ));
    }
    if planar > 64 {
        return Err(Error::volume(
            path,
            format!("NIfTI vector of {planar} components (at most 64)"),
        ));
    }
    let components = Components {
        count: (planar as u32).max(per_voxel),
        planar: planar > 1,
    };
    let fits = |a: usize| {
        u32::try_from(size(a))
            .map_err(|_| Error::volume(path, format!("NIfTI dim[{a}] = {} is too large", size(a))))
    };
    let dims = [fits(1)?, fits(2)?, fits(3)?];
    let count = admit(dims, options, path)?;
    let bytes = count * components.count as u64 * dtype.bytes() as u64;

    // A single file's voxels start past the header and its 4-byte extension
    // flag (352 / 544 bytes): 0 means there (niftilib, nibabel); another
    // offset inside them would read header bytes.
    let vox_offset = match h.vox_offset {
        0 if h.single_file => header_len + 4,
        v => v,
    };
    if h.single_file && vox_offset < header_len + 4 {
        return Err(Error::volume(
            path,
            format!(
                "NIfTI vox_offset {} lies inside the {}-byte header",
                vox_offset,
                header_len + 4
            ),
        ));
    }
    // Voxels follow the header (skipping extensions up to vox_offset) or sit in the .img.
    let (mut data_reader, data_path, skip): (Box<dyn Read>, PathBuf, u64) = if h.single_file {
        let skip = vox_offset.max(header_len).saturating_sub(got as u64);
        let start = head.len().min(vox_offset.max(header_len) as usize);
        let rest = head[start..].to_vec();
        (
            Box::new(std::io::Cursor::new(rest).chain(reader)),
            path.to_path_buf(),
            skip,
        )
    } else {
        let img = image_file(path)?;
        let name = img.file_name().map(|n| n.to_string_lossy().into_owned());
        let img = detached(path, &name.unwrap_or_default(), options)?;
        (open(&img)?, img, vox_offset)
    };
    let on_disk = std::fs::metadata(&data_path).map_or(0, |m| m.len());
    if data_path.to_string_lossy().to_lowercase().ends_with(".gz") {
        check_compressed_fits(&data_path, bytes, on_disk)?;
    } else if on_disk < vox_offset.saturating_add(bytes) {
        return Err(Error::volume(
            &data_path,
            format!(
                "{on_disk} bytes, but dims {dims:?} × {} of {} need {bytes} after vox_offset {}",
                components.count,
                dtype.name(),
                vox_offset
            ),
        ));
    }
    std::io::copy(&mut (&mut data_reader).take(skip), &mut std::io::sink())
        .map_err(|e| Error::volume(&data_path, crate::output::io_message(&e)))?;
    let mut data = decode_voxels(
        &mut data_reader,
        (dtype, h.big_endian),
        count,
        components,
        options.component,
        &data_path,
    )?;
    if data_path.to_string_lossy().to_lowercase().ends_with(".gz") {
        drain_compressed(&mut data_reader, 0, &data_path)?;
    }
    // scl_slope = 0 means "no scaling" (NIfTI standard).
    let (slope, inter) = (h.scl_slope as f32, h.scl_inter as f32);
    if slope != 0.0 && slope.is_finite() && inter.is_finite() && (slope != 1.0 || inter != 0.0) {
        for v in &mut data {
            *v = *v * slope + inter;
        }
    }
    // A spacing along an axis of one voxel is never used; elsewhere it must be real.
    let mut spacing = [1.0; 3];
    for a in 0..3 {
        let s = h.pixdim[a + 1].abs();
        if s > 0.0 && s.is_finite() {
            spacing[a] = s;
        } else if dims[a] > 1 {
            return Err(Error::volume(
                path,
                format!(
                    "NIfTI pixdim[{}] = {}: a voxel spacing must be positive and finite",
                    a + 1,
                    h.pixdim[a + 1]
                ),
            ));
        }
    }
    let origin_ras = if h.sform_code > 0 {
        [h.srow[0][3], h.srow[1][3], h.srow[2][3]]
    } else {
        h.qoffset
    };
    // RAS → LPS: x and y change sign.
    let lps = |v: [f64; 3]| [-v[0], -v[1], v[2]];
    let decoded = Decoded {
        placement: Placement {
            dims,
            spacing,
            origin: lps(origin_ras),
        },
        directions: directions(&h).map(|d| (d.map(lps), true)),
        dtype,
        components: components.count,
        data,
        files: vec![path.to_path_buf(), data_path],
    };
    finish(path, decoded, options)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_quaternion_with_qfac() {
        let h = Header {
            version: 1,
            big_endian: false,
            dim: [3, 2, 2, 2, 1, 1, 1, 1],
            datatype: 16,
            pixdim: [-1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            vox_offset: 352,
            scl_slope: 0.0,
            scl_inter: 0.0,
            qform_code: 1,
            sform_code: 0,
            quatern: [0.0; 3],
            qoffset: [0.0; 3],
            srow: [[0.0; 4]; 3],
            single_file: true,
        };
        assert_eq!(
            directions(&h),
            Some([[1., 0., 0.], [0., 1., 0.], [0., 0., -1.]])
        );
        // b = 1: 180° about x flips y and z.
        let flipped = Header {
            quatern: [1.0, 0.0, 0.0],
            pixdim: [1.0; 8],
            ..h
        };
        assert_eq!(
            directions(&flipped),
            Some([[1., 0., 0.], [0., -1., 0.], [0., 0., -1.]])
        );
    }
}
