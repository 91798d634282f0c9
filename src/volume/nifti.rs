//! NIfTI-1 (`.nii`, `.nii.gz`) through the `nifti` crate: datatype, byte
//! order, `pixdim` spacing and `scl_slope`/`scl_inter` scaling.

use std::path::Path;

use nifti::{Endianness, NiftiObject, ReaderOptions};

use super::raw::DType;
use super::{from_file, voxel_count, Volume};
use crate::error::{Error, Result};

fn dtype(code: i16) -> Option<DType> {
    Some(match code {
        2 => DType::U8,
        4 => DType::I16,
        8 => DType::I32,
        16 => DType::F32,
        64 => DType::F64,
        256 => DType::I8,
        512 => DType::U16,
        768 => DType::U32,
        _ => return None,
    })
}

pub(crate) fn read(path: &Path) -> Result<Volume> {
    let object = ReaderOptions::new()
        .read_file(path)
        .map_err(|e| Error::volume(path, format!("not a readable NIfTI-1 file: {e}")))?;
    let header = object.header().clone();
    let rank = header.dim[0] as usize;
    if !(1..=7).contains(&rank) {
        return Err(Error::volume(
            path,
            format!("NIfTI dim[0] = {rank} is invalid"),
        ));
    }
    let extra: u64 = header.dim[4..=rank.max(3)]
        .iter()
        .map(|&d| d.max(1) as u64)
        .product();
    if rank > 3 && extra > 1 {
        return Err(Error::volume(
            path,
            format!(
                "{rank}D NIfTI ({:?}): voxray reads 3D scalar volumes",
                &header.dim[1..=rank]
            ),
        ));
    }
    let dims = [1, 2, 3].map(|a| {
        if a <= rank {
            header.dim[a].max(1) as u32
        } else {
            1
        }
    });
    let count = voxel_count(dims).map_err(|e| Error::volume(path, e.to_string()))?;
    let dtype = dtype(header.datatype).ok_or_else(|| {
        Error::volume(
            path,
            format!(
                "NIfTI datatype {} is not a scalar type voxray reads",
                header.datatype
            ),
        )
    })?;
    let spacing = [1, 2, 3].map(|a| {
        let s = header.pixdim[a].abs() as f64;
        if s > 0.0 && s.is_finite() {
            s
        } else {
            1.0
        }
    });
    let big_endian = header.endianness == Endianness::Big;
    let raw = object.into_volume().into_raw_data();
    let bytes = count as usize * dtype.bytes();
    if raw.len() < bytes {
        return Err(Error::volume(
            path,
            format!(
                "{} bytes of voxels, dims {dims:?} of {} need {bytes}",
                raw.len(),
                dtype.name()
            ),
        ));
    }
    let mut data = Vec::new();
    data.try_reserve_exact(count as usize)
        .map_err(|_| Error::volume(path, format!("cannot allocate {count} voxels")))?;
    dtype.decode(&raw[..bytes], big_endian, &mut data);
    drop(raw);
    // scl_slope = 0 means "no scaling" (NIfTI-1 standard).
    let (slope, inter) = (header.scl_slope, header.scl_inter);
    if slope != 0.0 && slope.is_finite() && inter.is_finite() && (slope != 1.0 || inter != 0.0) {
        for v in &mut data {
            *v = *v * slope + inter;
        }
    }
    // sform's translation when set, else qform's offsets.
    let origin = if header.sform_code > 0 {
        [header.srow_x[3], header.srow_y[3], header.srow_z[3]].map(|v| v as f64)
    } else {
        [header.quatern_x, header.quatern_y, header.quatern_z].map(|v| v as f64)
    };
    from_file(path, (dims, spacing, origin), dtype, data)
}
