//! Hostile and broken input: random corruptions of valid files never panic,
//! and headers that promise more data than a file can hold are refused
//! before anything is allocated.

use std::io::Write;
use std::path::PathBuf;

use flate2::write::GzEncoder;
use flate2::Compression;
use proptest::prelude::*;
use voxray::volume::{ReadOptions, Volume};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn nrrd(encoding: &str) -> Vec<u8> {
    let mut f = format!(
        "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nspacings: 1 1 2\nencoding: {encoding}\nendian: little\n\n"
    )
    .into_bytes();
    let data: Vec<u8> = (0..24i16).flat_map(|v| v.to_le_bytes()).collect();
    if encoding == "gzip" {
        let mut gz = GzEncoder::new(Vec::new(), Compression::default());
        gz.write_all(&data).unwrap();
        f.extend(gz.finish().unwrap());
    } else {
        f.extend(data);
    }
    f
}

fn metaimage() -> Vec<u8> {
    let mut f = b"ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nElementType = MET_SHORT\nElementDataFile = LOCAL\n".to_vec();
    f.extend((0..24i16).flat_map(|v| v.to_le_bytes()));
    f
}

fn nifti() -> Vec<u8> {
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    for (i, d) in [3i16, 4, 3, 2, 1, 1, 1, 1].into_iter().enumerate() {
        h[40 + 2 * i..42 + 2 * i].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&4i16.to_le_bytes());
    h[72..74].copy_from_slice(&16i16.to_le_bytes());
    h[108..112].copy_from_slice(&352f32.to_le_bytes());
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend((0..24i16).flat_map(|v| v.to_le_bytes()));
    h
}

/// Applies byte edits and a truncation to `valid`.
fn corrupt(valid: &[u8], edits: &[(usize, u8)], keep: usize) -> Vec<u8> {
    let mut f = valid.to_vec();
    for &(at, byte) in edits {
        let i = at % f.len();
        f[i] = byte;
    }
    f.truncate(keep % (f.len() + 1));
    f
}

fn read_never_panics(name: &str, bytes: &[u8]) {
    let path = scratch(name);
    std::fs::write(&path, bytes).unwrap();
    // Ok or Err are both fine; a panic fails the property.
    let _ = Volume::read(&path, &ReadOptions::default());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, ..ProptestConfig::default() })]

    #[test]
    fn corrupted_nrrd_never_panics(edits in prop::collection::vec((any::<usize>(), any::<u8>()), 0..6), keep in any::<usize>()) {
        read_never_panics("p.nrrd", &corrupt(&nrrd("raw"), &edits, keep));
        read_never_panics("pz.nrrd", &corrupt(&nrrd("gzip"), &edits, keep));
    }

    #[test]
    fn corrupted_metaimage_never_panics(edits in prop::collection::vec((any::<usize>(), any::<u8>()), 0..6), keep in any::<usize>()) {
        read_never_panics("p.mha", &corrupt(&metaimage(), &edits, keep));
    }

    #[test]
    fn corrupted_nifti_never_panics(edits in prop::collection::vec((any::<usize>(), any::<u8>()), 0..6), keep in any::<usize>()) {
        read_never_panics("p.nii", &corrupt(&nifti(), &edits, keep));
    }

    #[test]
    fn corrupted_dicom_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let mut f = vec![0u8; 128];
        f.extend(b"DICM");
        f.extend(bytes);
        read_never_panics("p.dcm", &f);
    }
}

/// Sizes that the file cannot hold are refused from the header alone, for
/// compressed data too (deflate expands at most ~1032×).
#[test]
fn impossible_sizes_are_refused_up_front() {
    for (name, text) in [
        ("huge.nrrd", "NRRD0004\ntype: float\ndimension: 3\nsizes: 2000 2000 2000\nencoding: raw\n\n"),
        ("hugez.nrrd", "NRRD0004\ntype: float\ndimension: 3\nsizes: 2000 2000 2000\nencoding: gzip\n\n"),
        ("huge.mha", "NDims = 3\nDimSize = 2000 2000 2000\nElementType = MET_FLOAT\nCompressedData = True\nElementDataFile = LOCAL\n"),
        ("over.nrrd", "NRRD0004\ntype: float\ndimension: 3\nsizes: 100000 100000 100000\nencoding: raw\n\n"),
    ] {
        let path = scratch(name);
        std::fs::write(&path, format!("{text}0123456789")).unwrap();
        let started = std::time::Instant::now();
        let err = Volume::read(&path, &ReadOptions::default()).unwrap_err().to_string();
        assert!(err.contains(name), "{err}");
        assert!(
            ["more than", "need", "voxels"].iter().any(|w| err.contains(w)),
            "{name}: the refusal names the size: {err}"
        );
        assert!(started.elapsed().as_secs_f64() < 1.0, "{name}: refused only after {:?}", started.elapsed());
    }
}
