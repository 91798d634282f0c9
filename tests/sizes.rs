//! Size fields past anything voxray reads: every reader, given a header-only
//! file whose sides are 2^31, 2^32 or 2^63, refuses it in one line within a
//! second, before reading data (the product of three sides overflows u64).
//! Sizes a device cannot hold are refused from the header too, before a
//! voxel is read, naming the `--downsample` that would fit.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use voxray::volume::{ReadOptions, SizeLimit, Volume};

mod common;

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

fn refused_quickly(name: &str, bytes: &[u8]) -> String {
    refused_quickly_with(name, bytes, ReadOptions::default())
}

fn refused_quickly_with(name: &str, bytes: &[u8], options: ReadOptions) -> String {
    let path = scratch(name);
    std::fs::write(&path, bytes).unwrap();
    let started = Instant::now();
    let result = Volume::read(&path, &options);
    let took = started.elapsed();
    let err = match result {
        Ok(v) => panic!("{name}: read {} voxels of {:?}", v.voxels(), v.dims),
        Err(e) => e.to_string(),
    };
    assert!(!err.contains('\n'), "{name}: one line, got {err}");
    assert!(took < Duration::from_secs(1), "{name}: took {took:?}");
    err
}

/// A device that takes 100 voxels a side and 10^5 voxels in all: a 200^3
/// header (no data follow it) is refused by every reader from the header,
/// with the smallest factor that fits: 200/4 = 50 per side and 50^3 =
/// 125000 > 10^5, so 5 (40^3 = 64000).
#[test]
fn device_limits_are_checked_from_the_header() {
    let limit = SizeLimit {
        device_side: 100,
        device_voxels: 100_000,
        ..SizeLimit::downsample(1)
    };
    let options = ReadOptions {
        limit: Some(limit),
        ..ReadOptions::default()
    };
    std::fs::write(scratch("none.raw"), b"").unwrap();
    for (name, bytes) in [
        ("200.nrrd", nrrd(200)),
        ("200.mha", metaimage(200)),
        ("200.nii", nifti2(200)),
        ("200.json", sidecar(200, "none.raw")),
    ] {
        let err = refused_quickly_with(name, &bytes, options.clone());
        assert!(err.contains("--downsample 5 would fit"), "{name}: {err}");
        // A sidecar's message names the data file it describes.
        let file = if name.ends_with(".json") {
            "none.raw"
        } else {
            name
        };
        assert!(err.contains(file), "{name}: names the file: {err}");
    }
    // Downsampled by 2 the sides fit (100), the count does not (10^6 > 10^5).
    let err = refused_quickly_with(
        "200-by-2.nrrd",
        &nrrd(200),
        ReadOptions {
            limit: Some(SizeLimit {
                downsample: 2,
                ..limit
            }),
            ..options.clone()
        },
    );
    assert!(err.contains("downsampled by 2 to [100, 100, 100]"), "{err}");
    assert!(err.contains("at most 100000"), "{err}");
    // The host limit is checked before downsampling: 8e6 voxels > 10^6.
    let host = SizeLimit {
        host_voxels: 1_000_000,
        ..SizeLimit::downsample(4)
    };
    let err = refused_quickly_with(
        "host.nrrd",
        &nrrd(200),
        ReadOptions {
            limit: Some(host),
            ..options
        },
    );
    assert!(err.contains("host memory"), "{err}");
}

/// The binary checks lavapipe's own limits (2 GiB heap: a shaded 1024^3
/// needs 10 bytes a voxel) before reading or building anything, when the
/// scene cannot go in pieces instead (shadows: tests/past_the_device.rs).
#[test]
fn the_binary_refuses_before_loading() {
    let raw = scratch("huge.raw");
    std::fs::write(&raw, b"").unwrap();
    let out = scratch("huge.png");
    let raw_args = [
        raw.to_str().unwrap(),
        "--dims",
        "1024,1024,1024",
        "--dtype",
        "u8",
    ];
    let phantom_args = ["--phantom-size", "1024"];
    for args in [&raw_args[..], &phantom_args[..]] {
        let started = Instant::now();
        let mut full = vec!["render", "--shadows", "volume", "-o", out.to_str().unwrap()];
        full.extend_from_slice(args);
        let run = common::voxray(&full);
        let took = started.elapsed();
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("--downsample 2 would fit"), "{args:?}: {err}");
        assert!(took < Duration::from_secs(5), "{args:?}: took {took:?}");
        assert!(!out.exists());
    }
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
