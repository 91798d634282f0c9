//! Impossible or contradictory values are refused naming the field and the
//! value, never replaced silently: NIfTI pixdim, component counts, header
//! sizes past any file, non-finite or out-of-range numbers on the command
//! line, and TF windows that `render` would refuse later.

mod common;

use std::path::PathBuf;

use voxray::volume::{DType, RawLayout, ReadOptions, Volume};

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("contra", name)
}

fn refused(result: voxray::Result<Volume>, message: &str) {
    match result {
        Ok(v) => panic!("accepted {:?} with spacing {:?}", v.dims, v.spacing),
        Err(e) => assert!(e.to_string().contains(message), "'{message}' not in {e}"),
    }
}

/// A single-file NIfTI-1 of 2×2×2 uint8 with `pixdim[1..4]`.
fn nifti(pixdim: [f32; 3]) -> Vec<u8> {
    common::nifti1([2, 2, 2], (2, 8), pixdim, 352.0, &[0, 1, 2, 3, 4, 5, 6, 7])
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

/// An axis of one voxel has no spacing to be wrong: a 4×4×1 NIfTI with
/// pixdim[3] = 0 reads, its z spacing 1 (what no sample ever uses).
#[test]
fn a_single_slice_needs_no_slice_spacing() {
    let path = scratch("slice.nii");
    let file = common::nifti1([4, 4, 1], (2, 8), [0.5, 0.5, 0.0], 352.0, &[7; 16]);
    std::fs::write(&path, file).unwrap();
    let v = Volume::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!((v.dims, v.spacing), ([4, 4, 1], [0.5, 0.5, 1.0]));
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
    // 64 values a voxel are the most: a file of 8 voxels of 64 reads, of 65 does not.
    std::fs::write(&path, [0u8; 8 * 64]).unwrap();
    assert_eq!(Volume::read(&path, &layout(64, 0)).unwrap().components, 64);
    std::fs::write(&path, [0u8; 8 * 65]).unwrap();
    refused(Volume::read(&path, &layout(65, 0)), "components 65");
    std::fs::write(&path, [0u8; 8]).unwrap();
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
        ("--tf-entries", "1"),
        ("--tf-entries", "65537"),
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
        let run = common::voxray(&args);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{flag} {value} accepted");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(!out.exists(), "{flag} {value} wrote {o}");
    }
    // The tables' sizes, where the scene uses them, each named with its range.
    for (flag, value, range) in [
        ("--tf-entries", "1", "[2, 65536]"),
        ("--preint-entries", "4097", "[2, 4096]"),
    ] {
        let args = ["render", "-o", o, "--size", "8x8", "--phantom-size", "8"];
        let args = [&args[..], &["--classification", "preint", flag, value]].concat();
        let run = common::voxray(&args);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(
            stderr.contains(&format!("{flag} {value}: must be in {range}")),
            "{stderr}"
        );
        assert!(!out.exists(), "{flag} {value} wrote {o}");
    }
    let tf = scratch("t.json");
    let args = ["tf", "gray", "--window", "10,0", "-o", tf.to_str().unwrap()];
    let run = common::voxray(&args);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("HI must exceed LO"));
    assert!(!tf.exists());
}

/// A finite f64 past f32's range is named as such, not counted as NaN/Inf;
/// the file's own ±Inf still go to the `--nan` policy.
#[test]
fn doubles_past_the_f32_range_are_named() {
    let path = scratch("big.f64");
    let read = |values: [f64; 8]| {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(&path, bytes).unwrap();
        let layout = RawLayout {
            dims: [2, 2, 2],
            dtype: DType::F64,
            spacing: [1.0; 3],
            header_bytes: 0,
            big_endian: false,
            components: 1,
        };
        Volume::read(
            &path,
            &ReadOptions {
                layout: Some(layout),
                ..ReadOptions::default()
            },
        )
    };
    let big = [0.0, 1.0, 2.0, -1e300, 4.0, 5.0, 6.0, 7.0];
    refused(
        read(big),
        "element 3 is -1e300, beyond the 32-bit float range",
    );
    let inf = [0.0, 1.0, 2.0, f64::INFINITY, 4.0, 5.0, 6.0, 7.0];
    refused(read(inf), "1 NaN/Inf voxel(s), the first at index 3");
    // The largest f32 itself is in range.
    let edge = [0.0, 1.0, 2.0, f32::MAX as f64, 4.0, 5.0, 6.0, 7.0];
    assert_eq!(read(edge).unwrap().data[3], f32::MAX);
}

/// A sidecar's errors name the field; a null spacing (unknown, as the
/// shared sidecars write it) is 1 with a warning that says so.
#[test]
fn sidecar_fields_are_named() {
    std::fs::write(scratch("side.raw"), [0u8; 8]).unwrap();
    let json = scratch("side.json");
    std::fs::write(
        &json,
        r#"{"raw_file": "side.raw", "dims_xyz": [2, null, 2], "dtype": "uint8"}"#,
    )
    .unwrap();
    refused(
        Volume::read(&json, &ReadOptions::default()),
        "dims_xyz[1]: invalid type: null",
    );
    std::fs::write(
        &json,
        r#"{"raw_file": "side.raw", "dims_xyz": [2, 2, 2], "dtype": "uint8", "spacing_xyz": [null, 0.5, null]}"#,
    )
    .unwrap();
    let v = Volume::read(&json, &ReadOptions::default()).unwrap();
    assert_eq!(v.spacing, [1.0, 0.5, 1.0]);
    assert!(
        v.warnings[0].contains("spacing_xyz[0], spacing_xyz[2] null (unknown); assuming 1"),
        "{:?}",
        v.warnings
    );
    // No spacing_xyz at all: 1 mm by the sidecar's definition, nothing to warn of.
    std::fs::write(
        &json,
        r#"{"raw_file": "side.raw", "dims_xyz": [2, 2, 2], "dtype": "uint8"}"#,
    )
    .unwrap();
    let v = Volume::read(&json, &ReadOptions::default()).unwrap();
    assert_eq!(
        (v.spacing, v.warnings.len()),
        ([1.0; 3], 0),
        "{:?}",
        v.warnings
    );
}

/// A side must be a whole number: NRRD `sizes` and MetaImage `DimSize` of
/// 2.5 are refused, not truncated to 2.
#[test]
fn fractional_sizes_are_refused() {
    let nrrd = scratch("half.nrrd");
    std::fs::write(
        &nrrd,
        b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2.5 2 2\nencoding: raw\n\n\0\0\0\0\0\0\0\0\0\0",
    )
    .unwrap();
    refused(Volume::read(&nrrd, &ReadOptions::default()), "sizes");
    let mha = scratch("half.mha");
    std::fs::write(
        &mha,
        b"NDims = 3\nDimSize = 2 2.5 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n\0\0\0\0\0\0\0\0\0\0",
    )
    .unwrap();
    refused(Volume::read(&mha, &ReadOptions::default()), "DimSize");
}
