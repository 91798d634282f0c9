//! Transfer functions (file format, presets, baking) and camera geometry.

use glam::DVec3;
use voxray::render::camera::{clip_to_box, sample_count};
use voxray::render::transfer::{lookup, preset_names, LUT_SIZE};
use voxray::render::{Camera, TransferFunction, ViewAxis};

#[test]
fn json_round_trips_and_evaluates_piecewise_linearly() {
    let text = r#"{"points": [{"value": -1024, "rgba": [0, 0, 0, 0]}, {"value": 600, "rgba": [0.9, 0.8, 0.7, 0.6]}]}"#;
    let tf = TransferFunction::from_json(text).unwrap();
    assert_eq!(TransferFunction::from_json(&tf.to_json()).unwrap(), tf);
    let mid = tf.eval(-212.0);
    for (m, e) in mid.iter().zip([0.45, 0.4, 0.35, 0.3]) {
        assert!((m - e).abs() < 1e-12);
    }
    assert_eq!(tf.eval(-5000.0), [0.0; 4], "constant below the first point");
    assert_eq!(
        tf.eval(5000.0),
        [0.9, 0.8, 0.7, 0.6],
        "constant above the last"
    );
}

#[test]
fn bad_transfer_functions_are_rejected() {
    for (text, why) in [
        (r#"{"points": []}"#, "no control points"),
        (
            r#"{"points": [{"value": 2, "rgba": [0,0,0,0]}, {"value": 1, "rgba": [0,0,0,0]}]}"#,
            "ascend",
        ),
        (
            r#"{"points": [{"value": 1, "rgba": [0,0,0,1.5]}]}"#,
            "over 1",
        ),
        (
            r#"{"points": [{"value": 1, "rgba": [0,0,0]}]}"#,
            "transfer function",
        ),
    ] {
        let err = TransferFunction::from_json(text).unwrap_err().to_string();
        assert!(err.contains(why), "{text}: {err}");
    }
}

#[test]
fn every_preset_is_valid() {
    let names = preset_names();
    assert!(names.len() >= 20, "{} presets", names.len());
    for (name, _) in &names {
        let tf = TransferFunction::preset(name, (-1000.0, 1000.0)).unwrap();
        tf.validate().unwrap();
    }
}

/// Every Slicer preset keeps each of its opacity and colour knots exactly,
/// under its lower-case name and Slicer's own spelling.
#[test]
fn slicer_presets_keep_every_knot() {
    for preset in voxray::render::presets::SLICER {
        let tf = TransferFunction::preset(&preset.name.to_lowercase(), (0.0, 1.0)).unwrap();
        assert_eq!(
            Some(&tf),
            TransferFunction::preset(preset.name, (0.0, 1.0)).as_ref()
        );
        for knot in preset.opacity.chunks(2) {
            assert_eq!(
                tf.eval(knot[0])[3],
                knot[1],
                "{} opacity at {}",
                preset.name,
                knot[0]
            );
        }
        for knot in preset.colour.chunks(4) {
            assert_eq!(
                &tf.eval(knot[0])[..3],
                &knot[1..4],
                "{} colour at {}",
                preset.name,
                knot[0]
            );
        }
    }
    let aaa = TransferFunction::preset("ct-aaa", (0.0, 1.0)).unwrap();
    assert_eq!(
        aaa.eval(166.222)[3],
        0.686275,
        "CT-AAA's opacity knot as Slicer lists it"
    );
}

/// Slicer's CT-Bone control points survive the merge of its colour and
/// opacity lists exactly.
#[test]
fn ct_bone_reproduces_slicer_points() {
    let tf = TransferFunction::preset("ct-bone", (0.0, 1.0)).unwrap();
    let at = |v: f64| tf.eval(v);
    assert_eq!(at(641.385), [0.905882, 0.815686, 0.552941, 0.715686]);
    assert_eq!(at(-16.4458), [0.729412, 0.254902, 0.301961, 0.0]);
    assert_eq!(at(3071.0), [1.0, 1.0, 1.0, 0.705882]);
}

/// The baked table has its ends on the domain ends, so a linear ramp is
/// reproduced exactly at any size; opacity correction is 1 − (1 − α)^δ.
#[test]
fn baked_table_is_exact_for_ramps_and_corrects_opacity() {
    let tf = TransferFunction::gray(10.0, 20.0);
    for entries in [2, 17, LUT_SIZE as u32] {
        let table = tf.bake(None, entries);
        assert_eq!(table.len(), entries as usize);
        for u in [0.0, 0.123, 0.5, 0.987, 1.0] {
            let got = lookup(&table, u);
            assert!((got[0] - u).abs() < 1e-12, "{entries}, {u}: {got:?}");
        }
    }
    let corrected = tf.bake(Some(0.25), LUT_SIZE as u32);
    let a = lookup(&corrected, 1.0)[3];
    assert_eq!(a, 1.0, "fully opaque stays opaque");
    let half =
        TransferFunction::from_json(r#"{"points": [{"value": 0, "rgba": [1,1,1,0.5]}]}"#).unwrap();
    let a = half.bake(Some(2.0), LUT_SIZE as u32)[0][3];
    assert!((a - 0.75).abs() < 1e-12, "two voxels of 0.5 opacity: {a}");
}

#[test]
fn axis_view_frames_the_face_through_voxel_centres() {
    let camera = Camera {
        view: Some(ViewAxis::Z),
        ..Camera::default()
    };
    let extent = [8.0, 6.0, 4.0];
    let frame = camera.frame(extent, 8, 6);
    for (px, py) in [(0, 0), (7, 5), (3, 2)] {
        let (o, d) = frame.ray(px, py, 8, 6);
        assert_eq!(d, DVec3::NEG_Z);
        assert!((o.x - (px as f64 + 0.5)).abs() < 1e-12, "right = +x");
        assert!(
            (o.y - (6.0 - (py as f64 + 0.5))).abs() < 1e-12,
            "up = +y, row 0 at the top"
        );
        assert!(o.z > 4.0, "starts outside, on the +z side");
    }
    // -x looks along +x with image right = -y.
    let frame = Camera {
        view: Some(ViewAxis::NegX),
        ..Camera::default()
    }
    .frame(extent, 6, 4);
    let (o0, d) = frame.ray(0, 0, 6, 4);
    let (o1, _) = frame.ray(5, 0, 6, 4);
    assert_eq!(d, DVec3::X);
    assert!(o0.y > o1.y);
}

#[test]
fn clipping_handles_axis_parallel_grazing_and_inside_rays() {
    let size = DVec3::new(4.0, 4.0, 4.0);
    // Axis-parallel through the middle.
    let (t0, t1) = clip_to_box(DVec3::new(2.0, 2.0, 10.0), DVec3::NEG_Z, size).unwrap();
    assert_eq!((t0, t1), (6.0, 10.0));
    // Grazing: exactly on the x = 0 face, parallel to it: finite, never NaN.
    if let Some((t0, t1)) = clip_to_box(DVec3::new(0.0, 2.0, 10.0), DVec3::NEG_Z, size) {
        assert!(t0.is_finite() && t1.is_finite());
    }
    // Inside: starts at the eye.
    let (t0, t1) = clip_to_box(DVec3::splat(1.0), DVec3::X, size).unwrap();
    assert_eq!((t0, t1), (0.0, 3.0));
    // Missing the box.
    assert!(clip_to_box(DVec3::new(10.0, 10.0, 10.0), DVec3::X, size).is_none());
}

#[test]
fn samples_lie_strictly_inside_the_segment() {
    assert_eq!(sample_count(64.0, 1.0, 0.5), 64);
    assert_eq!(sample_count(64.0, 0.5, 0.5), 128);
    assert_eq!(
        sample_count(1.0, 4.0, 0.5),
        0,
        "a segment shorter than half a step holds none"
    );
    assert_eq!(
        sample_count(2.5, 1.0, 0.5),
        2,
        "t = 0.5, 1.5; 2.5 is the exit itself"
    );
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-tf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A Slicer presets file (the format of Slicer's presets.xml, written here)
/// reproduces its control points exactly, picked by name.
#[test]
fn slicer_presets_import_keeps_every_point() {
    let xml = r#"<?xml version="1.0" encoding="utf-8"?>
<MRML>
  <VolumeProperty name="Mine" scalarOpacity="6 -1000 0 100 0.25 900 0.75" colorTransfer="8 -1000 0 0 0 900 1 0.5 0.25"/>
  <VolumeProperty name="Other" scalarOpacity="2 0 1" colorTransfer="4 0 1 1 1"/>
</MRML>"#;
    let path = scratch("presets.xml");
    std::fs::write(&path, xml).unwrap();
    let tf =
        TransferFunction::load(std::path::Path::new(&format!("{}#Mine", path.display()))).unwrap();
    let values: Vec<f64> = tf.points.iter().map(|p| p.value).collect();
    assert_eq!(values, [-1000.0, 100.0, 900.0]);
    assert_eq!(tf.eval(-1000.0), [0.0, 0.0, 0.0, 0.0]);
    assert_eq!(tf.eval(900.0), [1.0, 0.5, 0.25, 0.75]);
    // The colour at the opacity-only knot is interpolated, its opacity kept.
    assert_eq!(tf.eval(100.0)[3], 0.25);
    let err = TransferFunction::load(&path).unwrap_err().to_string();
    assert!(err.contains("pick one with FILE#NAME"), "{err}");
    let err = TransferFunction::load(std::path::Path::new(&format!("{}#Nope", path.display())))
        .unwrap_err()
        .to_string();
    assert!(err.contains("Mine, Other"), "{err}");
}

/// A ParaView colour map: RGBPoints for colour, opacity Points (x, a,
/// midpoint, sharpness) for alpha.
#[test]
fn paraview_colour_map_import() {
    let json = r#"[{"ColorSpace": "RGB", "Name": "Warm",
        "RGBPoints": [0, 0, 0, 1, 10, 1, 0, 0],
        "Points": [0, 0, 0.5, 0, 5, 0.5, 0.5, 0, 10, 1, 0.5, 0]}]"#;
    let path = scratch("warm.json");
    std::fs::write(&path, json).unwrap();
    let tf = TransferFunction::load(&path).unwrap();
    assert_eq!(tf.eval(0.0), [0.0, 0.0, 1.0, 0.0]);
    assert_eq!(tf.eval(5.0), [0.5, 0.0, 0.5, 0.5]);
    assert_eq!(tf.eval(10.0), [1.0, 0.0, 0.0, 1.0]);
    let named =
        TransferFunction::load(std::path::Path::new(&format!("{}#Warm", path.display()))).unwrap();
    assert_eq!(named, tf);
}
