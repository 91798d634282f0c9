//! Orientation, vector volumes and the NaN policy, on files written here byte
//! by byte: NIfTI-1 and NIfTI-2 (sform, qform, .nii.gz, .hdr/.img), NRRD in
//! RAS and LPS, MetaImage with a TransformMatrix, raw with a JSON sidecar.
//! The same patient, however stored, must load into the same LPS grid.

use std::io::Write;
use std::path::{Path, PathBuf};

use flate2::write::GzEncoder;
use flate2::Compression;
use voxray::volume::{open, Component, NanPolicy, ReadOptions, Source, Volume, Voxels};

/// `Volume::read`, checked against the same file opened with its voxels
/// left in place (`volume::open`; the formats that cannot are read whole):
/// the same grid, frame, values, range and NaN count, or the same refusal.
fn read(path: &Path, options: &ReadOptions) -> voxray::Result<Volume> {
    let whole = Volume::read(path, options);
    let in_place = ReadOptions {
        in_place: true,
        ..options.clone()
    };
    match (&whole, open(path, &in_place)) {
        (Ok(v), Ok(source)) => {
            let values = source.read_box([0; 3], v.dims).unwrap();
            assert!(
                values == v.data,
                "{}: other voxels in place",
                path.display()
            );
            assert_eq!(source.value_range(), v.value_range(), "{}", path.display());
            if let Source::Disk(s) = &source {
                let grid = (s.placement.dims, s.placement.spacing, s.placement.origin);
                assert_eq!(grid, (v.dims, v.spacing, v.origin), "{}", path.display());
                assert_eq!(s.orientation, v.orientation, "{}", path.display());
                assert_eq!(s.non_finite, v.non_finite, "{}", path.display());
            }
        }
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (a, b) => panic!(
            "{}: {:?} whole, {:?} in place",
            path.display(),
            a.as_ref().err(),
            b.err()
        ),
    }
    whole
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-geometry-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

const DIMS: [usize; 3] = [4, 3, 2];

/// The reference patient in LPS, x fastest: every voxel a distinct value.
fn lps_value(i: usize, j: usize, k: usize) -> f32 {
    (100 * k + 10 * j + i) as f32
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The reference stored with axis i running toward the patient's Right and
/// j toward Anterior (radiological NIfTI "RAS"): file voxel (i, j, k) is
/// LPS voxel (3 − i, 2 − j, k).
fn stored_ras() -> Vec<f32> {
    let mut v = Vec::new();
    for k in 0..DIMS[2] {
        for j in 0..DIMS[1] {
            for i in 0..DIMS[0] {
                v.push(lps_value(DIMS[0] - 1 - i, DIMS[1] - 1 - j, k));
            }
        }
    }
    v
}

fn expect_reference(v: &Volume, what: &str) {
    assert_eq!(v.dims, [4, 3, 2], "{what}");
    for k in 0..DIMS[2] {
        for j in 0..DIMS[1] {
            for i in 0..DIMS[0] {
                assert_eq!(
                    v.at(i, j, k),
                    lps_value(i, j, k),
                    "{what}: voxel {i},{j},{k}"
                );
            }
        }
    }
}

/// A NIfTI header (version 1 or 2) for float32 `dims` with the given
/// sform/qform; `dim5` > 1 makes a vector volume.
struct Nifti {
    version: u8,
    dim5: i64,
    sform: Option<[[f64; 4]; 3]>,
    qform: Option<([f64; 3], f64)>,
    pixdim: [f64; 3],
    single_file: bool,
}

impl Nifti {
    fn header(&self) -> Vec<u8> {
        let rank = if self.dim5 > 1 { 5 } else { 3 };
        let dim = [rank, 4, 3, 2, 1, self.dim5, 1, 1];
        let qfac = self.qform.map_or(1.0, |q| q.1);
        let pixdim = [
            qfac,
            self.pixdim[0],
            self.pixdim[1],
            self.pixdim[2],
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        let mut h;
        let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
        if self.version == 1 {
            h = vec![0u8; 352];
            put(&mut h, 0, &348i32.to_le_bytes());
            for (n, d) in dim.iter().enumerate() {
                put(&mut h, 40 + 2 * n, &(*d as i16).to_le_bytes());
            }
            put(&mut h, 70, &16i16.to_le_bytes());
            put(&mut h, 72, &32i16.to_le_bytes());
            for (n, p) in pixdim.iter().enumerate() {
                put(&mut h, 76 + 4 * n, &(*p as f32).to_le_bytes());
            }
            let offset = if self.single_file { 352.0f32 } else { 0.0 };
            put(&mut h, 108, &offset.to_le_bytes());
            if let Some((q, _)) = self.qform {
                put(&mut h, 252, &1i16.to_le_bytes());
                for (n, v) in q.iter().enumerate() {
                    put(&mut h, 256 + 4 * n, &(*v as f32).to_le_bytes());
                }
            }
            if let Some(s) = self.sform {
                put(&mut h, 254, &2i16.to_le_bytes());
                for (r, row) in s.iter().enumerate() {
                    for (c, v) in row.iter().enumerate() {
                        put(&mut h, 280 + 16 * r + 4 * c, &(*v as f32).to_le_bytes());
                    }
                }
            }
            put(
                &mut h,
                344,
                if self.single_file { b"n+1\0" } else { b"ni1\0" },
            );
        } else {
            h = vec![0u8; 544];
            put(&mut h, 0, &540i32.to_le_bytes());
            put(
                &mut h,
                4,
                if self.single_file {
                    b"n+2\0\r\n\x1a\n"
                } else {
                    b"ni2\0\r\n\x1a\n"
                },
            );
            put(&mut h, 12, &16i16.to_le_bytes());
            put(&mut h, 14, &32i16.to_le_bytes());
            for (n, d) in dim.iter().enumerate() {
                put(&mut h, 16 + 8 * n, &d.to_le_bytes());
            }
            for (n, p) in pixdim.iter().enumerate() {
                put(&mut h, 104 + 8 * n, &p.to_le_bytes());
            }
            let offset: i64 = if self.single_file { 544 } else { 0 };
            put(&mut h, 168, &offset.to_le_bytes());
            if let Some((q, _)) = self.qform {
                put(&mut h, 344, &1i32.to_le_bytes());
                for (n, v) in q.iter().enumerate() {
                    put(&mut h, 352 + 8 * n, &v.to_le_bytes());
                }
            }
            if let Some(s) = self.sform {
                put(&mut h, 348, &2i32.to_le_bytes());
                for (r, row) in s.iter().enumerate() {
                    for (c, v) in row.iter().enumerate() {
                        put(&mut h, 400 + 32 * r + 8 * c, &v.to_le_bytes());
                    }
                }
            }
        }
        if !self.single_file {
            h.truncate(if self.version == 1 { 348 } else { 540 });
        }
        h
    }
}

/// sform in RAS (NIfTI's world): i runs toward the patient's Right (+x),
/// j Anterior (+y), k Superior with 2 mm slices; first voxel at RAS
/// (−10, −20, 30). That is `stored_ras()`'s layout.
const RAS_SFORM: [[f64; 4]; 3] = [
    [1.0, 0.0, 0.0, -10.0],
    [0.0, 1.0, 0.0, -20.0],
    [0.0, 0.0, 2.0, 30.0],
];

#[test]
fn nifti_1_and_2_in_ras_load_into_lps() {
    for version in [1u8, 2] {
        let header = Nifti {
            version,
            dim5: 1,
            sform: Some(RAS_SFORM),
            qform: None,
            pixdim: [1.0, 1.0, 2.0],
            single_file: true,
        };
        let path = scratch(&format!("ras{version}.nii"));
        let mut file = header.header();
        file.extend(f32_bytes(&stored_ras()));
        std::fs::write(&path, &file).unwrap();
        let v = read(&path, &ReadOptions::default()).unwrap();
        expect_reference(&v, &format!("NIfTI-{version}"));
        assert_eq!(v.spacing, [1.0, 1.0, 2.0]);
        assert_eq!(v.orientation.map(|o| o.code()).as_deref(), Some("RAS"));
        // LPS of the new first voxel: RAS (−10 + 3, −20 + 2, 30) with x, y negated.
        assert_eq!(v.origin, [7.0, 18.0, 30.0], "NIfTI-{version} origin");

        // The same file gzipped, and as a .hdr/.img pair.
        let gz_path = scratch(&format!("ras{version}.nii.gz"));
        let mut gz = GzEncoder::new(Vec::new(), Compression::default());
        gz.write_all(&file).unwrap();
        std::fs::write(&gz_path, gz.finish().unwrap()).unwrap();
        let g = read(&gz_path, &ReadOptions::default()).unwrap();
        assert_eq!(g.data, v.data, "NIfTI-{version} .nii.gz");
        let pair = Nifti {
            single_file: false,
            ..header
        };
        let hdr = scratch(&format!("pair{version}.hdr"));
        std::fs::write(&hdr, pair.header()).unwrap();
        std::fs::write(
            scratch(&format!("pair{version}.img")),
            f32_bytes(&stored_ras()),
        )
        .unwrap();
        let p = read(&hdr, &ReadOptions::default()).unwrap();
        assert_eq!(p.data, v.data, "NIfTI-{version} .hdr/.img");
    }
}

#[test]
fn nifti_qform_with_qfac_flips_k() {
    // Quaternion (0, 0, 1) is 180° about z: i → −x (Left), j → −y
    // (Posterior) in RAS, and qfac = −1 sends k → −z (Inferior). In LPS
    // only k is reversed: file voxel (i, j, k) is LPS voxel (i, j, 1 − k).
    // NIfTI-1 and NIfTI-2 (whose quaternion is f64 at byte 352).
    for version in [1u8, 2] {
        let header = Nifti {
            version,
            dim5: 1,
            sform: None,
            qform: Some(([0.0, 0.0, 1.0], -1.0)),
            pixdim: [1.0, 1.0, 1.0],
            single_file: true,
        };
        let mut stored = Vec::new();
        for k in 0..2 {
            for j in 0..3 {
                for i in 0..4 {
                    stored.push(lps_value(i, j, 1 - k));
                }
            }
        }
        let path = scratch(&format!("qform{version}.nii"));
        let mut file = header.header();
        file.extend(f32_bytes(&stored));
        std::fs::write(&path, file).unwrap();
        let v = read(&path, &ReadOptions::default()).unwrap();
        let code = v.orientation.map(|o| o.code());
        assert_eq!(code.as_deref(), Some("LPI"), "NIfTI-{version}");
        expect_reference(&v, "qform");
    }
}

/// Quaternion (0, 1, 0) is 180° about y: i → −x (Left), j → +y
/// (Anterior), k → −z (Inferior), so the file's axes are LAI; every term
/// of the rotation's last row counts (its c² is what turns k around).
#[test]
fn nifti_qform_about_y_turns_i_and_k() {
    let header = Nifti {
        version: 1,
        dim5: 1,
        sform: None,
        qform: Some(([0.0, 1.0, 0.0], 1.0)),
        pixdim: [1.0, 1.0, 1.0],
        single_file: true,
    };
    let path = scratch("qform_y.nii");
    let mut file = header.header();
    file.extend(f32_bytes(&stored_ras()));
    std::fs::write(&path, file).unwrap();
    let v = read(&path, &ReadOptions::default()).unwrap();
    assert_eq!(v.orientation.map(|o| o.code()).as_deref(), Some("LAI"));
}

#[test]
fn nrrd_in_ras_and_metaimage_with_a_permuting_matrix_load_into_lps() {
    // NRRD in RAS whose axes run R, A, S: the same storage as the NIfTI.
    let path = scratch("ras.nrrd");
    let mut file = b"NRRD0004\ntype: float\ndimension: 3\nsizes: 4 3 2\nspace: right-anterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,1)\nencoding: raw\nendian: little\n\n".to_vec();
    file.extend(f32_bytes(&stored_ras()));
    std::fs::write(&path, file).unwrap();
    let v = read(&path, &ReadOptions::default()).unwrap();
    expect_reference(&v, "NRRD RAS");
    // The same storage in LAS: i along −L (Right), j along +A.
    let path = scratch("las.nrrd");
    let mut file = b"NRRD0004\ntype: float\ndimension: 3\nsizes: 4 3 2\nspace: left-anterior-superior\nspace directions: (-1,0,0) (0,1,0) (0,0,1)\nencoding: raw\nendian: little\n\n".to_vec();
    file.extend(f32_bytes(&stored_ras()));
    std::fs::write(&path, file).unwrap();
    expect_reference(&read(&path, &ReadOptions::default()).unwrap(), "NRRD LAS");

    // MetaImage (LPS) whose i axis runs along z, j along x, k along y:
    // file dims (2, 4, 3), file voxel (a, b, c) = LPS voxel (b, c, a).
    let mut stored = Vec::new();
    for c in 0..3 {
        for b in 0..4 {
            for a in 0..2 {
                stored.push(lps_value(b, c, a));
            }
        }
    }
    let mha = scratch("perm.mha");
    let mut file = b"ObjectType = Image\nNDims = 3\nDimSize = 2 4 3\nElementType = MET_FLOAT\nElementSpacing = 3 1 2\nTransformMatrix = 0 0 1 1 0 0 0 1 0\nElementDataFile = LOCAL\n".to_vec();
    file.extend(f32_bytes(&stored));
    std::fs::write(&mha, file).unwrap();
    let m = read(&mha, &ReadOptions::default()).unwrap();
    expect_reference(&m, "MetaImage permuted");
    assert_eq!(m.spacing, [1.0, 2.0, 3.0], "spacing follows the axes");
    assert_eq!(m.orientation.map(|o| o.code()).as_deref(), Some("SLP"));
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

/// A single-file NIfTI-1 of float32 4×3×2 voxels, no sform or qform.
const PLAIN: Nifti = Nifti {
    version: 1,
    dim5: 1,
    sform: None,
    qform: None,
    pixdim: [1.0; 3],
    single_file: true,
};

/// `nifti` (version 1) holding 0…23, with `qoffset` written into its
/// header, read.
fn read_counting(name: &str, nifti: Nifti, qoffset: Option<[f32; 3]>) -> Volume {
    let path = scratch(name);
    let mut file = nifti.header();
    for (n, v) in qoffset.iter().flatten().enumerate() {
        file[268 + 4 * n..272 + 4 * n].copy_from_slice(&v.to_le_bytes());
    }
    file.extend(f32_bytes(&(0..24).map(|v| v as f32).collect::<Vec<_>>()));
    std::fs::write(&path, file).unwrap();
    read(&path, &ReadOptions::default()).unwrap()
}

/// A qform quaternion about an oblique axis (b, c, d all non-zero) and the
/// sform holding the same rotation — computed here as q v q* by Hamilton
/// products, not from the qform matrix formula — give the same grid and the
/// same tilt.
#[test]
fn an_oblique_qform_equals_its_sform() {
    let (b, c, d) = (0.08, -0.12, 0.1);
    let a = (1.0f64 - (b * b + c * c + d * d)).sqrt();
    let mul = |p: [f64; 4], q: [f64; 4]| {
        [
            p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
            p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
            p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
            p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
        ]
    };
    let rotate = |v: [f64; 3]| {
        let r = mul(mul([a, b, c, d], [0.0, v[0], v[1], v[2]]), [a, -b, -c, -d]);
        [r[1], r[2], r[3]]
    };
    let columns = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]].map(rotate);
    let sform = std::array::from_fn(|row| [columns[0][row], columns[1][row], columns[2][row], 0.0]);
    let qform = Some(([b, c, d], 1.0));
    let q = read_counting("oblique_q.nii", Nifti { qform, ..PLAIN }, None);
    let sform = Some(sform);
    let s = read_counting("oblique_s.nii", Nifti { sform, ..PLAIN }, None);
    assert_eq!(q.data, s.data);
    let (oq, os) = (q.orientation.unwrap(), s.orientation.unwrap());
    assert_eq!(oq.code(), os.code());
    assert!(oq.tilt_degrees > 5.0, "{}", oq.tilt_degrees);
    assert!(
        (oq.tilt_degrees - os.tilt_degrees).abs() < 1e-3,
        "{} {}",
        oq.tilt_degrees,
        os.tilt_degrees
    );
}

/// A qform of 90° about x (b = sin 45°): i runs Right, j Superior, k
/// Posterior, as the sform with those columns says; and the qform's
/// offset (x, y and z) places the first voxel.
#[test]
fn a_quarter_turn_qform_equals_its_sform_and_keeps_its_offset() {
    let b = std::f64::consts::FRAC_1_SQRT_2;
    let sform = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, -1.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
    ];
    let qform = Some(([b, 0.0, 0.0], 1.0));
    let q = read_counting("quarter_q.nii", Nifti { qform, ..PLAIN }, None);
    let s = read_counting(
        "quarter_s.nii",
        Nifti {
            sform: Some(sform),
            ..PLAIN
        },
        None,
    );
    assert_eq!(q.data, s.data);
    let code = |v: &Volume| v.orientation.map(|o| o.code());
    assert_eq!(code(&q), code(&s));
    let identity = Nifti {
        qform: Some(([0.0; 3], 1.0)),
        ..PLAIN
    };
    let moved = read_counting("offset_q.nii", identity, Some([10.0, 20.0, 30.0]));
    // LPS of the turned grid's first voxel: RAS (10 + 3, 20 + 2, 30), x and y negated.
    assert_eq!(moved.origin, [-13.0, -22.0, 30.0]);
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

/// A NRRD whose frame is not anatomical (`space: 3D-right-handed`) keeps
/// plain axis letters: its orientation says +x/−x, not LPS.
#[test]
fn a_non_anatomical_frame_keeps_plain_axes() {
    let path = scratch("plain_frame.nrrd");
    let mut file = b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nspace: 3D-right-handed\nspace directions: (-1,0,0) (0,1,0) (0,0,1)\nencoding: raw\n\n".to_vec();
    file.extend([0u8, 1, 2, 3, 4, 5, 6, 7]);
    std::fs::write(&path, file).unwrap();
    let v = read(&path, &ReadOptions::default()).unwrap();
    let o = v.orientation.expect("directions give an orientation");
    assert!(!o.anatomical);
    assert!(o.code().contains('x'), "{}", o.code());
}
