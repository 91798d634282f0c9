//! The walk against dicom-rs's reading of the same bytes: wherever the
//! two would place an end differently, the file is refused (each such
//! place let dicom-rs reserve a length the walk never checked).

use super::*;

/// Undefined lengths as the parser reads them: the items of an explicit
/// UN or OB hold explicit VR (PS3.5 6.2.2 says implicit for UN; dicom-rs
/// reads the data set's encoding), so a 2 GiB OB header inside an item is
/// refused, not stepped over as a fragment, and implicit VR inside an
/// explicit UN is refused; only Pixel Data's undefined length holds
/// fragments, whatever its VR and depth.
#[test]
fn undefined_lengths_are_read_as_the_parser_reads_them() {
    let inner = [explicit((0x0028, 0x0010), b"US", &[3, 0], None)];
    let data = [
        explicit((0x0009, 0x1001), b"UN", &items(&inner), Some(UNDEFINED)),
        explicit(PIXEL_DATA, b"OW", &look_alike(), None),
    ]
    .concat();
    let bytes = file(EXPLICIT_VR, &data);
    assert_eq!(walk(&bytes), found(&bytes, EXPLICIT_VR, 12, 0));
    let refused = |data: &[u8]| walk(&file(EXPLICIT_VR, data)).unwrap_err();
    let implicit_inner = [implicit((0x0028, 0x0010), &[3, 0], None)];
    let un = explicit(
        (0x0009, 0x1001),
        b"UN",
        &items(&implicit_inner),
        Some(UNDEFINED),
    );
    let said = "element (0028,0010) has VR bytes 02 00, not a DICOM VR";
    assert_eq!(refused(&un), said);
    let hidden = explicit((0x0009, 0x1002), b"OB", &[], Some(0x7FFF_FFF0));
    let value = [
        implicit(ITEM, &hidden, None),
        implicit(SEQUENCE_END, &[], None),
    ]
    .concat();
    let ob = explicit((0x0009, 0x1001), b"OB", &value, Some(UNDEFINED));
    let said = "element (0009,1002) declares 2147483632 bytes, the file holds 8 after it";
    assert_eq!(refused(&ob), said);
    // An icon of VR UN: its fragment's bytes are not a data set.
    let fragments = [
        implicit(ITEM, &[0xFF; 6], None),
        implicit(SEQUENCE_END, &[], None),
    ]
    .concat();
    let icon = explicit(PIXEL_DATA, b"UN", &fragments, Some(UNDEFINED));
    let data = [
        explicit((0x0088, 0x0200), b"SQ", &items(&[icon]), Some(UNDEFINED)),
        explicit(PIXEL_DATA, b"OB", &look_alike(), None),
    ]
    .concat();
    let bytes = file(EXPLICIT_VR, &data);
    assert_eq!(walk(&bytes), found(&bytes, EXPLICIT_VR, 12, 0));
}

/// Items and delimiters among a data set's elements are refused: dicom-rs
/// steps over a top-level item delimiter's header but not the bytes its
/// length counts, and closes an item of defined length at one. Only the
/// delimiter that closes an item of undefined length is walked.
#[test]
fn delimiters_out_of_place_are_refused() {
    let stray = implicit(ITEM_END, &[0; 12], None);
    let err = walk(&file(EXPLICIT_VR, &stray)).unwrap_err();
    assert_eq!(err, "data set holds (FFFE,E00D) outside a sequence");
    let err = walk(&file(IMPLICIT_VR, &implicit(ITEM, &[], None))).unwrap_err();
    assert_eq!(err, "data set holds (FFFE,E000) outside a sequence");
    let item = implicit(ITEM, &implicit(ITEM_END, &[], None), None);
    let data = explicit((0x0008, 0x1140), b"SQ", &item, None);
    let err = walk(&file(EXPLICIT_VR, &data)).unwrap_err();
    assert_eq!(err, "an item holds (FFFE,E00D) among its elements");
}

/// The meta group ends where its length element says, as dicom-rs reads
/// it: a group-2 element after it belongs to the data set, in the data
/// set's encoding (implicit here: "SH" and FF FF make a length of
/// 0xFFFF4853, not a short string's 65535 bytes); an element straddling
/// the count is read whole, the data set after it. The length element
/// comes first; another group, or an undefined length, inside is refused.
#[test]
fn the_meta_group_ends_at_its_length() {
    let late = [
        implicit((0x0008, 0x0060), b"CT", None),
        [tag_bytes((0x0002, 0x0099)), b"SH\xFF\xFF".to_vec()].concat(),
        vec![0; 65535],
    ]
    .concat();
    let err = walk(&file(IMPLICIT_VR, &late)).unwrap_err();
    let said = "element (0002,0099) declares 4294920275 bytes, the file holds 65535 after it";
    assert_eq!(err, said);
    let pixels = explicit(PIXEL_DATA, b"OB", &look_alike(), None);
    let mut bytes = [meta(&syntax_element(EXPLICIT_VR)), pixels].concat();
    bytes[140..144].copy_from_slice(&1u32.to_le_bytes());
    assert_eq!(walk(&bytes), found(&bytes, EXPLICIT_VR, 12, 0));
    let mut bytes = file(EXPLICIT_VR, &[]);
    bytes.drain(132..144);
    let said = "meta group does not begin with its length, (0002,0000) of 4 bytes";
    assert_eq!(walk(&bytes).unwrap_err(), said);
    let outside = [meta(&[]), syntax_element(EXPLICIT_VR)].concat();
    let said = "meta group lacks a Transfer Syntax UID";
    assert_eq!(walk(&outside).unwrap_err(), said);
    let stray = meta(&explicit((0x0008, 0x0060), b"CS", b"CT", None));
    assert_eq!(walk(&stray).unwrap_err(), "meta group holds (0008,0060)");
    let open = meta(&explicit((2, 0x0102), b"OB", &[], Some(UNDEFINED)));
    let said = "meta group element (0002,0102) has an undefined length";
    assert_eq!(walk(&open).unwrap_err(), said);
}

/// A binary value whose length is not a whole number of its values is
/// refused: dicom-rs reads the whole values only, then steps the full
/// length, reading its next header from inside this value (FD of 4 bytes
/// explicit, and implicit by the dictionary; "US or SS" of an odd length,
/// which dicom-rs reads as SS after a signed Pixel Representation,
/// whatever the explicit VR).
#[test]
fn binary_values_hold_whole_values() {
    let fd = explicit((0x0018, 0x9087), b"FD", &[0; 4], None);
    let said = "element (0018,9087) of VR FD holds 4 bytes, not a whole number of 8-byte values";
    assert_eq!(walk(&file(EXPLICIT_VR, &fd)).unwrap_err(), said);
    let fd = implicit((0x0018, 0x9087), &[0; 4], None);
    assert_eq!(walk(&file(IMPLICIT_VR, &fd)).unwrap_err(), said);
    let xs = explicit((0x0028, 0x0106), b"OB", &[0; 3], None);
    let said = "element (0028,0106) of VR OB holds 3 bytes, not a whole number of 2-byte values";
    assert_eq!(walk(&file(EXPLICIT_VR, &xs)).unwrap_err(), said);
    let whole = [
        explicit((0x0018, 0x9087), b"FD", &[0; 16], None),
        explicit((0x0028, 0x0106), b"US", &[0; 2], None),
        explicit((0x0008, 0x0060), b"CS", b"CT ", None),
        explicit(PIXEL_DATA, b"OB", &look_alike(), None),
    ]
    .concat();
    let bytes = file(EXPLICIT_VR, &whole);
    assert_eq!(walk(&bytes), found(&bytes, EXPLICIT_VR, 12, 0));
}

/// Delimiters have length 0, and an icon's encapsulated pixels at least
/// one item: dicom-rs, meeting a sequence delimiter first there, misses
/// the end of the item holding it and reads the next header as an element.
#[test]
fn delimiters_have_no_length_and_fragments_an_item() {
    let refused = |data: &[u8]| walk(&file(EXPLICIT_VR, data)).unwrap_err();
    let closed = [
        implicit(ITEM, &[], Some(UNDEFINED)),
        implicit(ITEM_END, &[0; 4], None),
    ];
    let seq = [closed.concat(), implicit(SEQUENCE_END, &[], None)].concat();
    let sq = explicit((0x0088, 0x0200), b"SQ", &seq, Some(UNDEFINED));
    assert_eq!(refused(&sq), "delimiter (FFFE,E00D) has length 4, not 0");
    let open = implicit(SEQUENCE_END, &[], Some(0xFFFF_FFF0));
    let sq = explicit((0x0088, 0x0200), b"SQ", &open, Some(UNDEFINED));
    assert_eq!(
        refused(&sq),
        "delimiter (FFFE,E0DD) has length 4294967280, not 0"
    );
    let empty = explicit(
        PIXEL_DATA,
        b"OB",
        &implicit(SEQUENCE_END, &[], None),
        Some(UNDEFINED),
    );
    let item = implicit(ITEM, &empty, None);
    let sq = explicit((0x0088, 0x0200), b"SQ", &item, Some(UNDEFINED));
    assert_eq!(refused(&sq), "encapsulated pixels hold no items");
}

/// A "US or SS" tag's explicit SQ of an odd defined length is refused:
/// after a signed Pixel Representation dicom-rs reads it as SS values, a
/// byte short, and took the next header from inside it (a 190-byte file
/// read an OD of 0xFFFFFF00 bytes).
#[test]
fn a_us_or_ss_sequence_holds_whole_values() {
    let ob = explicit((0x0011, 0x1010), b"OB", &[0], None);
    let sq = explicit((0x0028, 0x0106), b"SQ", &implicit(ITEM, &ob, None), None);
    let data = [explicit((0x0028, 0x0103), b"US", &[1, 0], None), sq].concat();
    let said = "element (0028,0106) of VR SQ holds 21 bytes, not a whole number of 2-byte values";
    assert_eq!(walk(&file(EXPLICIT_VR, &data)).unwrap_err(), said);
}

/// At most MAX_ELEMENTS element headers are walked (dicom-rs would keep
/// each in its tree): one more, of empty values, is refused.
#[test]
fn element_headers_are_bounded() {
    let empty = explicit((0x0009, 0x0010), b"LO", &[], None);
    let data = empty.repeat(MAX_ELEMENTS as usize);
    let err = walk(&file(EXPLICIT_VR, &data)).unwrap_err();
    let said = format!("file holds over {MAX_ELEMENTS} elements before its pixels");
    assert_eq!(err, said);
    // The meta group's three headers (its length, (0002,0001), the
    // syntax) count too: with them, exactly MAX_ELEMENTS.
    let fewer = empty.repeat(MAX_ELEMENTS as usize - 3);
    assert!(walk(&file(EXPLICIT_VR, &fewer)).is_ok());
}

/// In implicit VR dicom-rs reads Pixel Data and overlays (60xx,3000) as
/// OW and every other tag by the dictionary: an overlay's description (LO)
/// of 3 bytes is walked, its data of 3 bytes refused.
#[test]
fn implicit_vrs_are_the_parsers() {
    let lo = implicit((0x6000, 0x0022), b"abc", None);
    let data = [lo, implicit(PIXEL_DATA, &look_alike(), None)].concat();
    let bytes = file(IMPLICIT_VR, &data);
    assert_eq!(walk(&bytes), found(&bytes, IMPLICIT_VR, 8, 0));
    let overlay = implicit((0x6000, 0x3000), &[0; 3], None);
    let said = "element (6000,3000) of VR OW holds 3 bytes, not a whole number of 2-byte values";
    assert_eq!(walk(&file(IMPLICIT_VR, &overlay)).unwrap_err(), said);
}
