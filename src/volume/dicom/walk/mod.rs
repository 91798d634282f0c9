//! Where a DICOM Part 10 file keeps its pixels, found by walking its
//! elements from the start: each element header read, each sequence
//! entered item by item (of defined length or not, explicit VR or implicit,
//! where the standard dictionary names the sequences), every other value
//! stepped over by a seek, never read or allocated. Bytes inside another
//! value (pixels that look like an element header, an icon's Pixel Data
//! inside a sequence) are never taken for the Pixel Data, and every length
//! before it is checked against its container and the file, so the header
//! parser that reads what the walk covered can trust them.
//!
//! The walk reads the file as that parser (dicom-rs) does, not only as the
//! standard says, since a length the two place differently is a length the
//! parser reads unchecked: the meta group ends where its group length says;
//! an undefined length other than Pixel Data's is a sequence in the data
//! set's own encoding (an explicit UN's too, where PS3.5 6.2.2 says implicit);
//! items and delimiters among a data set's elements are refused.

use std::io::{ErrorKind, Read, Seek};

mod meta;
mod vr;

use vr::{LONG_VRS, VRS};

/// The length of a sequence or item closed by a delimiter.
const UNDEFINED: u32 = u32::MAX;
const PIXEL_DATA: Tag = (0x7FE0, 0x0010);
const TRANSFER_SYNTAX: Tag = (0x0002, 0x0010);
const META_LENGTH: Tag = (0x0002, 0x0000);
const ITEM: Tag = (0xFFFE, 0xE000);
const ITEM_END: Tag = (0xFFFE, 0xE00D);
const SEQUENCE_END: Tag = (0xFFFE, 0xE0DD);
/// Sequences nested deeper than this refuse the file (real files nest a
/// handful; the limit keeps a hostile file from exhausting the stack).
pub(super) const MAX_DEPTH: usize = 64;
/// Element headers (items and delimiters too) a file may hold before its
/// pixels: dicom-rs keeps each in a tree at ~100 bytes or more, so a header
/// of tiny elements would cost 12× its size (2^21: ~200 MB at most, ten
/// times a large multi-frame file's per-frame groups).
pub(super) const MAX_ELEMENTS: u64 = 1 << 21;
/// Implicit VR little endian, the one native syntax without VRs.
pub(super) const IMPLICIT_VR: &str = "1.2.840.10008.1.2";
/// Explicit VR little endian, the other native syntax.
pub(super) const EXPLICIT_VR: &str = "1.2.840.10008.1.2.1";
/// A Part 10 file's 128-byte preamble and "DICM".
pub(super) const PREFIX: usize = 132;

/// Whether `start` (a file's first [`PREFIX`] bytes) opens a Part 10 file.
pub(super) fn is_part10(start: &[u8]) -> bool {
    start.get(128..PREFIX) == Some(b"DICM")
}
/// Syntaxes whose data set is not little endian as written (big endian,
/// deflated, JPIP referenced deflate): refused after the meta group.
pub(super) const OPAQUE: [&str; 3] = [
    "1.2.840.10008.1.2.2",
    "1.2.840.10008.1.2.1.99",
    "1.2.840.10008.1.2.4.95",
];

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
    /// The file's size, as the walk took it.
    pub size: u64,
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
    /// The VR dicom-rs reads it with.
    vr: [u8; 2],
    len: u32,
    kind: Kind,
}

impl Element {
    /// An element read with `vr`: SQ is a sequence; of another VR, Pixel
    /// Data of undefined length holds fragments and any other of undefined
    /// length a sequence, as the parser reads them.
    fn new(tag: Tag, vr: [u8; 2], len: u32) -> Element {
        let kind = match (&vr == b"SQ", len == UNDEFINED, tag == PIXEL_DATA) {
            (true, _, _) => Kind::Sequence,
            (false, true, true) => Kind::Fragments,
            (false, true, false) => Kind::Sequence,
            (false, false, _) => Kind::Bytes,
        };
        Element { tag, vr, len, kind }
    }
}

/// How a value is walked.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// Stepped over.
    Bytes,
    /// Items of data sets, in the encoding of the data set holding it.
    Sequence,
    /// Encapsulated pixels: items of bytes.
    Fragments,
}

/// Walks a Part 10 file of `size` bytes from its start: the preamble and
/// "DICM", the meta group (explicit VR in every syntax), then the data set
/// in its syntax's encoding up to the top-level Pixel Data.
pub(super) fn layout(source: impl Read + Seek, size: u64) -> Walked<Layout> {
    let mut walk = Walk {
        source,
        at: 0,
        size,
        elements: 0,
    };
    let start: [u8; PREFIX] = walk.take()?;
    if !is_part10(&start) {
        return Err("file lacks the DICM prefix".into());
    }
    let syntax = walk.meta()?;
    let explicit = syntax != IMPLICIT_VR;
    if OPAQUE.contains(&syntax.as_str()) {
        return Ok(Layout::without_pixels(syntax, size));
    }
    while let Some(raw) = walk.next()? {
        let header_start = walk.at - 8;
        let e = walk.element(raw, explicit)?;
        if e.tag.0 == 0xFFFE {
            let (g, n) = e.tag;
            return Err(format!(
                "data set holds ({g:04X},{n:04X}) outside a sequence"
            ));
        }
        if e.tag == PIXEL_DATA {
            let len = (e.len != UNDEFINED).then_some(u64::from(e.len));
            let pixels = Some(Pixels {
                start: walk.at,
                len,
            });
            return Ok(Layout {
                syntax,
                header_end: header_start,
                size,
                pixels,
            });
        }
        walk.value(&e, explicit, 0)?;
    }
    Ok(Layout::without_pixels(syntax, size))
}

impl Layout {
    /// A file of `size` bytes whose pixels the walk did not find: the
    /// header is the whole file.
    fn without_pixels(syntax: String, size: u64) -> Layout {
        Layout {
            syntax,
            header_end: size,
            size,
            pixels: None,
        }
    }
}

struct Walk<R> {
    source: R,
    /// The offset of the next byte the walk reads.
    at: u64,
    size: u64,
    /// Element headers read so far.
    elements: u64,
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
            true => self.take_header().map(Some),
            false => Ok(None),
        }
    }

    /// Reads one element header; items and delimiters (group FFFE) have
    /// no VR in either encoding.
    fn element(&mut self, raw: [u8; 8], explicit: bool) -> Walked<Element> {
        let tag = tag_of(&raw);
        let vr = [raw[4], raw[5]];
        if !explicit || tag.0 == 0xFFFE {
            let vr = match explicit {
                true => *b"UN",
                false => vr::implicit(tag),
            };
            return Ok(Element::new(tag, vr, u32_at(&raw[4..])));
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
        let len = match LONG_VRS.contains(&&vr) {
            true => u32_at(&self.take::<4>()?),
            false => u32::from(u16_at(&raw[6..])),
        };
        Ok(Element::new(tag, vr, len))
    }

    fn header(&mut self, explicit: bool) -> Walked<Element> {
        let raw = self.take_header()?;
        self.element(raw, explicit)
    }

    /// An element header's first 8 bytes, counted against MAX_ELEMENTS.
    fn take_header(&mut self) -> Walked<[u8; 8]> {
        self.elements += 1;
        if self.elements > MAX_ELEMENTS {
            return Err(format!(
                "file holds over {MAX_ELEMENTS} elements before its pixels"
            ));
        }
        self.take()
    }

    /// Where a value of `e`'s length ends (None: undefined), checked
    /// against the file.
    fn end(&self, e: &Element) -> Walked<Option<u64>> {
        if e.len == UNDEFINED {
            return Ok(None);
        }
        let left = self.size.saturating_sub(self.at);
        if u64::from(e.len) > left {
            let (g, n) = e.tag;
            return Err(format!(
                "element ({g:04X},{n:04X}) declares {} bytes, the file holds {left} after it",
                e.len
            ));
        }
        Ok(Some(self.at + u64::from(e.len)))
    }

    fn seek_to(&mut self, end: u64) -> Walked<()> {
        let step = end - self.at; // ≥ 0: `end` is past `at` by a length
        self.source
            .seek_relative(step as i64)
            .map_err(|e| crate::output::io_message(&e))?;
        self.at = end;
        Ok(())
    }

    /// Steps over an element's value: bytes by a seek, a sequence item by
    /// item, encapsulated pixels fragment by fragment.
    fn value(&mut self, e: &Element, explicit: bool, depth: usize) -> Walked<()> {
        let end = self.end(e)?;
        if end.is_some() {
            // A sequence's too: a "US or SS" tag's SQ is read as SS values.
            vr::whole_values(e.tag, &e.vr, e.len)?;
        }
        match (e.kind, end) {
            (Kind::Bytes, Some(end)) => self.seek_to(end),
            (Kind::Sequence, _) => self.items(end, Some(explicit), depth),
            _ => self.items(end, None, depth),
        }
    }

    /// The items of a sequence ending at `end` (None: at its delimiter),
    /// each a data set walked in the encoding `inside` names, or bytes
    /// (fragments) where it names none.
    fn items(&mut self, end: Option<u64>, inside: Option<bool>, depth: usize) -> Walked<()> {
        if depth == MAX_DEPTH {
            return Err(format!("file nests sequences over {MAX_DEPTH} deep"));
        }
        let mut first = true;
        while end != Some(self.at) {
            let item = self.header(inside.unwrap_or(true))?;
            let item_end = match item.tag {
                // dicom-rs would miss the end of an item this closes.
                SEQUENCE_END if first && inside.is_none() => {
                    return Err("encapsulated pixels hold no items".into())
                }
                SEQUENCE_END if end.is_none() => return delimiter(&item),
                ITEM => self.end(&item)?,
                (g, n) => return Err(format!("sequence holds ({g:04X},{n:04X}), not an item")),
            };
            match (inside, item_end) {
                (Some(explicit), _) => self.elements(item_end, explicit, depth + 1)?,
                (None, Some(item_end)) => self.seek_to(item_end)?,
                (None, None) => return Err("a pixel fragment has no length".into()),
            }
            if end.is_some_and(|end| self.at > end) {
                return Err("an item runs past the end of its sequence".into());
            }
            first = false;
        }
        Ok(())
    }

    /// The elements of an item ending at `end` (None: at its delimiter).
    fn elements(&mut self, end: Option<u64>, explicit: bool, depth: usize) -> Walked<()> {
        while end != Some(self.at) {
            let e = self.header(explicit)?;
            match e.tag {
                ITEM_END if end.is_none() => return delimiter(&e),
                (0xFFFE, n) => {
                    return Err(format!("an item holds (FFFE,{n:04X}) among its elements"))
                }
                _ => self.value(&e, explicit, depth)?,
            }
            if end.is_some_and(|end| self.at > end) {
                let (g, n) = e.tag;
                return Err(format!(
                    "element ({g:04X},{n:04X}) runs past the end of its item"
                ));
            }
        }
        Ok(())
    }
}

/// A delimiter's length must be 0 (PS3.5 7.5).
fn delimiter(e: &Element) -> Walked<()> {
    match e.len {
        0 => Ok(()),
        len => {
            let (g, n) = e.tag;
            Err(format!(
                "delimiter ({g:04X},{n:04X}) has length {len}, not 0"
            ))
        }
    }
}

#[cfg(test)]
mod tests;
