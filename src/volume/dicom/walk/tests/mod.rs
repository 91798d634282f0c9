//! The walk over hand-built files: each encoding, each kind of value, each
//! way a file is refused.

use super::*;

fn tag_bytes((g, n): Tag) -> Vec<u8> {
    [g.to_le_bytes(), n.to_le_bytes()].concat()
}

/// An explicit-VR element; `len` overrides the value's length.
fn explicit(tag: Tag, vr: &[u8; 2], value: &[u8], len: Option<u32>) -> Vec<u8> {
    let len = len.unwrap_or(value.len() as u32);
    let mut b = tag_bytes(tag);
    b.extend(vr);
    if LONG_VRS.contains(&vr) {
        b.extend([0, 0]);
        b.extend(len.to_le_bytes());
    } else {
        b.extend((len as u16).to_le_bytes());
    }
    [b, value.to_vec()].concat()
}

/// An implicit-VR element, or an item or delimiter in either encoding.
fn implicit(tag: Tag, value: &[u8], len: Option<u32>) -> Vec<u8> {
    let len = len.unwrap_or(value.len() as u32);
    [tag_bytes(tag), len.to_le_bytes().to_vec(), value.to_vec()].concat()
}

/// Items of undefined length, each closed by its delimiter, then the
/// sequence's delimiter: the value of a sequence of undefined length.
fn items(items: &[Vec<u8>]) -> Vec<u8> {
    let mut b = Vec::new();
    for item in items {
        b.extend(implicit(ITEM, item, Some(UNDEFINED)));
        b.extend(implicit(ITEM_END, &[], None));
    }
    [b, implicit(SEQUENCE_END, &[], None)].concat()
}

/// A Part 10 file's start: preamble, "DICM", then a meta group of
/// `elements` after its length element (0002,0000) counting them.
fn meta(elements: &[u8]) -> Vec<u8> {
    let mut b = vec![0; 128];
    b.extend(b"DICM");
    let count = (elements.len() as u32).to_le_bytes();
    b.extend(explicit(META_LENGTH, b"UL", &count, None));
    [b, elements.to_vec()].concat()
}

/// The Transfer Syntax UID element naming `syntax`, padded to even with
/// a NUL.
fn syntax_element(syntax: &str) -> Vec<u8> {
    let mut uid = syntax.as_bytes().to_vec();
    uid.resize(syntax.len().next_multiple_of(2), 0);
    explicit(TRANSFER_SYNTAX, b"UI", &uid, None)
}

/// A Part 10 file: a meta group naming `syntax` after another meta
/// element, then `data`.
fn file(syntax: &str, data: &[u8]) -> Vec<u8> {
    let first = explicit((2, 1), b"OB", &[0, 1], None);
    [
        meta(&[first, syntax_element(syntax)].concat()),
        data.to_vec(),
    ]
    .concat()
}

fn walk(bytes: &[u8]) -> Walked<Layout> {
    layout(std::io::Cursor::new(bytes), bytes.len() as u64)
}

/// Pixels beginning like a Pixel Data header declaring their own length.
fn look_alike() -> Vec<u8> {
    explicit(PIXEL_DATA, b"OB", &[7; 6], None)
}

/// The layout of `bytes` whose top-level Pixel Data, a look-alike of
/// 18 bytes, ends `tail` bytes before the file's end; checked to be there.
fn found(bytes: &[u8], syntax: &str, header: u64, tail: usize) -> Walked<Layout> {
    let start = bytes.len() - tail - 18;
    assert_eq!(&bytes[start..start + 18], &look_alike()[..]);
    let pixels = Some(Pixels {
        start: start as u64,
        len: Some(18),
    });
    let header_end = start as u64 - header;
    Ok(Layout {
        syntax: syntax.into(),
        header_end,
        size: bytes.len() as u64,
        pixels,
    })
}

/// An icon's Pixel Data inside a sequence of undefined length (in an
/// item of undefined length), a sequence of defined length holding a
/// look-alike, then the top-level Pixel Data whose pixels are a
/// look-alike too: the walk lands on the top level's value, 18 bytes.
#[test]
fn explicit_vr_steps_over_sequences_and_values() {
    let icon = explicit(PIXEL_DATA, b"OW", &[1, 2], None);
    let defined = implicit(ITEM, &look_alike(), None);
    // An item of defined length in a sequence of undefined length is
    // stepped over whole: its bytes (no item delimiter) are not walked.
    let mixed = [defined.clone(), implicit(SEQUENCE_END, &[], None)].concat();
    let data = [
        explicit((0x0008, 0x0060), b"CS", b"CT", None),
        explicit((0x0088, 0x0201), b"SQ", &mixed, Some(UNDEFINED)),
        explicit((0x0088, 0x0200), b"SQ", &items(&[icon]), Some(UNDEFINED)),
        explicit((0x0089, 0x0001), b"SQ", &defined, None),
        explicit(PIXEL_DATA, b"OB", &look_alike(), None),
        b"trailing bytes no parser reads".to_vec(),
    ]
    .concat();
    let bytes = file(EXPLICIT_VR, &data);
    assert_eq!(walk(&bytes), found(&bytes, EXPLICIT_VR, 12, 30));
}

/// Implicit VR: no VR bytes, a sequence known only by its undefined
/// length.
#[test]
fn implicit_vr_and_unknown_sequences() {
    let inner = [implicit((0x0028, 0x0010), &[3, 0], None)];
    let data = [
        implicit((0x0008, 0x0060), b"MR", None),
        implicit((0x0088, 0x0200), &items(&inner), Some(UNDEFINED)),
        implicit(PIXEL_DATA, &look_alike(), None),
    ]
    .concat();
    let bytes = file(IMPLICIT_VR, &data);
    assert_eq!(walk(&bytes), found(&bytes, IMPLICIT_VR, 8, 0));
}

/// Without a top-level Pixel Data: none, the header the whole file (an
/// icon's does not count); an opaque syntax's data set is not walked.
#[test]
fn no_pixel_data_is_none() {
    let none = |bytes: &[u8], syntax: &str| {
        let (syntax, header_end) = (syntax.to_string(), bytes.len() as u64);
        Ok(Layout {
            syntax,
            header_end,
            size: header_end,
            pixels: None,
        })
    };
    let icon = explicit(PIXEL_DATA, b"OW", &[1, 2], None);
    let data = explicit((0x0088, 0x0200), b"SQ", &items(&[icon]), Some(UNDEFINED));
    let bytes = file(EXPLICIT_VR, &data);
    assert_eq!(walk(&bytes), none(&bytes, EXPLICIT_VR));
    let bytes = file(EXPLICIT_VR, &[]);
    assert_eq!(walk(&bytes), none(&bytes, EXPLICIT_VR));
    // A value that ends exactly at the file's end fits it.
    let last = explicit((0x0008, 0x0060), b"CS", b"CT", None);
    let bytes = file(EXPLICIT_VR, &last);
    assert_eq!(walk(&bytes), none(&bytes, EXPLICIT_VR));
    for syntax in OPAQUE {
        let bytes = file(syntax, b"\x08\x00\x60\x00 not little endian");
        assert_eq!(walk(&bytes), none(&bytes, syntax));
    }
}

/// Each way a walk fails is said, never a panic or a long loop.
#[test]
fn damage_is_refused() {
    let refused = |data: &[u8]| walk(&file(EXPLICIT_VR, data)).unwrap_err();
    let long = explicit((0x0008, 0x0060), b"OB", &[0; 4], Some(1000));
    assert_eq!(
        refused(&long),
        "element (0008,0060) declares 1000 bytes, the file holds 4 after it"
    );
    assert!(refused(&[8, 0, 0x60]).starts_with("file ends inside an element header"));
    let stray = [explicit((0x0008, 0x0060), b"CS", &[], None), items(&[])].concat();
    let seq = explicit((0x0088, 0x0200), b"SQ", &stray, Some(UNDEFINED));
    assert_eq!(refused(&seq), "sequence holds (0008,0060), not an item");
    let open = explicit((0x0088, 0x0200), b"SQ", &[], Some(UNDEFINED));
    assert!(refused(&open).starts_with("file ends inside"));
    let mut zz = explicit((0x0008, 0x0060), b"ZZ", b"CT", None);
    let said = "element (0008,0060) has VR 'ZZ', not a DICOM VR";
    assert_eq!(refused(&zz), said);
    zz[4] = 0xA4;
    let said = "element (0008,0060) has VR bytes A4 5A, not a DICOM VR";
    assert_eq!(refused(&zz), said);
    let mut bytes = file(EXPLICIT_VR, &[]);
    bytes[131] = b'X';
    assert_eq!(walk(&bytes).unwrap_err(), "file lacks the DICM prefix");
    assert!(walk(&bytes[..100])
        .unwrap_err()
        .starts_with("file ends inside"));
}

/// Sequences of defined length are entered too (dicom-rs parses them):
/// damage inside an item is refused, in explicit VR by the SQ, in implicit
/// VR by the dictionary's (0008,1140) Referenced Image Sequence.
#[test]
fn sequences_of_defined_length_are_walked() {
    let mut zz = explicit((0x0008, 0x1150), b"UI", b"12", None);
    zz[4..6].copy_from_slice(&[0xA4, 0x4F]);
    let item = implicit(ITEM, &zz, None);
    let data = explicit((0x0008, 0x1140), b"SQ", &item, None);
    let err = walk(&file(EXPLICIT_VR, &data)).unwrap_err();
    assert_eq!(
        err,
        "element (0008,1150) has VR bytes A4 4F, not a DICOM VR"
    );
    // An element longer than its item, though not than the file.
    let long = implicit((0x0008, 0x1150), b"12", Some(4));
    let item = [implicit(ITEM, &long[..10], None), b"..".to_vec()].concat();
    let data = implicit((0x0008, 0x1140), &item, None);
    let err = walk(&file(IMPLICIT_VR, &data)).unwrap_err();
    assert_eq!(err, "element (0008,1150) runs past the end of its item");
    // An item longer than its sequence.
    let item = implicit(ITEM, b"", Some(8));
    let after = implicit((0x0008, 0x0060), b"", None);
    let data = [implicit((0x0008, 0x1140), &item, None), after].concat();
    let err = walk(&file(IMPLICIT_VR, &data)).unwrap_err();
    assert_eq!(err, "an item runs past the end of its sequence");
}

/// The meta group must name the transfer syntax, as a UID of ≤ 64 bytes,
/// trimmed of trailing whitespace and NULs as dicom-rs trims it (a tab
/// after implicit VR's UID is implicit VR).
#[test]
fn the_transfer_syntax_is_required() {
    let bytes = meta(&explicit((2, 1), b"OB", &[0, 1], None));
    let err = walk(&bytes).unwrap_err();
    assert_eq!(err, "meta group lacks a Transfer Syntax UID");
    let data = [
        implicit((0x0008, 0x0060), b"MR", None),
        implicit(PIXEL_DATA, &look_alike(), None),
    ]
    .concat();
    let bytes = file(&format!("{IMPLICIT_VR}\t"), &data);
    assert_eq!(walk(&bytes), found(&bytes, IMPLICIT_VR, 8, 0));
    let long = file(&"1.2".repeat(30), &[]);
    let err = walk(&long).unwrap_err();
    assert_eq!(
        err,
        "Transfer Syntax UID of 90 bytes (a UID has 64 at most)"
    );
}

/// Encapsulated Pixel Data (undefined length) is found, its length None.
#[test]
fn encapsulated_pixels_have_no_length() {
    let bytes = file(
        EXPLICIT_VR,
        &explicit(PIXEL_DATA, b"OB", &[], Some(UNDEFINED)),
    );
    let pixels = walk(&bytes).unwrap().pixels;
    let start = bytes.len() as u64;
    assert_eq!(pixels, Some(Pixels { start, len: None }));
}

/// Sequences nested MAX_DEPTH deep are walked; one more is refused.
#[test]
fn nesting_is_bounded() {
    let nest = |depth: usize| {
        let mut value = Vec::new();
        for _ in 0..depth {
            let sq = explicit((0x0088, 0x0200), b"SQ", &items(&[value]), Some(UNDEFINED));
            value = sq;
        }
        walk(&file(EXPLICIT_VR, &value))
    };
    assert!(nest(MAX_DEPTH).is_ok());
    let err = nest(MAX_DEPTH + 1).unwrap_err();
    assert_eq!(err, format!("file nests sequences over {MAX_DEPTH} deep"));
}

mod parser;
