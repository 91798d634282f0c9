//! Readers: NIfTI-1 (plain, gzipped, scaled, both endians), MetaImage (local,
//! detached, compressed, big-endian), downsampling, and the names and
//! messages every reader shares, on files written here byte by byte.

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};

use common::written::{expect_ramp, i16_bytes as bytes, ramp};
use flate2::write::GzEncoder;
use flate2::Compression;
use voxray::volume::{DType, ReadOptions, Volume};

/// Why `path` is refused to read with the default options.
fn refusal(path: &Path) -> String {
    match Volume::read(path, &ReadOptions::default()) {
        Ok(v) => panic!("{}: read {:?}", path.display(), v.dims),
        Err(e) => e.to_string(),
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-readers-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A NIfTI-1 single file (.nii, and gzipped .nii.gz) written field by field:
/// sizeof_hdr 348, dim at 40, datatype 70, bitpix 72, pixdim 76,
/// vox_offset 108, scl_slope 112, scl_inter 116, magic "n+1" at 344.
fn nifti_bytes(big: bool, slope: f32, inter: f32) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    let put_i32 = |h: &mut Vec<u8>, at: usize, v: i32| {
        h[at..at + 4].copy_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        })
    };
    let put_i16 = |h: &mut Vec<u8>, at: usize, v: i16| {
        h[at..at + 2].copy_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        })
    };
    let put_f32 = |h: &mut Vec<u8>, at: usize, v: f32| {
        h[at..at + 4].copy_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        })
    };
    put_i32(&mut h, 0, 348);
    for (i, d) in [3i16, 4, 3, 2, 1, 1, 1, 1].into_iter().enumerate() {
        put_i16(&mut h, 40 + 2 * i, d);
    }
    put_i16(&mut h, 70, 4); // int16
    put_i16(&mut h, 72, 16);
    for (i, p) in [1.0f32, 0.5, 0.75, 2.5].into_iter().enumerate() {
        put_f32(&mut h, 76 + 4 * i, p);
    }
    put_f32(&mut h, 108, 352.0);
    put_f32(&mut h, 112, slope);
    put_f32(&mut h, 116, inter);
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend(bytes(&ramp(), big));
    h
}

#[test]
fn nifti_single_file_plain_and_gzipped_with_scaling() {
    for big in [false, true] {
        let path = scratch(&format!("n_{big}.nii"));
        std::fs::write(&path, nifti_bytes(big, 0.0, 0.0)).unwrap();
        expect_ramp(
            &Volume::read(&path, &ReadOptions::default()).unwrap(),
            [0.5, 0.75, 2.5],
        );
    }
    // Gzipped, with scl_slope 2 and scl_inter -1: v' = 2v - 1.
    let path = scratch("n.nii.gz");
    let mut gz = GzEncoder::new(Vec::new(), Compression::default());
    gz.write_all(&nifti_bytes(false, 2.0, -1.0)).unwrap();
    std::fs::write(&path, gz.finish().unwrap()).unwrap();
    let v = Volume::read(&path, &ReadOptions::default()).unwrap();
    let expected: Vec<f32> = ramp().iter().map(|&x| 2.0 * x as f32 - 1.0).collect();
    assert_eq!(v.data, expected);
}

fn metaimage_header(extra: &str) -> String {
    format!(
        "ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nElementSpacing = 0.5 0.5 2\nElementType = MET_SHORT\n{extra}"
    )
}

/// A MetaImage header may hold 200 fields before ElementDataFile; one
/// more and it is refused as a header that never names its data.
#[test]
fn metaimage_headers_hold_at_most_200_fields() {
    let path = scratch("fields.mha");
    for (fillers, reads) in [(195, true), (196, false)] {
        // Five fields of metaimage_header and `fillers` more.
        let extra: String = (0..fillers).map(|i| format!("Comment{i} = x\n")).collect();
        let mut file = metaimage_header(&(extra + "ElementDataFile = LOCAL\n")).into_bytes();
        file.extend(bytes(&ramp(), false));
        std::fs::write(&path, file).unwrap();
        let read = Volume::read(&path, &ReadOptions::default());
        match read {
            Ok(v) => assert!(reads, "{} fields read: {:?}", fillers + 5, v.dims),
            Err(e) => assert!(
                !reads && e.to_string().contains("no ElementDataFile"),
                "{e}"
            ),
        }
    }
}

/// Data compressed nearly as far as deflate goes (a constant 64³: 256 KiB
/// from a few hundred bytes, inside the 1032:1 bound) reads.
#[test]
fn metaimage_compressed_near_deflates_bound_reads() {
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), Compression::best());
    z.write_all(&[7u8; 1 << 18]).unwrap();
    let mut file = b"ObjectType = Image\nNDims = 3\nDimSize = 64 64 64\nElementType = MET_UCHAR\n\
        CompressedData = True\nElementDataFile = LOCAL\n"
        .to_vec();
    file.extend(z.finish().unwrap());
    let path = scratch("mzz.mha");
    std::fs::write(&path, file).unwrap();
    let v = Volume::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!((v.dims, v.value_range()), ([64; 3], (7.0, 7.0)));
}

#[test]
fn metaimage_local_detached_compressed_and_big_endian() {
    // .mha with the data after the header.
    let path = scratch("m.mha");
    let mut file = metaimage_header("Offset = -1 0.5 7\nElementDataFile = LOCAL\n").into_bytes();
    file.extend(bytes(&ramp(), false));
    std::fs::write(&path, file).unwrap();
    let v = Volume::read(&path, &ReadOptions::default()).unwrap();
    expect_ramp(&v, [0.5, 0.5, 2.0]);
    assert_eq!(v.origin, [-1.0, 0.5, 7.0]);
    // .mhd naming a big-endian .raw beside it.
    std::fs::write(scratch("m.raw"), bytes(&ramp(), true)).unwrap();
    let path = scratch("m.mhd");
    std::fs::write(
        &path,
        metaimage_header("BinaryDataByteOrderMSB = True\nElementDataFile = m.raw\n"),
    )
    .unwrap();
    expect_ramp(
        &Volume::read(&path, &ReadOptions::default()).unwrap(),
        [0.5, 0.5, 2.0],
    );
    // zlib-compressed LOCAL data.
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), Compression::default());
    z.write_all(&bytes(&ramp(), false)).unwrap();
    let mut file =
        metaimage_header("CompressedData = True\nElementDataFile = LOCAL\n").into_bytes();
    file.extend(z.finish().unwrap());
    let path = scratch("mz.mha");
    std::fs::write(&path, file).unwrap();
    expect_ramp(
        &Volume::read(&path, &ReadOptions::default()).unwrap(),
        [0.5, 0.5, 2.0],
    );
    // Errors name the problem.
    let path = scratch("bad.mha");
    std::fs::write(&path, "NDims = 2\nElementDataFile = LOCAL\n").unwrap();
    let err = refusal(&path);
    assert!(
        err.contains("NDims = 2") && err.contains("bad.mha"),
        "{err}"
    );
    let path = scratch("short.mha");
    let mut file = metaimage_header("ElementDataFile = LOCAL\n").into_bytes();
    file.extend([0u8; 10]);
    std::fs::write(&path, file).unwrap();
    let err = refusal(&path);
    assert!(err.contains("data ends early"), "{err}");
}

/// `--downsample 2` averages 2³ blocks, partial blocks at the far edges,
/// and doubles the spacing.
#[test]
fn downsample_is_a_box_filter() {
    // 5×2×2: value = x + 10·y + 100·z.
    let data: Vec<f32> = (0..20)
        .map(|i| ((i % 5) + 10 * ((i / 5) % 2) + 100 * (i / 10)) as f32)
        .collect();
    let v = Volume::new([5, 2, 2], [1.0, 1.0, 3.0], DType::F32, data).unwrap();
    let d = v.downsample(2).unwrap();
    assert_eq!(d.dims, [3, 1, 1]);
    assert_eq!(d.spacing, [2.0, 2.0, 6.0]);
    // Blocks x∈{0,1},{2,3},{4}: mean x = 0.5, 2.5, 4; mean y·10 = 5; mean z·100 = 50.
    assert_eq!(d.data, vec![55.5, 57.5, 59.0]);
    assert!(v.downsample(0).is_err());
}

/// Several blocks along every axis (7×5×4 by 3 → 3×2×2): each output voxel
/// is the mean of its block, counted here voxel by voxel; the first block's
/// centre moves the origin (n − 1)/2 = 1 voxel in.
#[test]
fn downsample_places_every_block() {
    let dims = [7u32, 5, 4];
    let value = |x: u32, y: u32, z: u32| (x * x + 7 * y + 31 * z * z) as f32;
    let data: Vec<f32> = (0..dims[2])
        .flat_map(|z| (0..dims[1]).flat_map(move |y| (0..dims[0]).map(move |x| value(x, y, z))))
        .collect();
    let mut v = Volume::new(dims, [1.0, 2.0, 0.5], DType::F32, data).unwrap();
    v.origin = [10.0, 20.0, 30.0];
    let d = v.downsample(3).unwrap();
    assert_eq!(d.dims, [3, 2, 2]);
    assert_eq!(d.origin, [11.0, 22.0, 30.5]);
    for (k, j, i) in (0..2).flat_map(|k| (0..2).flat_map(move |j| (0..3).map(move |i| (k, j, i)))) {
        let (mut sum, mut n) = (0.0f64, 0);
        for z in 3 * k..(3 * k + 3).min(dims[2]) {
            for y in 3 * j..(3 * j + 3).min(dims[1]) {
                for x in 3 * i..(3 * i + 3).min(dims[0]) {
                    sum += value(x, y, z) as f64;
                    n += 1;
                }
            }
        }
        let want = (sum / n as f64) as f32;
        assert_eq!(
            d.at(i as usize, j as usize, k as usize),
            want,
            "block {i},{j},{k}"
        );
    }
}

/// A bare .raw needs its layout: the message says which options give it.
#[test]
fn a_raw_file_without_layout_names_the_options() {
    let dir = std::env::temp_dir().join(format!("voxray-formats-raw-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bare.raw");
    std::fs::write(&path, [0u8; 8]).unwrap();
    let err = refusal(&path);
    assert!(err.contains("--dims X,Y,Z and --dtype"), "{err}");
}

/// A missing file says so in words of its own, once (not the OS's text,
/// which the message used to print twice).
#[test]
fn a_missing_file_is_named_as_missing() {
    let path = std::env::temp_dir().join("voxray-formats-no-such-dir/scan.nrrd");
    let err = refusal(&path);
    assert!(err.ends_with("no such file"), "{err}");
    assert!(!err.contains("os error"), "{err}");
}

/// `{stem}` in output names: the file name less every volume extension.
#[test]
fn file_stems_drop_volume_extensions() {
    use voxray::volume::file_stem;
    assert_eq!(file_stem(Path::new("data/scan.nii.gz")), "scan");
    assert_eq!(file_stem(Path::new("CT.NRRD")), "CT");
    assert_eq!(file_stem(Path::new("a.b.mha")), "a.b");
    assert_eq!(file_stem(Path::new("studies/series")), "series");
    // A name that is only an extension keeps it: a stem is never empty.
    assert_eq!(file_stem(Path::new("data/.nrrd")), ".nrrd");
}

/// NIfTI's scaling as nifti1.h and niftilib apply it: to each stored value
/// (a vector's components before its magnitude); an intercept that is not
/// finite is 0 beside a valid slope; never to colour (RGB24).
#[test]
fn nifti_scaling_is_per_stored_value_and_never_colour() {
    let read_nifti = |name: &str, file: Vec<u8>| {
        let path = scratch(name);
        std::fs::write(&path, file).unwrap();
        Volume::read(&path, &ReadOptions::default()).unwrap()
    };
    let v = read_nifti("nan_inter.nii", nifti_bytes(false, 2.0, f32::NAN));
    let doubled: Vec<f32> = ramp().iter().map(|&x| 2.0 * f32::from(x)).collect();
    assert_eq!(v.data, doubled, "the slope kept, the NaN intercept 0");
    let scaled = |header: &mut Vec<u8>, slope: f32, inter: f32| {
        header[112..116].copy_from_slice(&slope.to_le_bytes());
        header[116..120].copy_from_slice(&inter.to_le_bytes());
    };
    // float32 vectors (dim 5 = 3, planar): component c of voxel n is n + 10c.
    let mut vectors = common::written::Nifti {
        dim5: 3,
        ..common::written::PLAIN
    }
    .header();
    scaled(&mut vectors, 0.5, -4.0);
    let values: Vec<f32> = (0..72)
        .map(|k| (k % 24) as f32 + 10.0 * (k / 24) as f32)
        .collect();
    vectors.extend(common::written::f32_bytes(&values));
    let v = read_nifti("vectors.nii", vectors);
    let expected: Vec<f32> = (0..24)
        .map(|n| {
            let c = |c: f32| 0.5 * (n as f32 + 10.0 * c) - 4.0;
            (c(0.0).powi(2) + c(1.0).powi(2) + c(2.0).powi(2)).sqrt()
        })
        .collect();
    for (got, want) in v.data.iter().zip(&expected) {
        assert!(
            (got - want).abs() < 1e-5,
            "magnitude of the scaled vector: {got} vs {want}"
        );
    }
    // RGB24 (datatype 128) with scl_slope 2: its magnitudes as stored.
    let rgb: Vec<u8> = (0..72).map(|k| k as u8).collect();
    let mut file = common::nifti1([4, 3, 2], (128, 24), [1.0; 3], 352.0, &rgb);
    scaled(&mut file, 2.0, 0.0);
    let v = read_nifti("rgb.nii", file);
    let first = (0f32.powi(2) + 1f32.powi(2) + 2f32.powi(2)).sqrt();
    assert!((v.data[0] - first).abs() < 1e-6, "{} vs {first}", v.data[0]);
}

/// A NIfTI with neither form (qform_code and sform_code 0, the standard's
/// method 1) has its origin at 0, whatever `qoffset` holds.
#[test]
fn a_nifti_without_forms_has_its_origin_at_zero() {
    let mut file = common::written::PLAIN.header();
    for (n, v) in [10f32, 20.0, 30.0].iter().enumerate() {
        file[268 + 4 * n..272 + 4 * n].copy_from_slice(&v.to_le_bytes());
    }
    file.extend(common::written::f32_bytes(&[0.0; 24]));
    let path = scratch("no_forms.nii");
    std::fs::write(&path, file).unwrap();
    let v = Volume::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!(v.origin, [0.0; 3]);
}

/// MetaImage booleans as MetaIO reads them: `1` and `T…` true, `0` and
/// `F…` false; anything else refused naming the field.
#[test]
fn metaimage_booleans_read_as_metaio_reads_them() {
    for (flag, big) in [("1", true), ("T", true), ("0", false), ("False", false)] {
        let path = scratch(&format!("msb_{flag}.mha"));
        let header = format!("BinaryDataByteOrderMSB = {flag}\nElementDataFile = LOCAL\n");
        let mut file = metaimage_header(&header).into_bytes();
        file.extend(bytes(&ramp(), big));
        std::fs::write(&path, file).unwrap();
        let v = Volume::read(&path, &ReadOptions::default()).unwrap();
        expect_ramp(&v, [0.5, 0.5, 2.0]);
    }
    let path = scratch("msb_maybe.mha");
    let mut file =
        metaimage_header("BinaryDataByteOrderMSB = maybe\nElementDataFile = LOCAL\n").into_bytes();
    file.extend(bytes(&ramp(), false));
    std::fs::write(&path, file).unwrap();
    let err = refusal(&path);
    assert!(
        err.contains("MetaImage BinaryDataByteOrderMSB 'maybe' must be True or False"),
        "{err}"
    );
}
