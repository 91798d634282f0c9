//! Impossible or contradictory values are refused naming the field and the
//! value, never replaced silently: NIfTI pixdim, component counts, header
//! sizes past any file, non-finite or out-of-range numbers on the command
//! line, and TF windows that `render` would refuse later.

use std::path::PathBuf;
use std::process::Command;

use voxray::volume::{DType, RawLayout, ReadOptions, Volume};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-contra-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    let _ = std::fs::remove_file(&path);
    path
}

fn refused(result: voxray::Result<Volume>, message: &str) {
    match result {
        Ok(v) => panic!("accepted {:?} with spacing {:?}", v.dims, v.spacing),
        Err(e) => assert!(e.to_string().contains(message), "'{message}' not in {e}"),
    }
}

/// A single-file NIfTI-1 of 2×2×2 uint8 with `pixdim[1..4]`.
fn nifti(pixdim: [f32; 3]) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    for (i, d) in [3i16, 2, 2, 2, 1, 1, 1, 1].into_iter().enumerate() {
        h[40 + 2 * i..42 + 2 * i].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&2i16.to_le_bytes());
    h[72..74].copy_from_slice(&8i16.to_le_bytes());
    for (i, p) in [1.0f32, pixdim[0], pixdim[1], pixdim[2]].iter().enumerate() {
        h[76 + 4 * i..80 + 4 * i].copy_from_slice(&p.to_le_bytes());
    }
    h[108..112].copy_from_slice(&352f32.to_le_bytes());
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend([0u8, 1, 2, 3, 4, 5, 6, 7]);
    h
}

#[test]
fn nifti_spacing_must_be_real() {
    for bad in [f32::NAN, 0.0, f32::INFINITY] {
        let path = scratch("pixdim.nii");
        std::fs::write(&path, nifti([1.0, bad, 1.0])).unwrap();
        refused(Volume::read(&path, &ReadOptions::default()), "pixdim[2]");
    }
    let path = scratch("good.nii");
    std::fs::write(&path, nifti([0.5, 2.0, 3.0])).unwrap();
    let v = Volume::read(&path, &ReadOptions::default()).unwrap();
    let mut spacing = v.spacing;
    spacing.sort_by(f64::total_cmp);
    assert_eq!(spacing, [0.5, 2.0, 3.0]);
}

#[test]
fn component_counts_and_header_sizes_are_checked() {
    let path = scratch("v.raw");
    std::fs::write(&path, [0u8; 8]).unwrap();
    let layout = |components, header_bytes| ReadOptions {
        layout: Some(RawLayout {
            dims: [2, 2, 2],
            dtype: DType::U8,
            spacing: [1.0; 3],
            header_bytes,
            big_endian: false,
            components,
        }),
        ..ReadOptions::default()
    };
    refused(Volume::read(&path, &layout(0, 0)), "components 0");
    let err = Volume::read(&path, &layout(1, u64::MAX))
        .unwrap_err()
        .to_string();
    assert!(err.contains("past any file"), "{err}");
    let sidecar = scratch("v.json");
    std::fs::write(
        &sidecar,
        br#"{"raw_file": "v.raw", "dims_xyz": [2, 2, 2], "dtype": "uint8", "components": 0}"#,
    )
    .unwrap();
    refused(
        Volume::read(&sidecar, &ReadOptions::default()),
        "components 0",
    );
}

#[test]
fn command_line_numbers_are_finite_and_in_range() {
    let out = scratch("x.png");
    let o = out.to_str().unwrap();
    for (flag, value) in [
        ("--azimuth", "nan"),
        ("--elevation", "inf"),
        ("--zoom", "NaN"),
        ("--early-exit", "2"),
        ("--step", "inf"),
        ("--ambient", "1e40"),
    ] {
        let args = [
            "render",
            "-o",
            o,
            "--size",
            "8x8",
            "--phantom-size",
            "8",
            flag,
            value,
        ];
        let run = Command::new(env!("CARGO_BIN_EXE_voxray"))
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{flag} {value} accepted");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(!out.exists(), "{flag} {value} wrote {o}");
    }
    let tf = scratch("t.json");
    let args = ["tf", "gray", "--window", "10,0", "-o", tf.to_str().unwrap()];
    let run = Command::new(env!("CARGO_BIN_EXE_voxray"))
        .args(args)
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("HI must exceed LO"));
    assert!(!tf.exists());
}
