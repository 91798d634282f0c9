//! Where a DICOM Part 10 file keeps its pixels, found by walking its
//! elements from the start: each element header read and its value stepped
//! over (a seek, never a read or an allocation of the declared length),
//! sequences of undefined length entered item by item. Bytes inside another
//! value (pixels that look like an element header, an icon's Pixel Data
//! inside a sequence) are never taken for the Pixel Data, and every length
//! before it is checked against the file, so the header parser that reads
//! what the walk covered can trust them.

use std::io::{ErrorKind, Read, Seek};

/// The length of a sequence or item closed by a delimiter.
const UNDEFINED: u32 = u32::MAX;
const PIXEL_DATA: Tag = (0x7FE0, 0x0010);
const TRANSFER_SYNTAX: Tag = (0x0002, 0x0010);
const ITEM: Tag = (0xFFFE, 0xE000);
const ITEM_END: Tag = (0xFFFE, 0xE00D);
const SEQUENCE_END: Tag = (0xFFFE, 0xE0DD);
/// Sequences nested deeper than this refuse the file (real files nest a
/// handful; the limit keeps a hostile file from exhausting the stack).
pub(super) const MAX_DEPTH: usize = 64;
/// Explicit VRs whose header has 2 reserved bytes and a 4-byte length
/// (PS3.5 7.1.2); every other VR has a 2-byte length.
const LONG_VRS: [&[u8; 2]; 13] = [
    b"OB", b"OD", b"OF", b"OL", b"OV", b"OW", b"SQ", b"SV", b"UC", b"UN", b"UR", b"UT", b"UV",
];
/// The VRs of PS3.5 6.2, in their 2-byte spelling; an explicit-VR file
/// with another is refused (parsers disagree on its length's size).
const VRS: [&[u8; 2]; 34] = [
    b"AE", b"AS", b"AT", b"CS", b"DA", b"DS", b"DT", b"FD", b"FL", b"IS", b"LO", b"LT", b"OB",
    b"OD", b"OF", b"OL", b"OV", b"OW", b"PN", b"SH", b"SL", b"SQ", b"SS", b"ST", b"SV", b"TM",
    b"UC", b"UI", b"UL", b"UN", b"UR", b"US", b"UT", b"UV",
];
/// Implicit VR little endian, the one native syntax without VRs.
pub(super) const IMPLICIT_VR: &str = "1.2.840.10008.1.2";
/// Syntaxes whose data set is not little endian as written (big endian,
/// deflated): the walk stops after the meta group.
const OPAQUE: [&str; 2] = ["1.2.840.10008.1.2.2", "1.2.840.10008.1.2.1.99"];

/// (group, element).
type Tag = (u16, u16);

/// Why a walk stopped, in words that follow "DICOM".
type Walked<T> = Result<T, String>;

/// What the walk found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct Layout {
    /// The meta group's Transfer Syntax UID, without padding.
    pub syntax: String,
    /// Where the top-level Pixel Data's header starts (the file's size when
    /// it has none): the bytes before it are the header.
    pub header_end: u64,
    /// The Pixel Data's value, as declared; None when the file has none or
    /// its data set was not walked (an opaque syntax).
    pub pixels: Option<Pixels>,
}

/// The Pixel Data's value: its first byte and its declared length (None:
/// undefined, encapsulated fragments). The caller checks it fits the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Pixels {
    pub start: u64,
    pub len: Option<u64>,
}

struct Element {
    tag: Tag,
    len: u32,
    /// Explicit VR UN: one of undefined length holds implicit VR (PS3.5 6.2.2).
    unknown: bool,
}

/// Walks a Part 10 file of `size` bytes from its start: the preamble and
/// "DICM", the meta group (explicit VR in every syntax), then the data set
/// in its syntax's encoding up to the top-level Pixel Data.
pub(super) fn layout(source: impl Read + Seek, size: u64) -> Walked<Layout> {
    let mut walk = Walk {
        source,
        at: 0,
        size,
    };
    let start: [u8; 132] = walk.take()?;
    if &start[128..] != b"DICM" {
        return Err("file lacks the DICM prefix".into());
    }
    let mut syntax = String::new();
    while let Some(raw) = walk.next()? {
        let header_start = walk.at - 8;
        let tag = tag_of(&raw);
        if tag.0 == 0x0002 {
            let e = walk.element(raw, true)?;
            match tag == TRANSFER_SYNTAX && e.len <= 64 {
                true => syntax = walk.text(e.len)?,
                false => walk.value(&e, true, 0)?,
            }
            continue;
        }
        if OPAQUE.contains(&syntax.as_str()) {
            break;
        }
        let e = walk.element(raw, syntax != IMPLICIT_VR)?;
        if tag == PIXEL_DATA {
            let len = (e.len != UNDEFINED).then_some(u64::from(e.len));
            let pixels = Some(Pixels {
                start: walk.at,
                len,
            });
            return Ok(Layout {
                syntax,
                header_end: header_start,
                pixels,
            });
        }
        walk.value(&e, syntax != IMPLICIT_VR, 0)?;
    }
    Ok(Layout {
        syntax,
        header_end: size,
        pixels: None,
    })
}

struct Walk<R> {
    source: R,
    /// The offset of the next byte the walk reads.
    at: u64,
    size: u64,
}

fn u16_at(b: &[u8]) -> u16 {
    u16::from_le_bytes([b[0], b[1]])
}

fn u32_at(b: &[u8]) -> u32 {
    u32::from_le_bytes([b[0], b[1], b[2], b[3]])
}

fn tag_of(raw: &[u8; 8]) -> Tag {
    (u16_at(&raw[0..]), u16_at(&raw[2..]))
}

impl<R: Read + Seek> Walk<R> {
    fn take<const N: usize>(&mut self) -> Walked<[u8; N]> {
        let mut b = [0; N];
        self.source.read_exact(&mut b).map_err(|e| match e.kind() {
            ErrorKind::UnexpectedEof => {
                format!("file ends inside an element header at byte {}", self.at)
            }
            _ => crate::output::io_message(&e),
        })?;
        self.at += N as u64;
        Ok(b)
    }

    /// The next element's first 8 bytes; None at the file's end.
    fn next(&mut self) -> Walked<Option<[u8; 8]>> {
        match self.at < self.size {
            true => self.take().map(Some),
            false => Ok(None),
        }
    }

    /// Reads one element header; items and delimiters (group FFFE) have
    /// no VR in either encoding.
    fn element(&mut self, raw: [u8; 8], explicit: bool) -> Walked<Element> {
        let tag = tag_of(&raw);
        let vr = [raw[4], raw[5]];
        if !explicit || tag.0 == 0xFFFE {
            let len = u32_at(&raw[4..]);
            return Ok(Element {
                tag,
                len,
                unknown: false,
            });
        }
        if !VRS.contains(&&vr) {
            let (g, n) = tag;
            let vr = match vr.iter().all(u8::is_ascii_graphic) {
                true => format!("'{}'", String::from_utf8_lossy(&vr)),
                false => format!("bytes {:02X} {:02X}", vr[0], vr[1]),
            };
            return Err(format!(
                "element ({g:04X},{n:04X}) has VR {vr}, not a DICOM VR"
            ));
        }
        if !LONG_VRS.contains(&&vr) {
            let len = u32::from(u16_at(&raw[6..]));
            return Ok(Element {
                tag,
                len,
                unknown: false,
            });
        }
        let len = u32_at(&self.take::<4>()?);
        Ok(Element {
            tag,
            len,
            unknown: &vr == b"UN",
        })
    }

    fn header(&mut self, explicit: bool) -> Walked<Element> {
        let raw = self.take()?;
        self.element(raw, explicit)
    }

    /// A short text value (a UID), without its padding.
    fn text(&mut self, len: u32) -> Walked<String> {
        let mut b = [0; 64];
        let b = &mut b[..len as usize];
        self.source
            .read_exact(b)
            .map_err(|_| "file ends inside its meta group")?;
        self.at += u64::from(len);
        let text = String::from_utf8_lossy(b);
        Ok(text.trim_end_matches(['\0', ' ']).to_string())
    }

    /// Steps over a value of defined length.
    fn skip(&mut self, e: &Element) -> Walked<()> {
        let left = self.size.saturating_sub(self.at);
        if u64::from(e.len) > left {
            let (g, n) = e.tag;
            return Err(format!(
                "element ({g:04X},{n:04X}) declares {} bytes, the file holds {left} after it",
                e.len
            ));
        }
        self.source
            .seek_relative(i64::from(e.len))
            .map_err(|e| crate::output::io_message(&e))?;
        self.at += u64::from(e.len);
        Ok(())
    }

    /// Steps over an element's value: by its length, or item by item.
    fn value(&mut self, e: &Element, explicit: bool, depth: usize) -> Walked<()> {
        if e.len != UNDEFINED {
            return self.skip(e);
        }
        if depth == MAX_DEPTH {
            return Err(format!("file nests sequences over {MAX_DEPTH} deep"));
        }
        let explicit = explicit && !e.unknown;
        loop {
            let item = self.header(explicit)?;
            match item.tag {
                SEQUENCE_END => return Ok(()),
                ITEM if item.len == UNDEFINED => self.item(explicit, depth + 1)?,
                ITEM => self.skip(&item)?,
                (g, n) => return Err(format!("sequence holds ({g:04X},{n:04X}), not an item")),
            }
        }
    }

    /// Steps over the elements of an item of undefined length.
    fn item(&mut self, explicit: bool, depth: usize) -> Walked<()> {
        loop {
            let e = self.header(explicit)?;
            if e.tag == ITEM_END {
                return Ok(());
            }
            self.value(&e, explicit, depth)?;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXPLICIT_VR: &str = "1.2.840.10008.1.2.1";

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

    /// A Part 10 file: preamble, a meta group naming `syntax` (padded to
    /// even with a NUL) after another meta element, then `data`.
    fn file(syntax: &str, data: &[u8]) -> Vec<u8> {
        let mut b = vec![0; 128];
        b.extend(b"DICM");
        b.extend(explicit((2, 1), b"OB", &[0, 1], None));
        let mut uid = syntax.as_bytes().to_vec();
        uid.resize(syntax.len().next_multiple_of(2), 0);
        b.extend(explicit(TRANSFER_SYNTAX, b"UI", &uid, None));
        [b, data.to_vec()].concat()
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
    /// length; an explicit UN of undefined length holds implicit VR.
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
        let data = [
            explicit((0x0009, 0x1001), b"UN", &items(&inner), Some(UNDEFINED)),
            explicit(PIXEL_DATA, b"OW", &look_alike(), None),
        ]
        .concat();
        let bytes = file(EXPLICIT_VR, &data);
        assert_eq!(walk(&bytes), found(&bytes, EXPLICIT_VR, 12, 0));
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
}
