//! The DICOM reader on damaged and unusual files (tests/common/dicom.rs
//! writes them): each file is walked element by element before dicom-rs
//! parses it, so damage is refused at once naming the element, the pixels
//! are the top-level Pixel Data's, and syntaxes voxray cannot read are
//! named.

mod common;

use std::path::{Path, PathBuf};

use common::dicom::{insert_before_pixels, patch_pixel_length, Dicom, COLUMNS, ROWS};
use dicom_core::{Tag, VR};
use dicom_dictionary_std::tags;
use voxray::volume::{ReadOptions, Volume};

fn refused(path: &Path) -> String {
    common::dicom::refused(path, &ReadOptions::default())
}

fn folder(test: &str, slices: &[(&str, Dicom)]) -> PathBuf {
    common::dicom::folder("dicom-structure", test, slices)
}

fn read(path: &Path) -> voxray::Result<Volume> {
    Volume::read(path, &ReadOptions::default())
}

/// Ten frames declared, one frame of pixels present: refused, not one of ten.
#[test]
fn frames_the_pixels_do_not_hold_are_refused() {
    let slice = Dicom::slice(0.0, "1.2.3").set(tags::NUMBER_OF_FRAMES, VR::IS, "10");
    let dir = folder("frames", &[("s.dcm", slice)]);
    let err = refused(&dir.join("s.dcm"));
    // The length fits the file: what is short is the frames' need.
    let need = 10 * ROWS * COLUMNS * 2;
    let said = format!(
        "holds {} bytes, the header's frames need {need}",
        ROWS * COLUMNS * 2
    );
    assert!(err.contains(&said), "{err}");
}

/// A Pixel Data length of 0xFFFFFFF0 in a small file is refused from the
/// file's size, with no allocation of the length.
#[test]
fn a_pixel_length_past_the_file_is_refused() {
    let dir = folder("length", &[("s.dcm", Dicom::slice(0.0, "1.2.3"))]);
    let file = dir.join("s.dcm");
    patch_pixel_length(&file, 0xFFFF_FFF0);
    let err = refused(&file);
    assert!(err.contains("declares 4294967280 bytes"), "{err}");
}

/// Pixels that begin like a Pixel Data header declaring exactly the
/// frame's 101 bytes, in a file with a trailing element (so that the look-
/// alike fits the file): the real element, 101 bytes padded to 102, is the
/// one read — its first pixels are the look-alike's bytes, E0 7F 10 00 ….
#[test]
fn pixels_that_look_like_a_header_are_pixels() {
    let mut slice = Dicom::slice(0.0, "1.2.3")
        .set(tags::BITS_ALLOCATED, VR::US, "8")
        .set(tags::ROWS, VR::US, "1")
        .set(tags::COLUMNS, VR::US, "101")
        .set(Tag(0xFFFC, 0xFFFC), VR::OB, &"x".repeat(32));
    let mut pixels = vec![0xE0, 0x7F, 0x10, 0x00, b'O', b'B', 0, 0];
    pixels.extend(101u32.to_le_bytes());
    pixels.resize(102, 5);
    slice.pixels = pixels.clone();
    let v = read(&folder("look-alike", &[("s.dcm", slice)]).join("s.dcm")).unwrap();
    let expected: Vec<f32> = pixels[..101].iter().map(|&b| f32::from(b)).collect();
    assert_eq!((v.dims, &v.data), ([101, 1, 1], &expected));
}

/// Writes a slice at z whose Series Description's VR `LO` became A4 4F.
fn damaged_slice(path: &std::path::Path, z: f64) {
    Dicom::slice(z, "1.2.3").write(path);
    let mut bytes = std::fs::read(path).unwrap();
    let tag = tags::SERIES_DESCRIPTION;
    let header = [tag.0.to_le_bytes(), tag.1.to_le_bytes()].concat();
    let at = bytes
        .windows(6)
        .position(|w| w[..4] == header[..] && &w[4..] == b"LO")
        .expect("a Series Description");
    bytes[at + 4] = 0xA4;
    std::fs::write(path, bytes).unwrap();
}

/// A DICOM whose Series Description's VR `LO` became the byte A4 and `O`:
/// dicom-rs read a 4-byte length there and spent 30 s and 2.4 GB on a
/// 84 KB file; the walk refuses it at once, naming the element. In a
/// folder the damaged slice is left out with a warning that says why.
#[test]
fn a_dicom_element_of_no_vr_is_refused_at_once() {
    let path = common::scratch_in("dicom-structure", "vr.dcm");
    damaged_slice(&path, 0.0);
    let err = refused(&path);
    let said = "element (0008,103E) has VR bytes A4 4F, not a DICOM VR";
    assert!(err.contains(said), "{err}");
    let dir = common::scratch_in("dicom-structure", "damaged-series");
    std::fs::create_dir_all(&dir).unwrap();
    Dicom::slice(0.0, "1.2.3").write(&dir.join("1.dcm"));
    Dicom::slice(1.0, "1.2.3").write(&dir.join("2.dcm"));
    damaged_slice(&dir.join("3.dcm"), 2.0);
    let v = Volume::read(&dir, &ReadOptions::default()).unwrap();
    assert_eq!(v.dims[2], 2);
    assert!(
        v.warnings.len() == 1 && v.warnings[0].contains("3.dcm") && v.warnings[0].contains(said),
        "{:?}",
        v.warnings
    );
}

/// A compressed syntax (explicit VR little endian, so walked and parsed)
/// and a big-endian one (not walked: refused after the meta group) are
/// named; in a folder the big-endian file is left out saying why.
#[test]
fn syntaxes_voxray_cannot_read_are_named() {
    for (syntax, name) in [
        ("1.2.840.10008.1.2.4.50", "jpeg"),
        ("1.2.840.10008.1.2.2", "be"),
    ] {
        let slice = Dicom::slice(0.0, "1.2.3").syntax(syntax);
        let dir = folder(name, &[("s.dcm", slice)]);
        let err = refused(&dir.join("s.dcm"));
        let said = format!(
            "DICOM transfer syntax {syntax} (compressed, deflated or big-endian) is not supported"
        );
        assert!(err.contains(&said), "{err}");
    }
    let dir = folder(
        "be-in-series",
        &[
            ("1.dcm", Dicom::slice(0.0, "1.2.3")),
            ("2.dcm", Dicom::slice(1.0, "1.2.3")),
            (
                "3.dcm",
                Dicom::slice(2.0, "1.2.3").syntax("1.2.840.10008.1.2.2"),
            ),
        ],
    );
    let v = read(&dir).unwrap();
    assert_eq!(v.dims[2], 2);
    let warned = v
        .warnings
        .iter()
        .any(|w| w.contains("3.dcm") && w.contains("big-endian"));
    assert!(warned, "{:?}", v.warnings);
}

/// An image without Pixel Data, and one whose Pixel Data is of undefined
/// length (encapsulated fragments, in a native syntax), are refused.
#[test]
fn missing_or_encapsulated_pixels_are_refused() {
    let dir = folder(
        "no-pixels",
        &[("s.dcm", Dicom::slice(0.0, "1.2.3").without_pixel_data())],
    );
    let err = refused(&dir.join("s.dcm"));
    assert!(err.contains("DICOM Pixel Data not found"), "{err}");
    let dir = folder("fragments", &[("s.dcm", Dicom::slice(0.0, "1.2.3"))]);
    patch_pixel_length(&dir.join("s.dcm"), u32::MAX);
    let err = refused(&dir.join("s.dcm"));
    assert!(
        err.contains("DICOM Pixel Data is encapsulated (compressed)"),
        "{err}"
    );
}

/// Lengths the walk and dicom-rs would place differently are refused at
/// once, before dicom-rs reads them (each made it reserve and zero 2–4 GiB
/// before): a group-2 element after the meta group, which dicom-rs reads
/// in the data set's implicit VR ("SH" and FF FF, a length of 0xFFFF4853);
/// an OB of undefined length, a sequence to dicom-rs, hiding a 2 GiB OB in
/// an item; an item delimiter among the top-level elements.
#[test]
fn lengths_the_parser_places_otherwise_are_refused_at_once() {
    let hidden_ob = [9, 0, 2, 0x10, b'O', b'B', 0, 0, 0xF0, 0xFF, 0xFF, 0x7F];
    let late_meta = [
        [2, 0, 0x99, 0, b'S', b'H', 0xFF, 0xFF].to_vec(),
        vec![0; 65535],
    ];
    let undefined_ob = [
        [9, 0, 0, 0x10, b'O', b'B', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF].to_vec(),
        [0xFE, 0xFF, 0, 0xE0, 12, 0, 0, 0].to_vec(),
        hidden_ob.to_vec(),
        [0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0].to_vec(),
    ];
    let stray_delimiter = [
        [0xFE, 0xFF, 0x0D, 0xE0, 12, 0, 0, 0].to_vec(),
        hidden_ob.to_vec(),
    ];
    let cases = [
        (
            "late-meta",
            "1.2.840.10008.1.2",
            late_meta.concat(),
            "element (0002,0099) declares 4294920275 bytes",
        ),
        (
            "undefined-ob",
            "1.2.840.10008.1.2.1",
            undefined_ob.concat(),
            "element (0009,1002) declares 2147483632 bytes",
        ),
        (
            "delimiter",
            "1.2.840.10008.1.2.1",
            stray_delimiter.concat(),
            "data set holds (FFFE,E00D) outside a sequence",
        ),
    ];
    for (name, syntax, extra, said) in cases {
        let slice = Dicom::slice(0.0, "1.2.3").syntax(syntax);
        let path = folder(name, &[("s.dcm", slice)]).join("s.dcm");
        insert_before_pixels(&path, &extra);
        let err = refused(&path);
        assert!(err.contains(said), "{name}: {err}");
    }
}

/// A header of value separators (dicom-rs keeps each value of a
/// multi-valued string as a String of its own: 24–36 bytes per byte of
/// file) is refused past 2^21 of them, before dicom-rs parses it.
#[test]
fn a_header_of_value_separators_is_refused() {
    let many = "\\".repeat((1 << 21) + 1);
    let slice = Dicom::slice(0.0, "1.2.3").set(Tag(0x0009, 0x1000), VR::UT, &many);
    let path = folder("separators", &[("s.dcm", slice)]).join("s.dcm");
    let err = refused(&path);
    // The slice's own 8: Image Position (2), Orientation (5), Spacing (1).
    let said = "2097161 value separators before its pixels (at most 2097152)";
    assert!(err.contains(said), "{err}");
}
