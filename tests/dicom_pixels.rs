//! DICOM pixel values as the header describes them: a value held in the
//! low Bits Stored of its cell (the bits above masked off, a signed one's
//! sign extended from its top bit), and the headers voxray cannot read so
//! refused naming the field; MONOCHROME1 read as stored, with a warning.

mod common;

use common::dicom::{Dicom, COLUMNS, ROWS};
use dicom_core::VR;
use dicom_dictionary_std::tags;
use voxray::volume::{ReadOptions, Volume};

/// Header fields to set: (tag, value as text).
type Fields<'a> = &'a [(dicom_core::Tag, &'a str)];

/// One 16-bit slice of `cells` (the 12 pixels' words as stored) with
/// `fields` set, read.
fn read(name: &str, cells: &[u16], fields: Fields) -> voxray::Result<Volume> {
    assert_eq!(cells.len(), ROWS * COLUMNS);
    let mut slice = Dicom::slice(0.0, "1.2.3");
    for &(tag, value) in fields {
        let vr = match tag == tags::PHOTOMETRIC_INTERPRETATION {
            true => VR::CS,
            false => VR::US,
        };
        slice = slice.set(tag, vr, value);
    }
    slice.pixels = cells.iter().flat_map(|c| c.to_le_bytes()).collect();
    let dir = common::dicom::folder("dicom-pixels", name, &[("s.dcm", slice)]);
    Volume::read(&dir.join("s.dcm"), &ReadOptions::default())
}

/// The 12 cells: junk above bit 11 in the first four, then 12-bit values
/// at the signed range's edges (0x800 = −2048, 0x7FF = 2047, 0xFFB = −5).
const CELLS: [u16; 12] = [
    0xF123, 0x1000, 0x8FFF, 0x3001, 0x0800, 0x07FF, 0x0FFB, 0x0000, 0x0001, 0x0FFF, 0x0555, 0x0AAA,
];

/// 12 of 16 bits stored: unsigned values are the low 12 bits; signed ones
/// those bits as a 12-bit two's complement (0xFFB is −5, not 4091).
#[test]
fn bits_above_bits_stored_are_masked_and_the_sign_extended() {
    let twelve = [(tags::BITS_STORED, "12"), (tags::HIGH_BIT, "11")];
    let unsigned = read("u12", &CELLS, &twelve).unwrap();
    let expected: Vec<f32> = CELLS.iter().map(|&c| f32::from(c & 0x0FFF)).collect();
    assert_eq!(unsigned.data, expected);
    let signed_fields = [twelve[0], twelve[1], (tags::PIXEL_REPRESENTATION, "1")];
    let signed = read("s12", &CELLS, &signed_fields).unwrap();
    let twos = |c: u16| {
        let v = i32::from(c & 0x0FFF);
        (if v >= 0x800 { v - 0x1000 } else { v }) as f32
    };
    let expected: Vec<f32> = CELLS.iter().map(|&c| twos(c)).collect();
    assert_eq!(signed.data, expected);
    assert_eq!(&signed.data[4..7], &[-2048.0, 2047.0, -5.0]);
    // All 16 bits stored: the cells themselves, as int16.
    let whole = read("s16", &CELLS, &[(tags::PIXEL_REPRESENTATION, "1")]).unwrap();
    let expected: Vec<f32> = CELLS.iter().map(|&c| f32::from(c as i16)).collect();
    assert_eq!(whole.data, expected);
}

/// What voxray cannot read as stated is refused, naming the field and
/// its value: a High Bit that is not Bits Stored − 1, Bits Stored past
/// the cell, a Pixel Representation other than 0 or 1, a palette.
#[test]
fn pixel_descriptions_voxray_cannot_read_are_refused() {
    let cases: [(&str, Fields, &str); 4] = [
        (
            "high-bit",
            &[(tags::BITS_STORED, "12"), (tags::HIGH_BIT, "15")],
            "DICOM High Bit 15 with Bits Stored 12",
        ),
        (
            "stored",
            &[(tags::BITS_STORED, "17")],
            "DICOM Bits Stored 17 exceeds Bits Allocated 16",
        ),
        (
            "representation",
            &[(tags::PIXEL_REPRESENTATION, "2")],
            "DICOM Pixel Representation 2 must be 0 (unsigned) or 1 (signed)",
        ),
        (
            "palette",
            &[(tags::PHOTOMETRIC_INTERPRETATION, "PALETTE COLOR")],
            "DICOM Photometric Interpretation 'PALETTE COLOR'",
        ),
    ];
    for (name, fields, said) in cases {
        let err = read(name, &CELLS, fields)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(err.contains(said), "{name}: {err}");
    }
}

/// MONOCHROME1 (the lowest value shown brightest) keeps its values as
/// stored, and says so.
#[test]
fn monochrome1_is_read_as_stored_with_a_warning() {
    let fields = [(tags::PHOTOMETRIC_INTERPRETATION, "MONOCHROME1")];
    let v = read("mono1", &CELLS, &fields).unwrap();
    let expected: Vec<f32> = CELLS.iter().map(|&c| f32::from(c)).collect();
    assert_eq!(v.data, expected);
    let warned = v.warnings.iter().any(|w| w.contains("MONOCHROME1"));
    assert!(warned, "{:?}", v.warnings);
}

/// An enhanced file keeps Rescale Slope and Intercept in its functional
/// groups (Pixel Value Transformation), shared or per frame: applied as
/// the data set's own would be (enhanced CT's stored 0…4095 → HU).
#[test]
fn rescale_in_functional_groups_is_applied() {
    let cells: Vec<u16> = (0..12).map(|k| 1000 + 100 * k).collect();
    let transform = [
        (tags::RESCALE_SLOPE, VR::DS, "2"),
        (tags::RESCALE_INTERCEPT, VR::DS, "-1024"),
    ];
    for (name, outer) in [
        ("shared", tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE),
        ("per-frame", tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE),
    ] {
        let mut slice = Dicom::slice(0.0, "1.2.3").group(
            (outer, tags::PIXEL_VALUE_TRANSFORMATION_SEQUENCE),
            &transform,
        );
        slice.pixels = cells.iter().flat_map(|c| c.to_le_bytes()).collect();
        let dir = common::dicom::folder("dicom-pixels", name, &[("s.dcm", slice)]);
        let v = Volume::read(&dir.join("s.dcm"), &ReadOptions::default()).unwrap();
        let expected: Vec<f32> = cells.iter().map(|&c| 2.0 * f32::from(c) - 1024.0).collect();
        assert_eq!(v.data, expected, "{name}");
    }
}
