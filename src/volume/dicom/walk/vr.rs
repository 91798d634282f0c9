//! Value representations as the walk needs them, and as dicom-rs reads
//! them: which explicit VRs exist and which take a 4-byte length, the VR an
//! implicit-VR element is read with, and the size of one value.

use dicom_core::dictionary::{DataDictionary, DataDictionaryEntry, VirtualVr};
use dicom_object::StandardDataDictionary;

use super::{Tag, PIXEL_DATA};

/// Explicit VRs whose header has 2 reserved bytes and a 4-byte length
/// (PS3.5 7.1.2); every other VR has a 2-byte length.
pub(super) const LONG_VRS: [&[u8; 2]; 13] = [
    b"OB", b"OD", b"OF", b"OL", b"OV", b"OW", b"SQ", b"SV", b"UC", b"UN", b"UR", b"UT", b"UV",
];
/// The VRs of PS3.5 6.2, in their 2-byte spelling; an explicit-VR file
/// with another is refused (parsers disagree on its length's size).
pub(super) const VRS: [&[u8; 2]; 34] = [
    b"AE", b"AS", b"AT", b"CS", b"DA", b"DS", b"DT", b"FD", b"FL", b"IS", b"LO", b"LT", b"OB",
    b"OD", b"OF", b"OL", b"OV", b"OW", b"PN", b"SH", b"SL", b"SQ", b"SS", b"ST", b"SV", b"TM",
    b"UC", b"UI", b"UL", b"UN", b"UR", b"US", b"UT", b"UV",
];

/// The VR dicom-rs reads an implicit-VR element with: OW for Pixel Data
/// and overlays (60xx,3000), else the standard dictionary's, relaxed ("US
/// or SS" is US, "OB or OW" OW), else UN. A sequence of defined length is
/// known only so.
pub(super) fn implicit((g, n): Tag) -> [u8; 2] {
    if (g, n) == PIXEL_DATA || (g >> 8 == 0x60 && n == 0x3000) {
        return *b"OW";
    }
    entry((g, n)).map_or(*b"UN", |vr| vr.relaxed().to_bytes())
}

/// Refuses a value of `len` bytes that is not a whole number of `vr`'s
/// values at `tag` ([`value_size`]): dicom-rs reads the whole values only
/// and then steps on by the full length, which would leave it reading its
/// next header from inside the value.
pub(super) fn whole_values(tag: Tag, vr: &[u8; 2], len: u32) -> Result<(), String> {
    let size = value_size(tag, vr);
    if len.is_multiple_of(size) {
        return Ok(());
    }
    let ((g, n), vr) = (tag, String::from_utf8_lossy(vr));
    Err(format!(
        "element ({g:04X},{n:04X}) of VR {vr} holds {len} bytes, not a whole number of {size}-byte values"
    ))
}

/// The bytes of one value of an element of `vr` at `tag`, as dicom-rs
/// reads it: AT, the binary integers and floats and their O- forms by
/// their size, the rest byte by byte. A tag whose dictionary VR is "US or
/// SS" is read as SS after a signed Pixel Representation, whatever its
/// explicit VR: its values are 2 bytes at least.
fn value_size(tag: Tag, vr: &[u8; 2]) -> u32 {
    let size = match vr {
        b"US" | b"SS" | b"OW" => 2,
        b"AT" | b"UL" | b"SL" | b"FL" | b"OL" | b"OF" => 4,
        b"FD" | b"SV" | b"UV" | b"OD" | b"OV" => 8,
        _ => 1,
    };
    match entry(tag) == Some(VirtualVr::Xs) {
        true => size.max(2),
        false => size,
    }
}

fn entry((g, n): Tag) -> Option<VirtualVr> {
    let entry = StandardDataDictionary.by_tag(dicom_core::Tag(g, n));
    entry.map(|e| e.vr())
}
