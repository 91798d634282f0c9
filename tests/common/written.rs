//! Files written byte by byte for the readers' tests: a NIfTI-1/-2 header
//! builder, f32 bytes, and a read checked against the same file opened in
//! place.

use std::path::Path;

use voxray::volume::{open, DType, ReadOptions, Source, Volume, Voxels};

/// `Volume::read`, checked against the same file opened with its voxels
/// left in place (`volume::open`; the formats that cannot are read whole):
/// the same grid, frame, values, range and NaN count, or the same refusal.
pub fn read(path: &Path, options: &ReadOptions) -> voxray::Result<Volume> {
    let whole = Volume::read(path, options);
    let in_place = ReadOptions {
        in_place: true,
        ..options.clone()
    };
    match (&whole, open(path, &in_place)) {
        (Ok(v), Ok(source)) => {
            let values = source.read_box([0; 3], v.dims).unwrap();
            assert!(
                values == v.data,
                "{}: other voxels in place",
                path.display()
            );
            assert_eq!(source.value_range(), v.value_range(), "{}", path.display());
            if let Source::Disk(s) = &source {
                let grid = (s.placement.dims, s.placement.spacing, s.placement.origin);
                assert_eq!(grid, (v.dims, v.spacing, v.origin), "{}", path.display());
                assert_eq!(s.orientation, v.orientation, "{}", path.display());
                assert_eq!(s.non_finite, v.non_finite, "{}", path.display());
            }
        }
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (a, b) => panic!(
            "{}: {:?} whole, {:?} in place",
            path.display(),
            a.as_ref().err(),
            b.err()
        ),
    }
    whole
}

pub fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// A NIfTI header (version 1 or 2) for float32 `dims` with the given
/// sform/qform; `dim5` > 1 makes a vector volume.
pub struct Nifti {
    pub version: u8,
    pub dim5: i64,
    pub sform: Option<[[f64; 4]; 3]>,
    pub qform: Option<([f64; 3], f64)>,
    pub pixdim: [f64; 3],
    pub single_file: bool,
}

impl Nifti {
    pub fn header(&self) -> Vec<u8> {
        let rank = if self.dim5 > 1 { 5 } else { 3 };
        let dim = [rank, 4, 3, 2, 1, self.dim5, 1, 1];
        let qfac = self.qform.map_or(1.0, |q| q.1);
        let pixdim = [
            qfac,
            self.pixdim[0],
            self.pixdim[1],
            self.pixdim[2],
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        let mut h;
        let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
        if self.version == 1 {
            h = vec![0u8; 352];
            put(&mut h, 0, &348i32.to_le_bytes());
            for (n, d) in dim.iter().enumerate() {
                put(&mut h, 40 + 2 * n, &(*d as i16).to_le_bytes());
            }
            put(&mut h, 70, &16i16.to_le_bytes());
            put(&mut h, 72, &32i16.to_le_bytes());
            for (n, p) in pixdim.iter().enumerate() {
                put(&mut h, 76 + 4 * n, &(*p as f32).to_le_bytes());
            }
            let offset = if self.single_file { 352.0f32 } else { 0.0 };
            put(&mut h, 108, &offset.to_le_bytes());
            if let Some((q, _)) = self.qform {
                put(&mut h, 252, &1i16.to_le_bytes());
                for (n, v) in q.iter().enumerate() {
                    put(&mut h, 256 + 4 * n, &(*v as f32).to_le_bytes());
                }
            }
            if let Some(s) = self.sform {
                put(&mut h, 254, &2i16.to_le_bytes());
                for (r, row) in s.iter().enumerate() {
                    for (c, v) in row.iter().enumerate() {
                        put(&mut h, 280 + 16 * r + 4 * c, &(*v as f32).to_le_bytes());
                    }
                }
            }
            put(
                &mut h,
                344,
                if self.single_file { b"n+1\0" } else { b"ni1\0" },
            );
        } else {
            h = vec![0u8; 544];
            put(&mut h, 0, &540i32.to_le_bytes());
            put(
                &mut h,
                4,
                if self.single_file {
                    b"n+2\0\r\n\x1a\n"
                } else {
                    b"ni2\0\r\n\x1a\n"
                },
            );
            put(&mut h, 12, &16i16.to_le_bytes());
            put(&mut h, 14, &32i16.to_le_bytes());
            for (n, d) in dim.iter().enumerate() {
                put(&mut h, 16 + 8 * n, &d.to_le_bytes());
            }
            for (n, p) in pixdim.iter().enumerate() {
                put(&mut h, 104 + 8 * n, &p.to_le_bytes());
            }
            let offset: i64 = if self.single_file { 544 } else { 0 };
            put(&mut h, 168, &offset.to_le_bytes());
            if let Some((q, _)) = self.qform {
                put(&mut h, 344, &1i32.to_le_bytes());
                for (n, v) in q.iter().enumerate() {
                    put(&mut h, 352 + 8 * n, &v.to_le_bytes());
                }
            }
            if let Some(s) = self.sform {
                put(&mut h, 348, &2i32.to_le_bytes());
                for (r, row) in s.iter().enumerate() {
                    for (c, v) in row.iter().enumerate() {
                        put(&mut h, 400 + 32 * r + 8 * c, &v.to_le_bytes());
                    }
                }
            }
        }
        if !self.single_file {
            h.truncate(if self.version == 1 { 348 } else { 540 });
        }
        h
    }
}

/// A single-file NIfTI-1 of float32 4×3×2 voxels, no sform or qform.
pub const PLAIN: Nifti = Nifti {
    version: 1,
    dim5: 1,
    sform: None,
    qform: None,
    pixdim: [1.0; 3],
    single_file: true,
};

/// The 4×3×2 int16 ramp, value = index − 5 (negative values exercise the sign).
pub fn ramp() -> Vec<i16> {
    (0..24).map(|i| i as i16 - 5).collect()
}

/// `values` in little- or big-endian (`big`) bytes.
pub fn i16_bytes(values: &[i16], big: bool) -> Vec<u8> {
    values
        .iter()
        .flat_map(|v| {
            if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        })
        .collect()
}

/// `v` holds [`ramp`] as int16 with `spacing`.
pub fn expect_ramp(v: &Volume, spacing: [f64; 3]) {
    assert_eq!(v.dims, [4, 3, 2]);
    assert_eq!(v.dtype, DType::I16);
    assert_eq!(v.spacing, spacing);
    let expected: Vec<f32> = ramp().iter().map(|&x| x as f32).collect();
    assert_eq!(v.data, expected);
}
