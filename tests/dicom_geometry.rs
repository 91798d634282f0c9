//! A DICOM series' slice positions, which voxray stacks straight along the
//! slice normal at their mean gap: a stack that drifts from even spacing,
//! or steps across the normal (a gantry tilt), is refused, not stacked
//! where its slices are not.

mod common;

use common::dicom::{Dicom, FrameGroups, Given};
use dicom_core::VR;
use dicom_dictionary_std::tags;
use voxray::volume::ReadOptions;

/// Slices at `positions` (Image Position Patient, x\y\z mm; axial), in
/// a folder named `test`.
fn series(test: &str, positions: &[(f64, f64, f64)]) -> std::path::PathBuf {
    let names: Vec<String> = (0..positions.len())
        .map(|k| format!("{k:03}.dcm"))
        .collect();
    let slices: Vec<(&str, Dicom)> = names
        .iter()
        .zip(positions)
        .map(|(name, &(x, y, z))| {
            let at = format!("{x}\\{y}\\{z}");
            let slice = Dicom::slice(z, "1.2.3").set(tags::IMAGE_POSITION_PATIENT, VR::DS, &at);
            (name.as_str(), slice)
        })
        .collect();
    common::dicom::folder("dicom-geometry", test, &slices)
}

/// `slice` as one file of `frames` frames (its pixels repeated, Number of
/// Frames set) in a folder named `test`: the file's path.
fn multi_frame(test: &str, slice: Dicom, frames: usize) -> std::path::PathBuf {
    let mut file = slice.set(tags::NUMBER_OF_FRAMES, VR::IS, &frames.to_string());
    file.pixels = file.pixels.repeat(frames);
    common::dicom::folder("dicom-geometry", test, &[("m.dcm", file)]).join("m.dcm")
}

/// 20 gaps of 1.0 mm then 20 of 1.19: each gap within a fifth of the mean
/// (1.095), but the slices drift from where even spacing puts them (the
/// middle one by 1.9 mm, 1.7 gaps): refused naming the first more than a
/// fifth of a gap off, slice 3 (3 × 0.095 mm). Even spacing with jitter of
/// 0.1 mm reads.
#[test]
fn slices_that_drift_from_even_spacing_are_refused() {
    let mut z = 0.0;
    let mut drifting = vec![(0.0, 0.0, 0.0)];
    for k in 0..40 {
        z += if k < 20 { 1.0 } else { 1.19 };
        drifting.push((0.0, 0.0, z));
    }
    let err = common::dicom::refused(&series("drift", &drifting), &ReadOptions::default());
    assert!(err.contains("slices drift from even spacing: "), "{err}");
    let said = "003.dcm lies -0.2850 mm from where 41 slices 1.0950 mm apart put it";
    assert!(err.contains(said), "{err}");
    let jitter: Vec<_> = (0..41)
        .map(|k| (0.0, 0.0, k as f64 + if k % 2 == 1 { 0.1 } else { 0.0 }))
        .collect();
    let v = voxray::volume::Volume::read(&series("jitter", &jitter), &ReadOptions::default());
    assert_eq!(v.unwrap().dims[2], 41);
}

/// Axial slices 1 mm apart whose positions step 0.27 mm in y per slice (a
/// 15° gantry tilt) lie across the normal: refused. Steps of 0.1 mm over
/// the first slice's pixels of 0.5 mm (a quarter: 0.125) read.
#[test]
fn a_tilted_stack_is_refused() {
    let tilt = 15f64.to_radians().tan();
    let tilted: Vec<_> = (0..5).map(|k| (0.0, k as f64 * tilt, k as f64)).collect();
    let err = common::dicom::refused(&series("tilt", &tilted), &ReadOptions::default());
    assert!(
        err.contains("001.dcm lies 0.2679 mm across the slice normal from"),
        "{err}"
    );
    assert!(err.contains("(a gantry tilt?)"), "{err}");
    let shifted: Vec<_> = [0.0, 0.1, 0.05, 0.1]
        .iter()
        .enumerate()
        .map(|(k, &y)| (0.0, y, k as f64))
        .collect();
    let v = voxray::volume::Volume::read(&series("shifted", &shifted), &ReadOptions::default());
    assert_eq!(v.unwrap().dims[2], 4);
}

/// A multi-frame file whose frames have no positions of their own: its
/// frames are stacked from its position a gap apart (Spacing Between
/// Slices where it is positive, else Slice Thickness), and the volume says
/// so; an enhanced file giving every frame one shared position is not a
/// volume, and is refused.
#[test]
fn frames_placed_by_the_header_are_said_or_refused() {
    let three = Dicom::slice(0.0, "1.2.3")
        .set(tags::SPACING_BETWEEN_SLICES, VR::DS, "-2")
        .set(tags::SLICE_THICKNESS, VR::DS, "3");
    let path = multi_frame("stacked", three, 3);
    let v = voxray::volume::Volume::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!((v.dims[2], v.spacing[2]), (3, 3.0));
    let said = "gives its 3 frames no positions of their own: stacked 3 mm apart";
    assert!(
        v.warnings.iter().any(|w| w.contains(said)),
        "{:?}",
        v.warnings
    );
    let shared = Dicom::slice(0.0, "1.2.3")
        .remove(tags::IMAGE_POSITION_PATIENT)
        .group(
            (
                tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE,
                tags::PLANE_POSITION_SEQUENCE,
            ),
            &[(tags::IMAGE_POSITION_PATIENT, VR::DS, "1\\2\\3")],
        );
    let path = multi_frame("shared", shared, 2);
    let err = common::dicom::refused(&path, &ReadOptions::default());
    assert!(
        err.contains("DICOM gives all 2 frames one Image Position Patient"),
        "{err}"
    );
}

/// An enhanced file of two frames whose per-frame groups give different
/// orientations (a multi-stack MR) or pixel spacings is refused: voxray
/// reads one per file and would project the second onto the first.
#[test]
fn frames_of_other_orientations_or_spacings_are_refused() {
    let axial: Given = &[(tags::IMAGE_ORIENTATION_PATIENT, VR::DS, "1\\0\\0\\0\\1\\0")];
    let coronal: Given = &[(tags::IMAGE_ORIENTATION_PATIENT, VR::DS, "1\\0\\0\\0\\0\\-1")];
    let fine: Given = &[(tags::PIXEL_SPACING, VR::DS, "0.5\\0.5")];
    let coarse: Given = &[(tags::PIXEL_SPACING, VR::DS, "0.7\\0.7")];
    let (orient, measures) = (
        tags::PLANE_ORIENTATION_SEQUENCE,
        tags::PIXEL_MEASURES_SEQUENCE,
    );
    let cases: [(&str, [FrameGroups; 2], &str); 2] = [
        (
            "orient",
            [&[(orient, axial)], &[(orient, coronal)]],
            "frame 2's Image Orientation Patient differs",
        ),
        (
            "spacing",
            [&[(measures, fine)], &[(measures, coarse)]],
            "frame 2's Pixel Spacing differs",
        ),
    ];
    for (name, frames, said) in cases {
        let two = Dicom::slice(0.0, "1.2.3").per_frame(&frames);
        let path = multi_frame(name, two, 2);
        let err = common::dicom::refused(&path, &ReadOptions::default());
        assert!(err.contains(said), "{name}: {err}");
    }
}

/// An RT Dose: its frames lie at the Grid Frame Offset Vector's offsets
/// from the first (relative: its first 0; absolute: its first the
/// position's z), and its values are stored units × Dose Grid Scaling (Gy).
#[test]
fn an_rt_dose_is_placed_by_its_offsets_and_scaled_to_gray() {
    for (name, offsets) in [("relative", "0\\2.5\\5"), ("absolute", "7\\9.5\\12")] {
        let dose = Dicom::slice(0.0, "1.2.3")
            .set(tags::IMAGE_POSITION_PATIENT, VR::DS, "5\\6\\7")
            .set(tags::GRID_FRAME_OFFSET_VECTOR, VR::DS, offsets)
            .set(tags::DOSE_GRID_SCALING, VR::DS, "0.001")
            .set(tags::SLICE_THICKNESS, VR::DS, "1");
        let frame = dose.pixels.clone();
        let path = multi_frame(name, dose, 3);
        let v = voxray::volume::Volume::read(&path, &ReadOptions::default()).unwrap();
        assert_eq!(
            (v.dims[2], v.spacing[2], v.origin),
            (3, 2.5, [5.0, 6.0, 7.0]),
            "{name}"
        );
        let stored = f64::from(u16::from_le_bytes([frame[2], frame[3]]));
        assert!(
            (f64::from(v.at(1, 0, 2)) - stored * 0.001).abs() < 1e-6,
            "{name}"
        );
        assert!(v.warnings.is_empty(), "{name}: {:?}", v.warnings);
    }
    let bad = Dicom::slice(0.0, "1.2.3").set(tags::GRID_FRAME_OFFSET_VECTOR, VR::DS, "0\\2.5\\5");
    let err = common::dicom::refused(&multi_frame("offsets", bad, 2), &ReadOptions::default());
    assert!(
        err.contains("DICOM Grid Frame Offset Vector '0\\2.5\\5' must be 2 finite numbers"),
        "{err}"
    );
}
