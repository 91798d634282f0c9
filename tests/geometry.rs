//! Orientation on files written here byte by byte: NIfTI-1 and NIfTI-2
//! (sform, qform, .nii.gz, .hdr/.img), NRRD in RAS and LPS, MetaImage with a
//! TransformMatrix. The same patient, however stored, must load into the same
//! LPS grid. (Vector volumes and the NaN policy: `vectors.rs`.)

mod common;

use std::io::Write;
use std::path::PathBuf;

use common::written::{f32_bytes, read, Nifti, PLAIN};
use flate2::write::GzEncoder;
use flate2::Compression;
use voxray::volume::{ReadOptions, Volume};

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
    let said = |v: &Volume| {
        v.warnings
            .iter()
            .any(|w| w.contains("° from its nearest axes, and is shown snapped"))
    };
    assert!(said(&q) && said(&s), "{:?}", q.warnings);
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
