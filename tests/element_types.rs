//! Every element type MetaImage and NIfTI-1 name, read back value for value
//! (signed types hold negative values, unsigned ones values past the signed
//! range, so a sign lost or invented shows), the byte
//! count a short MetaImage needs, from its element size, and the NIfTI
//! dimensions beyond a volume refused.

use std::path::PathBuf;

use voxray::volume::{ReadOptions, Volume};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-element-types-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// 4×3×2 values, each encoded little-endian as `kind` ('u', 'i' or 'f') of
/// `bytes` bytes: −12 … 11 for signed types (a sign lost shows), past the
/// signed range for u8 and u16 (200 …, 40000 …: read as signed, they would
/// turn negative), 0 … 23 otherwise (u32 past 2³¹ would not be exact in f32).
fn values(kind: char, bytes: usize) -> (Vec<f64>, Vec<u8>) {
    let shift = match (kind, bytes) {
        ('i', _) => -12.0,
        ('u', 1) => 200.0,
        ('u', 2) => 40000.0,
        _ => 0.0,
    };
    let v: Vec<f64> = (0..24).map(|i| f64::from(i) + shift).collect();
    let encoded = v
        .iter()
        .flat_map(|&x| match (kind, bytes) {
            ('u', 1) => vec![x as u8],
            ('i', 1) => (x as i8).to_le_bytes().to_vec(),
            ('u', 2) => (x as u16).to_le_bytes().to_vec(),
            ('i', 2) => (x as i16).to_le_bytes().to_vec(),
            ('u', 4) => (x as u32).to_le_bytes().to_vec(),
            ('i', 4) => (x as i32).to_le_bytes().to_vec(),
            ('f', 4) => (x as f32).to_le_bytes().to_vec(),
            ('f', 8) => x.to_le_bytes().to_vec(),
            _ => unreachable!("{kind}{bytes}"),
        })
        .collect();
    (v, encoded)
}

/// The voxels read, sorted (the readers may reorder axes into LPS).
fn sorted(v: &Volume) -> Vec<f64> {
    let mut out: Vec<f64> = v.data.iter().map(|&x| f64::from(x)).collect();
    out.sort_by(f64::total_cmp);
    out
}

const TYPES: [(&str, i16, char, usize); 8] = [
    ("MET_UCHAR", 2, 'u', 1),
    ("MET_CHAR", 256, 'i', 1),
    ("MET_USHORT", 512, 'u', 2),
    ("MET_SHORT", 4, 'i', 2),
    ("MET_UINT", 768, 'u', 4),
    ("MET_INT", 8, 'i', 4),
    ("MET_FLOAT", 16, 'f', 4),
    ("MET_DOUBLE", 64, 'f', 8),
];

#[test]
fn metaimage_reads_every_element_type() {
    for (name, _, kind, bytes) in TYPES {
        let (expected, encoded) = values(kind, bytes);
        let mut file = format!(
            "ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nElementType = {name}\nElementDataFile = LOCAL\n"
        )
        .into_bytes();
        file.extend(encoded);
        let path = scratch(&format!("{name}.mha"));
        std::fs::write(&path, file).unwrap();
        let v =
            Volume::read(&path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(sorted(&v), expected, "{name}");
    }
}

/// A NIfTI-1 single file: sizeof_hdr 348, `dim` at 40, datatype 70,
/// bitpix 72, pixdim 76 (all 1), vox_offset 108 (352), magic "n+1" at 344;
/// no scaling.
fn nifti1(dim: [i16; 8], code: i16, bytes: usize, data: &[u8]) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    for (i, d) in dim.into_iter().enumerate() {
        h[40 + 2 * i..42 + 2 * i].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&code.to_le_bytes());
    h[72..74].copy_from_slice(&(8 * bytes as i16).to_le_bytes());
    for i in 0..4 {
        h[76 + 4 * i..80 + 4 * i].copy_from_slice(&1.0f32.to_le_bytes());
    }
    h[108..112].copy_from_slice(&352.0f32.to_le_bytes());
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend(data);
    h
}

#[test]
fn nifti_reads_every_scalar_datatype() {
    for (name, code, kind, bytes) in TYPES {
        let (expected, encoded) = values(kind, bytes);
        let path = scratch(&format!("{code}.nii"));
        std::fs::write(
            &path,
            nifti1([3, 4, 3, 2, 1, 1, 1, 1], code, bytes, &encoded),
        )
        .unwrap();
        let v = Volume::read(&path, &ReadOptions::default())
            .unwrap_or_else(|e| panic!("datatype {code} ({name}): {e}"));
        assert_eq!(sorted(&v), expected, "datatype {code} ({name})");
    }
}

/// Time (dim 4) and dims 6 and 7 are refused; dim 5 holds vector components.
#[test]
fn nifti_time_and_higher_dims_are_refused() {
    for axis in [4usize, 6, 7] {
        let mut dim = [axis as i16, 4, 3, 2, 1, 1, 1, 1];
        dim[axis] = 2;
        let path = scratch(&format!("dim{axis}.nii"));
        std::fs::write(&path, nifti1(dim, 2, 1, &[0u8; 48])).unwrap();
        let err = Volume::read(&path, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(&format!("{axis}D NIfTI")) && err.contains("voxray reads 3D volumes"),
            "dim {axis}: {err}"
        );
    }
}

/// 4×3×2 MET_INT needs 24 × 4 = 96 bytes, and 3 channels of MET_SHORT
/// 24 × 3 × 2 = 144; 10 are there.
#[test]
fn a_short_metaimage_names_the_bytes_it_needs() {
    for (fields, need) in [
        ("ElementType = MET_INT", 96),
        ("ElementNumberOfChannels = 3\nElementType = MET_SHORT", 144),
    ] {
        let mut file = format!(
            "ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\n{fields}\nElementDataFile = LOCAL\n"
        )
        .into_bytes();
        file.extend([0u8; 10]);
        let path = scratch(&format!("short_{need}.mha"));
        std::fs::write(&path, file).unwrap();
        let err = Volume::read(&path, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("data ends early: 10 bytes") && err.contains(&format!("needs {need}")),
            "{err}"
        );
    }
}

/// A NIfTI may hold bytes after its voxels (read, ignored); one a byte
/// short is refused with what it needs: 24 u8 voxels after vox_offset 352.
#[test]
fn nifti_data_is_checked_against_the_file_size() {
    let (expected, encoded) = values('u', 1);
    let dim = [3, 4, 3, 2, 1, 1, 1, 1];
    let longer = [&encoded[..], &[7u8; 10]].concat();
    let path = scratch("longer.nii");
    std::fs::write(&path, nifti1(dim, 2, 1, &longer)).unwrap();
    let v = Volume::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!(sorted(&v), expected);
    let path = scratch("shorter.nii");
    std::fs::write(&path, nifti1(dim, 2, 1, &encoded[1..])).unwrap();
    let err = Volume::read(&path, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("375 bytes") && err.contains("need 24 after vox_offset 352"),
        "{err}"
    );
    // int16: 24 voxels of 2 bytes need 48; 47 are there.
    let path = scratch("shorter16.nii");
    std::fs::write(&path, nifti1(dim, 4, 2, &[0u8; 47])).unwrap();
    let err = Volume::read(&path, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("399 bytes") && err.contains("need 48 after vox_offset 352"),
        "{err}"
    );
}

/// RGB24 voxels (datatype 128) are three components of one voxel; a
/// vector dimension on top of them (dim 5) is refused, not read as either.
#[test]
fn nifti_rgb_reads_and_refuses_a_vector_of_it() {
    let path = scratch("rgb.nii");
    std::fs::write(&path, nifti1([3, 4, 3, 2, 1, 1, 1, 1], 128, 3, &[9u8; 72])).unwrap();
    let v = Volume::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!((v.dims, v.components), ([4, 3, 2], 3));
    let path = scratch("rgb_vector.nii");
    std::fs::write(&path, nifti1([5, 4, 3, 2, 1, 2, 1, 1], 128, 3, &[9u8; 144])).unwrap();
    let err = Volume::read(&path, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("RGB voxels with a vector dimension"), "{err}");
}
