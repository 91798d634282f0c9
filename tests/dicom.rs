//! The DICOM reader on series written for the purpose (tests/common/dicom.rs):
//! slices ordered by position whatever their file names, folders with other
//! files and several series, and every contradiction refused naming the
//! field and its value — checked from the headers, before any pixels.

mod common;

use std::path::{Path, PathBuf};

use common::dicom::{patch_pixel_length, refused, Dicom, COLUMNS, ROWS};
use dicom_core::VR;
use dicom_dictionary_std::tags;
use voxray::volume::{ReadOptions, SizeLimit, Volume};

fn folder(test: &str, slices: &[(&str, Dicom)]) -> PathBuf {
    common::dicom::folder("dicom", test, slices)
}

fn read(path: &Path) -> voxray::Result<Volume> {
    Volume::read(path, &ReadOptions::default())
}

/// Three slices 2 mm apart, named out of order: stacked by position, the
/// spacing from the positions and Pixel Spacing (x = column spacing).
#[test]
fn a_series_is_ordered_by_position() {
    let dir = folder(
        "ordered",
        &[
            ("b.dcm", Dicom::slice(0.0, "1.2.3")),
            ("a.dcm", Dicom::slice(4.0, "1.2.3")),
            ("c.dcm", Dicom::slice(2.0, "1.2.3")),
        ],
    );
    let v = read(&dir).unwrap();
    assert_eq!(v.dims, [COLUMNS as u32, ROWS as u32, 3]);
    assert_eq!(v.spacing, [0.5, 0.7, 2.0]);
    for (k, z) in [0.0, 2.0, 4.0].iter().enumerate() {
        for j in 0..ROWS {
            for i in 0..COLUMNS {
                let expected = 100.0 * z + 10.0 * j as f64 + i as f64;
                assert_eq!(v.at(i, j, k) as f64, expected, "voxel {i},{j},{k}");
            }
        }
    }
    assert!(v.warnings.is_empty(), "{:?}", v.warnings);
}

/// Rescale Slope/Intercept turn stored values into HU.
#[test]
fn rescale_is_applied() {
    let slice = Dicom::slice(0.0, "1.2.3")
        .set(tags::RESCALE_SLOPE, VR::DS, "2")
        .set(tags::RESCALE_INTERCEPT, VR::DS, "-1024");
    let v = read(&folder("rescale", &[("s.dcm", slice)]).join("s.dcm")).unwrap();
    assert_eq!(v.at(1, 2, 0), (2 * 21 - 1024) as f32);
}

/// A README beside the slices is skipped and named in a warning; the CLI
/// prints it on stderr and still succeeds.
#[test]
fn other_files_are_skipped_with_a_warning() {
    let dir = folder(
        "readme",
        &[
            ("1.dcm", Dicom::slice(0.0, "1.2.3")),
            ("2.dcm", Dicom::slice(1.0, "1.2.3")),
        ],
    );
    std::fs::write(dir.join("README.txt"), "notes").unwrap();
    let v = read(&dir).unwrap();
    assert_eq!(v.dims[2], 2);
    assert_eq!(v.warnings.len(), 1, "{:?}", v.warnings);
    assert!(v.warnings[0].contains("README.txt"), "{:?}", v.warnings);
    let run = common::voxray(&["info", dir.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("warning: skipped") && err.contains("README.txt"),
        "{err}"
    );
}

/// Two series in one folder: refused with a list, read by number or UID.
#[test]
fn series_are_chosen_by_number_or_uid() {
    let dir = folder(
        "two",
        &[
            ("a1.dcm", Dicom::slice(0.0, "1.2.3.4")),
            ("a2.dcm", Dicom::slice(1.0, "1.2.3.4")),
            ("b1.dcm", Dicom::slice(0.0, "1.2.9")),
        ],
    );
    let err = refused(&dir, &ReadOptions::default());
    assert!(err.contains("holds 2 series"), "{err}");
    assert!(
        err.contains("1: 1.2.3.4 'series 1.2.3.4' (2 files)"),
        "{err}"
    );
    assert!(err.contains("2: 1.2.9"), "{err}");
    let with = |s: &str| ReadOptions {
        series: Some(s.to_string()),
        ..ReadOptions::default()
    };
    assert_eq!(Volume::read(&dir, &with("1")).unwrap().dims[2], 2);
    assert_eq!(Volume::read(&dir, &with("1.2.9")).unwrap().dims[2], 1);
    assert!(refused(&dir, &with("3")).contains("series 1 to 2"));
    assert!(refused(&dir, &with("1.2.7")).contains("no such Series Instance UID"));
}

/// Each contradiction is refused naming the field and the value.
#[test]
fn contradictory_headers_are_refused() {
    let cases = [
        (tags::NUMBER_OF_FRAMES, VR::IS, "0", "Number of Frames '0'"),
        (
            tags::NUMBER_OF_FRAMES,
            VR::IS,
            "-1",
            "Number of Frames '-1'",
        ),
        (
            tags::NUMBER_OF_FRAMES,
            VR::IS,
            "ten",
            "Number of Frames 'ten'",
        ),
        (tags::PIXEL_SPACING, VR::DS, "0\\0", "Pixel Spacing '0\\0'"),
        (
            tags::PIXEL_SPACING,
            VR::DS,
            "nan\\nan",
            "Pixel Spacing 'nan\\nan'",
        ),
        (
            tags::PIXEL_SPACING,
            VR::DS,
            "-1\\-1",
            "Pixel Spacing '-1\\-1'",
        ),
        (
            tags::IMAGE_ORIENTATION_PATIENT,
            VR::DS,
            "1\\0\\0\\1\\0\\0",
            "Image Orientation Patient",
        ),
        (
            tags::IMAGE_POSITION_PATIENT,
            VR::DS,
            "0\\inf\\0",
            "Image Position Patient",
        ),
        (tags::RESCALE_SLOPE, VR::DS, "0", "Rescale Slope '0'"),
    ];
    for (i, (tag, vr, value, named)) in cases.into_iter().enumerate() {
        let dir = folder(
            &format!("bad{i}"),
            &[("s.dcm", Dicom::slice(0.0, "1.2.3").set(tag, vr, value))],
        );
        let err = refused(&dir.join("s.dcm"), &ReadOptions::default());
        assert!(err.contains(named), "{value}: {err}");
    }
}

/// Slices 6 and 4 mm apart, 5 on average: one gap 20% off the mean is
/// within the tolerance (more is a slice missing), and the spacing is the mean.
#[test]
fn slice_gaps_may_be_a_fifth_off_the_mean() {
    let dir = folder(
        "gaps",
        &[
            ("a.dcm", Dicom::slice(0.0, "1.2.3")),
            ("b.dcm", Dicom::slice(6.0, "1.2.3")),
            ("c.dcm", Dicom::slice(10.0, "1.2.3")),
        ],
    );
    let v = read(&dir).unwrap();
    assert_eq!((v.dims[2], v.spacing[2]), (3, 5.0));
}

/// 8-bit unsigned pixels (Bits Allocated 8, Pixel Representation 0) read
/// as stored, 200 as 200.
#[test]
fn eight_bit_unsigned_pixels_read_past_127() {
    let mut slice = Dicom::slice(0.0, "1.2.3").set(tags::BITS_ALLOCATED, VR::US, "8");
    slice.pixels = (0..ROWS * COLUMNS).map(|p| (200 + p % 50) as u8).collect();
    let dir = folder("u8", &[("s.dcm", slice)]);
    let v = read(&dir.join("s.dcm")).unwrap();
    assert_eq!((v.at(0, 0, 0), v.at(1, 0, 0)), (200.0, 201.0));
}

/// A slice turned another way, or without a position, is not stacked in.
#[test]
fn a_slice_that_does_not_belong_is_refused() {
    let turned = Dicom::slice(2.0, "1.2.3").set(
        tags::IMAGE_ORIENTATION_PATIENT,
        VR::DS,
        "0\\1\\0\\0\\0\\-1",
    );
    let dir = folder(
        "turned",
        &[("1.dcm", Dicom::slice(0.0, "1.2.3")), ("2.dcm", turned)],
    );
    let err = refused(&dir, &ReadOptions::default());
    assert!(
        err.contains("2.dcm") && err.contains("Image Orientation Patient differs"),
        "{err}"
    );
    let lost = Dicom::slice(2.0, "1.2.3").remove(tags::IMAGE_POSITION_PATIENT);
    let dir = folder(
        "lost",
        &[("1.dcm", Dicom::slice(0.0, "1.2.3")), ("2.dcm", lost)],
    );
    let err = refused(&dir, &ReadOptions::default());
    assert!(
        err.contains("2.dcm") && err.contains("lacks Image Position Patient"),
        "{err}"
    );
    // Pixel Spacing must agree in both components, columns as well as rows.
    let wider = Dicom::slice(2.0, "1.2.3").set(tags::PIXEL_SPACING, VR::DS, "0.7\\0.6");
    let dir = folder(
        "wider",
        &[("1.dcm", Dicom::slice(0.0, "1.2.3")), ("2.dcm", wider)],
    );
    let err = refused(&dir, &ReadOptions::default());
    assert!(
        err.contains("2.dcm") && err.contains("Pixel Spacing differs"),
        "{err}"
    );
    let twin = folder(
        "twin",
        &[
            ("1.dcm", Dicom::slice(1.0, "1.2.3")),
            ("2.dcm", Dicom::slice(1.0, "1.2.3")),
        ],
    );
    assert!(refused(&twin, &ReadOptions::default()).contains("share a slice position"));
}

/// Missing in-plane spacing: 1 mm assumed, and said.
#[test]
fn missing_spacing_is_a_warning_naming_the_value() {
    let slice = Dicom::slice(0.0, "1.2.3").remove(tags::PIXEL_SPACING);
    let v = read(&folder("nospacing", &[("s.dcm", slice)]).join("s.dcm")).unwrap();
    assert_eq!(&v.spacing[..2], &[1.0, 1.0]);
    assert!(
        v.warnings
            .iter()
            .any(|w| w.contains("no Pixel Spacing; assuming 1 × 1 mm")),
        "{:?}",
        v.warnings
    );
}

/// A series of several slices, none with Pixel Spacing, is consistent (all
/// alike): it reads as 1 × 1 mm with the warning, not as a contradiction.
#[test]
fn a_series_without_any_pixel_spacing_is_one_series() {
    let slice = |z: f64| Dicom::slice(z, "1.2.3").remove(tags::PIXEL_SPACING);
    let dir = folder(
        "nospacing-series",
        &[("1.dcm", slice(0.0)), ("2.dcm", slice(2.0))],
    );
    let v = read(&dir).unwrap();
    assert_eq!(v.dims[2], 2);
    assert_eq!(v.spacing, [1.0, 1.0, 2.0]);
}

/// The size limit is checked from the headers, before any pixels are read.
#[test]
fn limits_are_checked_before_the_pixels() {
    let dir = folder(
        "limit",
        &[
            ("1.dcm", Dicom::slice(0.0, "1.2.3")),
            ("2.dcm", Dicom::slice(1.0, "1.2.3")),
        ],
    );
    // Truncated pixels: the limit is said, not the damage (never read).
    patch_pixel_length(&dir.join("2.dcm"), 0xFFFF_FFF0);
    let limit = SizeLimit {
        device_side: 3,
        ..SizeLimit::downsample(1)
    };
    let options = ReadOptions {
        limit: Some(limit),
        ..ReadOptions::default()
    };
    let err = refused(&dir, &options);
    assert!(
        err.contains("maxImageDimension3D 3") && err.contains("--downsample 2"),
        "{err}"
    );
}

/// A frame count past the file's size is refused from the header (no
/// allocation of 2^32 frames).
#[test]
fn a_frame_count_past_the_file_is_refused_from_the_header() {
    let slice = Dicom::slice(0.0, "1.2.3").set(tags::NUMBER_OF_FRAMES, VR::IS, "4294967295");
    let dir = folder("many-frames", &[("s.dcm", slice)]);
    let err = refused(&dir.join("s.dcm"), &ReadOptions::default());
    assert!(
        err.contains("Number of Frames 4294967295") && err.contains("the file holds"),
        "{err}"
    );
}

/// Row and column must be orthogonal to better than 1e-3: a cosine of
/// exactly 0.001 between them is refused, 0.0009 read.
#[test]
fn orientation_orthogonality_has_a_strict_tolerance() {
    for (cosine, read_ok) in [("0.001", false), ("0.0009", true)] {
        let slice = Dicom::slice(0.0, "1.2.3").set(
            tags::IMAGE_ORIENTATION_PATIENT,
            VR::DS,
            &format!("1\\0\\0\\{cosine}\\1\\0"),
        );
        let dir = folder(&format!("cosine-{cosine}"), &[("s.dcm", slice)]);
        let got = read(&dir.join("s.dcm"));
        assert_eq!(
            got.is_ok(),
            read_ok,
            "cosine {cosine}: {:?}",
            got.err().map(|e| e.to_string())
        );
        if let Err(e) = got {
            assert!(e.to_string().contains("Image Orientation Patient"), "{e}");
        }
    }
}

/// The header check counts every byte the frames need: 100 frames of 4×3
/// u16 need 2400 bytes, more than the file (a few hundred) holds.
#[test]
fn a_frame_count_needs_rows_columns_and_bytes() {
    let slice = Dicom::slice(0.0, "1.2.3").set(tags::NUMBER_OF_FRAMES, VR::IS, "100");
    let dir = folder("hundred-frames", &[("s.dcm", slice)]);
    let err = refused(&dir.join("s.dcm"), &ReadOptions::default());
    assert!(
        err.contains("Number of Frames 100 of 4×3 needs 2400 bytes"),
        "{err}"
    );
}

/// A DICOM file that is not an image (no Rows: a DICOMDIR, a report) is
/// skipped like a README; a missing slice is refused, not stretched over.
#[test]
fn non_images_are_skipped_and_holes_refused() {
    let report = Dicom::slice(9.0, "1.2.3").remove(tags::ROWS);
    let dir = folder(
        "report",
        &[
            ("1.dcm", Dicom::slice(0.0, "1.2.3")),
            ("2.dcm", Dicom::slice(1.0, "1.2.3")),
            ("sr.dcm", report),
        ],
    );
    let v = read(&dir).unwrap();
    assert_eq!(v.dims[2], 2);
    assert!(
        v.warnings
            .iter()
            .any(|w| w.contains("sr.dcm") && w.contains("not a DICOM image")),
        "{:?}",
        v.warnings
    );
    let hole = folder(
        "hole",
        &[
            ("1.dcm", Dicom::slice(0.0, "1.2.3")),
            ("2.dcm", Dicom::slice(1.0, "1.2.3")),
            ("4.dcm", Dicom::slice(3.0, "1.2.3")),
        ],
    );
    let err = refused(&hole, &ReadOptions::default());
    assert!(
        err.contains("not evenly spaced") && err.contains("a slice missing?"),
        "{err}"
    );
}

/// Two frames in one file with no per-frame positions: the first at the
/// file's own Image Position Patient, the next one Spacing Between Slices
/// along the normal.
#[test]
fn frames_without_positions_start_at_the_file_position() {
    let mut two = Dicom::slice(0.0, "1.2.3")
        .set(tags::NUMBER_OF_FRAMES, VR::IS, "2")
        .set(tags::IMAGE_POSITION_PATIENT, VR::DS, "5\\6\\7")
        .set(tags::SPACING_BETWEEN_SLICES, VR::DS, "2.5");
    let next: Vec<u8> = two
        .pixels
        .chunks(2)
        .flat_map(|b| (u16::from_le_bytes([b[0], b[1]]) + 1).to_le_bytes())
        .collect();
    two.pixels.extend(next);
    let dir = folder("two-frames", &[("m.dcm", two)]);
    let v = read(&dir.join("m.dcm")).unwrap();
    assert_eq!(v.dims[2], 2);
    assert_eq!(v.spacing[2], 2.5);
    assert_eq!(v.origin, [5.0, 6.0, 7.0]);
    assert_eq!(v.at(1, 0, 1), v.at(1, 0, 0) + 1.0);
}

/// Without Spacing Between Slices the frames of one file sit one Slice
/// Thickness apart (3 mm here), from the file's position.
#[test]
fn frames_without_positions_sit_a_thickness_apart() {
    let mut three = Dicom::slice(0.0, "1.2.3")
        .set(tags::NUMBER_OF_FRAMES, VR::IS, "3")
        .set(tags::IMAGE_POSITION_PATIENT, VR::DS, "5\\6\\7")
        .set(tags::SLICE_THICKNESS, VR::DS, "3");
    let frame = three.pixels.clone();
    three.pixels.extend(frame.iter().chain(&frame));
    let dir = folder("thick-frames", &[("m.dcm", three)]);
    let v = read(&dir.join("m.dcm")).unwrap();
    assert_eq!(v.dims[2], 3);
    assert_eq!(v.spacing[2], 3.0);
    assert_eq!(v.origin, [5.0, 6.0, 7.0]);
}

/// A file with no Image Position Patient at all: its frames start at the
/// frame's origin (0, 0, 0), one Slice Thickness apart along the normal —
/// a single frame too (whose position is then the origin, never the
/// thickness).
#[test]
fn frames_without_any_position_start_at_the_origin() {
    for frames in [1usize, 2] {
        let mut file = Dicom::slice(0.0, "1.2.3")
            .remove(tags::IMAGE_POSITION_PATIENT)
            .set(tags::NUMBER_OF_FRAMES, VR::IS, &frames.to_string())
            .set(tags::SLICE_THICKNESS, VR::DS, "3");
        file.pixels = file.pixels.repeat(frames);
        let dir = folder(&format!("no-position-{frames}"), &[("m.dcm", file)]);
        let v = read(&dir.join("m.dcm")).unwrap();
        assert_eq!(v.dims[2] as usize, frames);
        assert_eq!(v.spacing[2], 3.0);
        assert_eq!(v.origin, [0.0, 0.0, 0.0], "{frames} frames");
    }
}

/// Two slices are a stack: their gap (2 mm) is the spacing, not the Slice
/// Thickness (3 mm) that a single slice falls back on.
#[test]
fn two_slices_are_their_gap_apart() {
    let slice = |z: f64| Dicom::slice(z, "1.2.3").set(tags::SLICE_THICKNESS, VR::DS, "3");
    let dir = folder(
        "two-slices",
        &[("a.dcm", slice(0.0)), ("b.dcm", slice(2.0))],
    );
    let v = read(&dir).unwrap();
    assert_eq!(v.dims[2], 2);
    assert_eq!(v.spacing[2], 2.0);
}

/// An enhanced file's geometry sits in its functional groups: Pixel
/// Spacing and Slice Thickness in the shared groups' Pixel Measures, the
/// orientation in the first frame's Plane Orientation. A coronal slice
/// (rows along x, columns down z) of 4 × 3 pixels turns into 4 × 1 × 3
/// voxels 0.4 mm apart in x, 0.3 in z and 2.5 (the thickness) in y.
#[test]
fn an_enhanced_file_reads_its_functional_groups() {
    let slice = Dicom::slice(0.0, "1.2.3")
        .remove(tags::PIXEL_SPACING)
        .remove(tags::IMAGE_ORIENTATION_PATIENT)
        .group(
            (
                tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE,
                tags::PIXEL_MEASURES_SEQUENCE,
            ),
            &[
                (tags::PIXEL_SPACING, VR::DS, "0.3\\0.4"),
                (tags::SLICE_THICKNESS, VR::DS, "2.5"),
            ],
        )
        .group(
            (
                tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE,
                tags::PLANE_ORIENTATION_SEQUENCE,
            ),
            &[(tags::IMAGE_ORIENTATION_PATIENT, VR::DS, "1\\0\\0\\0\\0\\-1")],
        );
    let v = read(&folder("enhanced", &[("s.dcm", slice)]).join("s.dcm")).unwrap();
    assert!(v.warnings.is_empty(), "{:?}", v.warnings);
    assert_eq!((v.dims, v.spacing), ([4, 1, 3], [0.4, 2.5, 0.3]));
}
