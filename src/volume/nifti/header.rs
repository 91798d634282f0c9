//! The NIfTI-1 and NIfTI-2 header: the fields voxray reads, in NIfTI-2's
//! widths, and what they say of the grid (its shape, element type,
//! spacing, orientation, scaling and where its voxels start).

use super::super::decode::Components;
use super::super::raw::DType;

/// The fields voxray uses, in the widths of NIfTI-2.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Header {
    pub version: u8,
    pub big_endian: bool,
    pub dim: [i64; 8],
    pub datatype: i16,
    pub pixdim: [f64; 8],
    pub vox_offset: u64,
    pub scl_slope: f64,
    pub scl_inter: f64,
    pub qform_code: i32,
    pub sform_code: i32,
    pub quatern: [f64; 3],
    pub qoffset: [f64; 3],
    pub srow: [[f64; 4]; 3],
    /// Whether voxels follow the header in the same file (`n+1`/`n+2`).
    pub single_file: bool,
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
pub(super) fn parse_header(bytes: &[u8]) -> std::result::Result<Header, String> {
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
pub(super) fn directions(h: &Header) -> Option<[[f64; 3]; 3]> {
    if let Some(columns) = h.sform() {
        return Some(columns);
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

/// What a header says of its grid, checked.
pub(super) struct Shape {
    pub dims: [u32; 3],
    pub dtype: DType,
    pub components: Components,
}

impl Header {
    /// The header's own length: 348 bytes (NIfTI-1) or 540 (NIfTI-2).
    pub fn bytes(&self) -> u64 {
        if self.version == 1 {
            348
        } else {
            540
        }
    }

    /// The grid: 3D, or a vector volume with its components along dim 5
    /// (time, dim 4, is 1), of an element type voxray reads.
    pub fn shape(&self) -> Result<Shape, String> {
        let rank = self.dim[0];
        if !(1..=7).contains(&rank) {
            return Err(format!("NIfTI dim[0] = {rank} is invalid"));
        }
        let given = &self.dim[1..=rank as usize];
        let size = |a: usize| if a as i64 <= rank { self.dim[a] } else { 1 };
        if (1..=7).any(|a| size(a) < 1) {
            return Err(format!("NIfTI dims {given:?} must be positive"));
        }
        let (dtype, per_voxel) = datatype(self.datatype).ok_or_else(|| {
            let code = self.datatype;
            format!("NIfTI datatype {code} is not a type voxray reads")
        })?;
        let planar = size(5);
        if size(4) > 1 || size(6) > 1 || size(7) > 1 {
            return Err(format!(
                "{rank}D NIfTI {given:?}: voxray reads 3D volumes and vector volumes (components in dim 5)"
            ));
        }
        if planar > 1 && per_voxel > 1 {
            return Err("NIfTI RGB voxels with a vector dimension".into());
        }
        if planar > 64 {
            return Err(format!("NIfTI vector of {planar} components (at most 64)"));
        }
        let fits = |a: usize| {
            u32::try_from(size(a)).map_err(|_| format!("NIfTI dim[{a}] = {} is too large", size(a)))
        };
        Ok(Shape {
            dims: [fits(1)?, fits(2)?, fits(3)?],
            dtype,
            components: Components {
                count: (planar as u32).max(per_voxel),
                planar: planar > 1,
            },
        })
    }

    /// Where a single file's voxels start: past the header and its 4-byte
    /// extension flag (352 / 544 bytes), where 0 also means (niftilib,
    /// nibabel); an offset inside them would read header bytes. A `.img`'s
    /// offset is its own.
    pub fn data_offset(&self) -> Result<u64, String> {
        let past = self.bytes() + 4;
        match self.vox_offset {
            0 if self.single_file => Ok(past),
            v if self.single_file && v < past => Err(format!(
                "NIfTI vox_offset {v} lies inside the {past}-byte header"
            )),
            v => Ok(v),
        }
    }

    /// `pixdim`'s spacing: an axis of one voxel never uses its own, so any
    /// value there means 1; elsewhere it must be positive and finite.
    pub fn spacing(&self, dims: [u32; 3]) -> Result<[f64; 3], String> {
        let mut spacing = [1.0; 3];
        for a in 0..3 {
            let s = self.pixdim[a + 1].abs();
            if s > 0.0 && s.is_finite() {
                spacing[a] = s;
            } else if dims[a] > 1 {
                return Err(format!(
                    "NIfTI pixdim[{}] = {}: a voxel spacing must be positive and finite",
                    a + 1,
                    self.pixdim[a + 1]
                ));
            }
        }
        Ok(spacing)
    }

    /// The sform's direction columns, where it is set (its code > 0) and
    /// usable (no column zero).
    fn sform(&self) -> Option<[[f64; 3]; 3]> {
        let columns: [[f64; 3]; 3] =
            std::array::from_fn(|c| std::array::from_fn(|r| self.srow[r][c]));
        let usable = columns.iter().all(|d| d.iter().any(|x| *x != 0.0));
        (self.sform_code > 0 && usable).then_some(columns)
    }

    /// The origin in RAS, from the form the directions come from: the
    /// sform's translation, else the qform's offset, else (method 1, no
    /// form) 0.
    pub fn origin_ras(&self) -> [f64; 3] {
        match (self.sform(), self.qform_code > 0) {
            (Some(_), _) => [self.srow[0][3], self.srow[1][3], self.srow[2][3]],
            (None, true) => self.qoffset,
            (None, false) => [0.0; 3],
        }
    }

    /// `scl_slope` and `scl_inter` when they change the values, applied to
    /// each stored value (a vector's components before its magnitude): a
    /// slope of 0 or not finite means no scaling, as do 1 and 0 (nifti1.h);
    /// an intercept that is not finite is 0 beside a valid slope (as
    /// niftilib reads it); colour (RGB24, RGBA32) is never scaled.
    pub fn scale(&self) -> Option<(f32, f32)> {
        let (slope, inter) = (self.scl_slope as f32, self.scl_inter as f32);
        let colour = matches!(self.datatype, 128 | 2304);
        let inter = if inter.is_finite() { inter } else { 0.0 };
        let changes = slope != 1.0 || inter != 0.0;
        (slope != 0.0 && slope.is_finite() && !colour && changes).then_some((slope, inter))
    }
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
