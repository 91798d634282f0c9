//! Size fields past anything voxray reads: every reader, given a header-only
//! file whose sides are 2^31, 2^32 or 2^63, refuses it in one line within a
//! second, before reading data (the product of three sides overflows u64).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use voxray::volume::{ReadOptions, Volume};

const SIDES: [u64; 3] = [1 << 31, 1 << 32, 1 << 63];

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-sizes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn nrrd(n: u64) -> Vec<u8> {
    format!("NRRD0004\ntype: uchar\ndimension: 3\nsizes: {n} {n} {n}\nencoding: raw\n\n")
        .into_bytes()
}

fn metaimage(n: u64) -> Vec<u8> {
    format!("ObjectType = Image\nNDims = 3\nDimSize = {n} {n} {n}\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n").into_bytes()
}

/// A NIfTI-2 header (540 bytes + extension flag), uint8, `n` voxels a side.
fn nifti2(n: u64) -> Vec<u8> {
    let mut h = vec![0u8; 544];
    h[0..4].copy_from_slice(&540i32.to_le_bytes());
    h[4..12].copy_from_slice(b"n+2\0\r\n\x1a\n");
    h[12..14].copy_from_slice(&2i16.to_le_bytes()); // DT_UINT8
    h[14..16].copy_from_slice(&8i16.to_le_bytes());
    let dim = [3, n as i64, n as i64, n as i64, 1, 1, 1, 1];
    for (i, d) in dim.iter().enumerate() {
        h[16 + 8 * i..24 + 8 * i].copy_from_slice(&d.to_le_bytes());
    }
    for i in 0..8 {
        h[104 + 8 * i..112 + 8 * i].copy_from_slice(&1f64.to_le_bytes());
    }
    h[168..176].copy_from_slice(&544i64.to_le_bytes());
    h
}

fn sidecar(n: u64, data: &str) -> Vec<u8> {
    format!("{{\"raw_file\": \"{data}\", \"dims_xyz\": [{n}, {n}, {n}], \"dtype\": \"uint8\"}}")
        .into_bytes()
}

fn refused_quickly(name: &str, bytes: &[u8]) {
    let path = scratch(name);
    std::fs::write(&path, bytes).unwrap();
    let started = Instant::now();
    let result = Volume::read(&path, &ReadOptions::default());
    let took = started.elapsed();
    let err = match result {
        Ok(v) => panic!("{name}: read {} voxels of {:?}", v.voxels(), v.dims),
        Err(e) => e.to_string(),
    };
    assert!(!err.contains('\n'), "{name}: one line, got {err}");
    assert!(took < Duration::from_secs(1), "{name}: took {took:?}");
}

#[test]
fn oversized_headers_are_refused_in_one_line() {
    std::fs::write(scratch("empty.raw"), b"").unwrap();
    for n in SIDES {
        refused_quickly(&format!("{n}.nrrd"), &nrrd(n));
        refused_quickly(&format!("{n}.mha"), &metaimage(n));
        refused_quickly(&format!("{n}.nii"), &nifti2(n));
        refused_quickly(&format!("{n}.json"), &sidecar(n, "empty.raw"));
    }
}

/// Three sides whose product wraps u64 to 0 (2^32·2^32·2^32 = 2^96) must not
/// count as an empty volume.
#[test]
fn voxel_counts_do_not_wrap() {
    let err = voxray::volume::voxel_count([u32::MAX; 3]).unwrap_err();
    assert!(err.to_string().contains("voxels"), "{err}");
    let err = voxray::volume::voxel_count([1 << 31, 1 << 31, 4]).unwrap_err();
    assert!(err.to_string().contains("voxels"), "{err}");
    assert_eq!(voxray::volume::voxel_count([2, 3, 4]).unwrap(), 24);
}
