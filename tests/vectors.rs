//! Vector volumes (NRRD, MetaImage, NIfTI dim 5, raw + sidecar: each
//! component and the magnitude) and the NaN policy, on files written here
//! byte by byte.

mod common;

use std::path::{Path, PathBuf};

use common::written::{f32_bytes, read, Nifti, PLAIN};
use voxray::volume::{Component, NanPolicy, ReadOptions, Volume};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-vectors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A 4×3×2 field of 3-vectors, no two alike.
fn vector_at(i: usize, j: usize, k: usize) -> [f32; 3] {
    [i as f32, 2.0 * j as f32, 2.0 * k as f32 + 1.0]
}

fn expect_vectors(path: &Path, what: &str) {
    let read = |component| {
        self::read(
            path,
            &ReadOptions {
                component,
                ..Default::default()
            },
        )
        .unwrap_or_else(|e| panic!("{what}: {e}"))
    };
    let magnitude = read(Component::Magnitude);
    let second = read(Component::Index(1));
    assert_eq!(magnitude.components, 3, "{what}");
    for k in 0..2 {
        for j in 0..3 {
            for i in 0..4 {
                let v = vector_at(i, j, k);
                let m = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                assert!(
                    (magnitude.at(i, j, k) - m).abs() < 1e-6,
                    "{what} magnitude at {i},{j},{k}"
                );
                assert_eq!(
                    second.at(i, j, k),
                    v[1],
                    "{what} component 1 at {i},{j},{k}"
                );
            }
        }
    }
    let err = self::read(
        path,
        &ReadOptions {
            component: Component::Index(3),
            ..Default::default()
        },
    )
    .map(|_| ())
    .unwrap_err()
    .to_string();
    assert!(err.contains("3 component(s)"), "{what}: {err}");
}

fn interleaved() -> Vec<f32> {
    let mut out = Vec::new();
    for k in 0..2 {
        for j in 0..3 {
            for i in 0..4 {
                out.extend(vector_at(i, j, k));
            }
        }
    }
    out
}

#[test]
fn vector_volumes_in_every_format() {
    // NRRD: a vector axis first (interleaved).
    let nrrd = scratch("vec.nrrd");
    let mut file = b"NRRD0004\ntype: float\ndimension: 4\nsizes: 3 4 3 2\nkinds: vector domain domain domain\nencoding: raw\nendian: little\n\n".to_vec();
    file.extend(f32_bytes(&interleaved()));
    std::fs::write(&nrrd, file).unwrap();
    expect_vectors(&nrrd, "NRRD");

    // MetaImage channels.
    let mha = scratch("vec.mha");
    let mut file = b"NDims = 3\nDimSize = 4 3 2\nElementNumberOfChannels = 3\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n".to_vec();
    file.extend(f32_bytes(&interleaved()));
    std::fs::write(&mha, file).unwrap();
    expect_vectors(&mha, "MetaImage");

    // NIfTI: components along dim 5, each a whole volume (planar).
    let nii = scratch("vec.nii");
    let mut file = Nifti {
        version: 2,
        dim5: 3,
        sform: None,
        qform: None,
        pixdim: [1.0; 3],
        single_file: true,
    }
    .header();
    let planes: Vec<f32> = (0..3)
        .flat_map(|c| {
            interleaved()
                .into_iter()
                .skip(c)
                .step_by(3)
                .collect::<Vec<_>>()
        })
        .collect();
    file.extend(f32_bytes(&planes));
    std::fs::write(&nii, file).unwrap();
    expect_vectors(&nii, "NIfTI");

    // Raw with a JSON sidecar naming its components.
    std::fs::write(scratch("vec.raw"), f32_bytes(&interleaved())).unwrap();
    let json = scratch("vec.json");
    std::fs::write(
        &json,
        r#"{"raw_file": "vec.raw", "dims_xyz": [4, 3, 2], "dtype": "float32", "components": 3}"#,
    )
    .unwrap();
    expect_vectors(&json, "raw + sidecar");
    expect_vectors(&scratch("vec.raw"), "raw found beside its sidecar");
}

#[test]
fn nan_voxels_are_refused_or_mapped_by_policy() {
    let path = scratch("nan.nrrd");
    let mut values: Vec<f32> = (0..24).map(|v| v as f32).collect();
    values[3] = f32::NAN;
    values[5] = f32::NAN;
    values[7] = f32::INFINITY;
    let mut file =
        b"NRRD0004\ntype: float\ndimension: 3\nsizes: 4 3 2\nencoding: raw\nendian: little\n\n"
            .to_vec();
    file.extend(f32_bytes(&values));
    std::fs::write(&path, file).unwrap();
    let err = read(&path, &ReadOptions::default())
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("3 NaN/Inf voxel(s), the first at index 3"),
        "{err}"
    );
    let read = |nan| {
        read(
            &path,
            &ReadOptions {
                nan,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let zero = read(NanPolicy::Value(0.0));
    assert_eq!(zero.non_finite, 3);
    assert_eq!((zero.data[3], zero.data[5]), (0.0, 0.0));
    assert_eq!(zero.data[7], 23.0, "+Inf becomes the largest finite value");
    let min = read(NanPolicy::Min);
    assert_eq!((min.data[3], min.data[7]), (0.0, 23.0));
    let other = read(NanPolicy::Value(-7.5));
    assert_eq!(other.data[5], -7.5);
    assert_eq!(other.value_range(), (-7.5, 23.0));
}

/// Planar components stream through in chunks of 2^18 values: with three
/// planes of 64·64·40 = 163840 voxels the second chunk starts inside the
/// second plane and runs into the third, and each part must land in its own.
#[test]
fn planar_components_across_chunk_boundaries() {
    let plane = 64 * 64 * 40;
    let value = |c: usize, i: usize| ((c + 1) * i + c) as f32;
    let values: Vec<f32> = (0..3 * plane)
        .map(|n| value(n / plane, n % plane))
        .collect();
    let path = scratch("planes.nrrd");
    let mut file = b"NRRD0004\ntype: float\ndimension: 4\nsizes: 64 64 40 3\nkinds: domain domain domain vector\nencoding: raw\nendian: little\n\n".to_vec();
    file.extend(f32_bytes(&values));
    std::fs::write(&path, file).unwrap();
    let read = |component| {
        let options = ReadOptions {
            component,
            ..ReadOptions::default()
        };
        read(&path, &options).unwrap().data
    };
    for c in 1..3 {
        let got = read(Component::Index(c as u32));
        assert!((0..plane).all(|i| got[i] == value(c, i)), "component {c}");
    }
    let magnitude = read(Component::Magnitude);
    assert!((0..plane).all(|i| {
        let [a, b, c] = [0, 1, 2].map(|c| value(c, i));
        magnitude[i] == (a * a + b * b + c * c).sqrt()
    }));
}

/// A single-file NIfTI-1 of 4×3×2 voxels, each a vector of `components`
/// zeros.
fn nifti_vector(components: i64) -> voxray::Result<Volume> {
    let path = scratch(&format!("v{components}.nii"));
    let mut file = Nifti {
        dim5: components,
        ..PLAIN
    }
    .header();
    file.extend(vec![0u8; 24 * components as usize * 4]);
    std::fs::write(&path, file).unwrap();
    read(&path, &ReadOptions::default())
}

/// A NIfTI vector of 64 components reads, each voxel's components kept;
/// one of 65 is refused (at most 64).
#[test]
fn nifti_vectors_hold_at_most_64_components() {
    let v = nifti_vector(64).unwrap();
    assert_eq!((v.dims, v.components), ([4, 3, 2], 64));
    let err = nifti_vector(65).unwrap_err().to_string();
    assert!(err.contains("65 components (at most 64)"), "{err}");
}

/// A 4D NRRD with neither `kinds` nor `space directions` has its vector
/// axis first (teem's default for an unlabelled 4D array here); a space
/// direction of zero length is refused naming it.
#[test]
fn nrrd_vector_axis_default_and_zero_directions() {
    let path = scratch("plain4d.nrrd");
    let mut file =
        b"NRRD0004\ntype: float\ndimension: 4\nsizes: 3 4 3 2\nencoding: raw\nendian: little\n\n"
            .to_vec();
    file.extend(f32_bytes(&interleaved()));
    std::fs::write(&path, file).unwrap();
    expect_vectors(&path, "unlabelled 4D NRRD");
    let path = scratch("flat.nrrd");
    let mut file = b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nspace: left-posterior-superior\nspace directions: (1,0,0) (0,0,0) (0,0,1)\nencoding: raw\n\n".to_vec();
    file.extend([0u8; 8]);
    std::fs::write(&path, file).unwrap();
    let err = read(&path, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("has no length"), "{err}");
}
