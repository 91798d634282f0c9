//! Readers: NRRD (attached, detached, gzip, both endians, spacing forms) and
//! raw, on files written here byte by byte. (NIfTI-1, MetaImage, downsampling
//! and the names every reader shares: `readers.rs`.)

mod common;

use std::io::Write;
use std::path::PathBuf;

use common::written::{expect_ramp, i16_bytes as bytes, ramp};
use flate2::write::GzEncoder;
use flate2::Compression;
use voxray::volume::{DType, RawLayout, ReadOptions, Volume};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-formats-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn header(extra: &str) -> String {
    format!("NRRD0004\n# a comment\ntype: short\ndimension: 3\nsizes: 4 3 2\n{extra}\n\n")
}

#[test]
fn nrrd_attached_raw_little_endian_with_spacings() {
    let path = scratch("a.nrrd");
    let mut file = header("spacings: 0.5 0.5 2\nencoding: raw\nendian: little").into_bytes();
    file.extend(bytes(&ramp(), false));
    std::fs::write(&path, file).unwrap();
    expect_ramp(
        &Volume::read(&path, &ReadOptions::default()).unwrap(),
        [0.5, 0.5, 2.0],
    );
}

#[test]
fn nrrd_gzip_big_endian_with_flipped_space_directions() {
    let path = scratch("b.nrrd");
    let mut file = header(
        "space: left-posterior-superior\nspace directions: (-0.7,0,0) (0,0.7,0) (0,0,-3)\nencoding: gzip\nendian: big\nspace origin: (1,2,3)",
    )
    .into_bytes();
    let mut gz = GzEncoder::new(Vec::new(), Compression::default());
    gz.write_all(&bytes(&ramp(), true)).unwrap();
    file.extend(gz.finish().unwrap());
    std::fs::write(&path, file).unwrap();
    let v = Volume::read(&path, &ReadOptions::default()).unwrap();
    // x and z run backwards in LPS: voxray turns them, so voxel (i, j, k)
    // is the file's (3 − i, j, 1 − k), and the origin moves to the far corner.
    assert_eq!((v.dims, v.spacing), ([4, 3, 2], [0.7, 0.7, 3.0]));
    let file = ramp();
    for (k, j, i) in itertools_grid([4, 3, 2]) {
        let expected = file[((1 - k) * 3 + j) * 4 + (3 - i)] as f32;
        assert_eq!(v.at(i, j, k), expected, "voxel {i},{j},{k}");
    }
    let o = v.orientation.expect("the file has space directions");
    assert_eq!(o.code(), "RPI");
    let expected_origin = [1.0 - 3.0 * 0.7, 2.0, 3.0 - 3.0];
    for (got, want) in v.origin.iter().zip(expected_origin) {
        assert!((got - want).abs() < 1e-12, "{:?}", v.origin);
    }
}

/// (k, j, i) over a grid, x fastest.
fn itertools_grid(dims: [usize; 3]) -> impl Iterator<Item = (usize, usize, usize)> {
    (0..dims[2])
        .flat_map(move |k| (0..dims[1]).flat_map(move |j| (0..dims[0]).map(move |i| (k, j, i))))
}

#[test]
fn nrrd_detached_header() {
    let data = scratch("c.raw");
    std::fs::write(&data, bytes(&ramp(), false)).unwrap();
    let path = scratch("c.nhdr");
    std::fs::write(
        &path,
        header("encoding: raw\nendian: little\ndata file: c.raw"),
    )
    .unwrap();
    expect_ramp(
        &Volume::read(&path, &ReadOptions::default()).unwrap(),
        [1.0; 3],
    );
}

#[test]
fn nrrd_errors_name_the_problem() {
    let cases: [(&str, Vec<u8>, &str); 5] = [
        (
            "short.nrrd",
            [header("encoding: raw").into_bytes(), vec![0; 10]].concat(),
            "need 48",
        ),
        (
            "oblique.nrrd",
            header("space directions: (1,1,0) (0,1,0) (0,0,1)\nencoding: raw").into_bytes(),
            "oblique",
        ),
        (
            "enc.nrrd",
            header("encoding: bzip2").into_bytes(),
            "unsupported NRRD encoding",
        ),
        (
            "gz.nrrd",
            [
                header("encoding: gzip").into_bytes(),
                vec![0x1f, 0x8b, 8, 0, 0],
            ]
            .concat(),
            "data ends early",
        ),
        (
            "dim.nrrd",
            b"NRRD0004\ntype: float\ndimension: 2\nsizes: 4 4\n\n".to_vec(),
            "dimension 2",
        ),
    ];
    for (name, content, expected) in cases {
        let path = scratch(name);
        std::fs::write(&path, content).unwrap();
        let err = Volume::read(&path, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(expected) && err.contains(name),
            "{name}: {err}"
        );
    }
}

#[test]
fn raw_every_dtype_and_endianness() {
    let values = [0.0f64, 1.0, 2.0, 100.0, 127.0];
    for dtype in [
        DType::U8,
        DType::I8,
        DType::U16,
        DType::I16,
        DType::U32,
        DType::I32,
        DType::F32,
        DType::F64,
    ] {
        for big in [false, true] {
            let mut file = vec![0xAB; 3]; // header bytes to skip
            for &v in &values {
                let b: Vec<u8> = match dtype {
                    DType::U8 => vec![v as u8],
                    DType::I8 => vec![v as i8 as u8],
                    DType::U16 => {
                        if big {
                            (v as u16).to_be_bytes().to_vec()
                        } else {
                            (v as u16).to_le_bytes().to_vec()
                        }
                    }
                    DType::I16 => {
                        if big {
                            (v as i16).to_be_bytes().to_vec()
                        } else {
                            (v as i16).to_le_bytes().to_vec()
                        }
                    }
                    DType::U32 => {
                        if big {
                            (v as u32).to_be_bytes().to_vec()
                        } else {
                            (v as u32).to_le_bytes().to_vec()
                        }
                    }
                    DType::I32 => {
                        if big {
                            (v as i32).to_be_bytes().to_vec()
                        } else {
                            (v as i32).to_le_bytes().to_vec()
                        }
                    }
                    DType::F32 => {
                        if big {
                            (v as f32).to_be_bytes().to_vec()
                        } else {
                            (v as f32).to_le_bytes().to_vec()
                        }
                    }
                    DType::F64 => {
                        if big {
                            v.to_be_bytes().to_vec()
                        } else {
                            v.to_le_bytes().to_vec()
                        }
                    }
                };
                file.extend(b);
            }
            let path = scratch(&format!("v_{}_{big}.raw", dtype.name()));
            std::fs::write(&path, file).unwrap();
            let layout = RawLayout {
                dims: [5, 1, 1],
                dtype,
                spacing: [1.0; 3],
                header_bytes: 3,
                big_endian: big,
                components: 1,
            };
            let v = Volume::read(
                &path,
                &ReadOptions {
                    layout: Some(layout),
                    ..Default::default()
                },
            )
            .unwrap();
            assert_eq!(v.data, values.map(|x| x as f32), "{dtype:?} big={big}");
        }
    }
}

#[test]
fn raw_rejects_nan_voxels_with_a_count() {
    let path = scratch("nan.raw");
    let vals = [1.0f32, f32::NAN, 2.0, f32::INFINITY];
    std::fs::write(
        &path,
        vals.iter()
            .flat_map(|v| v.to_le_bytes())
            .collect::<Vec<u8>>(),
    )
    .unwrap();
    let layout = RawLayout {
        dims: [4, 1, 1],
        dtype: DType::F32,
        spacing: [1.0; 3],
        header_bytes: 0,
        big_endian: false,
        components: 1,
    };
    let err = Volume::read(
        &path,
        &ReadOptions {
            layout: Some(layout),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("2 NaN/Inf voxel(s)") && err.contains("nan.raw"),
        "{err}"
    );
}

#[test]
fn zero_or_negative_spacing_is_rejected() {
    let err = Volume::new([2, 1, 1], [1.0, 0.0, 1.0], DType::F32, vec![0.0; 2]).unwrap_err();
    assert!(err.to_string().contains("spacing"), "{err}");
    let err = Volume::new([2, 1, 1], [1.0, -1.0, 1.0], DType::F32, vec![0.0; 2]).unwrap_err();
    assert!(err.to_string().contains("spacing"), "{err}");
}
