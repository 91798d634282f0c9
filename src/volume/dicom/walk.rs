//! The top-level Pixel Data of a DICOM Part 10 file, found by walking the
//! file's elements: each element header read and its value stepped over,
//! sequences of undefined length entered item by item. Bytes inside another
//! value (pixels that look like an element header, an icon's Pixel Data
//! inside a sequence) are never taken for it, and no declared length is
//! allocated: the walk only moves an offset through bytes already read.

/// The length of a sequence or item closed by a delimiter.
const UNDEFINED: u32 = u32::MAX;
const PIXEL_DATA: Tag = (0x7FE0, 0x0010);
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
/// A Part 10 file's data starts after its 128-byte preamble and "DICM".
const PREAMBLE: usize = 132;

/// (group, element).
type Tag = (u16, u16);

/// Where a value lies in the file: its first byte and declared length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Value {
    pub start: usize,
    pub len: u64,
}

/// Why a walk stopped, in words that follow "DICOM".
type Walked<T> = Result<T, String>;

struct Element {
    tag: Tag,
    len: u32,
    /// Explicit VR UN: one of undefined length holds implicit VR (PS3.5 6.2.2).
    unknown: bool,
}

/// The top-level Pixel Data of a whole Part 10 file (`bytes`) whose data
/// set is little endian, explicit VR or implicit; None when it has none.
/// The value's length is as declared: the caller checks it fits.
pub(super) fn pixel_data(bytes: &[u8], explicit_vr: bool) -> Walked<Option<Value>> {
    let mut walk = Walk {
        bytes,
        at: PREAMBLE,
    };
    // The meta group is explicit VR whatever the data set's transfer syntax.
    while walk.group() == Some(0x0002) {
        let e = walk.header(true)?;
        walk.value(&e, true, 0)?;
    }
    while walk.at < bytes.len() {
        let e = walk.header(explicit_vr)?;
        if e.tag == PIXEL_DATA {
            if e.len == UNDEFINED {
                return Err("Pixel Data is encapsulated (compressed)".into());
            }
            let len = u64::from(e.len);
            return Ok(Some(Value {
                start: walk.at,
                len,
            }));
        }
        walk.value(&e, explicit_vr, 0)?;
    }
    Ok(None)
}

struct Walk<'a> {
    bytes: &'a [u8],
    at: usize,
}

fn u16_at(b: &[u8]) -> u16 {
    u16::from_le_bytes([b[0], b[1]])
}

fn u32_at(b: &[u8]) -> u32 {
    u32::from_le_bytes([b[0], b[1], b[2], b[3]])
}

impl Walk<'_> {
    /// The group of the next element, if the file holds one.
    fn group(&self) -> Option<u16> {
        self.bytes.get(self.at..self.at + 2).map(u16_at)
    }

    fn take(&mut self, n: usize) -> Walked<&[u8]> {
        let b = self
            .bytes
            .get(self.at..self.at + n)
            .ok_or_else(|| format!("file ends inside an element header at byte {}", self.at))?;
        self.at += n;
        Ok(b)
    }

    /// Reads one element header; items and delimiters (group FFFE) have
    /// no VR in either encoding.
    fn header(&mut self, explicit: bool) -> Walked<Element> {
        let b = self.take(8)?;
        let tag = (u16_at(&b[0..]), u16_at(&b[2..]));
        let vr = [b[4], b[5]];
        if !explicit || tag.0 == 0xFFFE {
            let len = u32_at(&b[4..]);
            return Ok(Element {
                tag,
                len,
                unknown: false,
            });
        }
        if !LONG_VRS.contains(&&vr) {
            let len = u32::from(u16_at(&b[6..]));
            return Ok(Element {
                tag,
                len,
                unknown: false,
            });
        }
        let len = u32_at(self.take(4)?);
        Ok(Element {
            tag,
            len,
            unknown: &vr == b"UN",
        })
    }

    /// Steps over an element's value: by its length, or item by item.
    fn value(&mut self, e: &Element, explicit: bool, depth: usize) -> Walked<()> {
        if e.len != UNDEFINED {
            let left = self.bytes.len() - self.at;
            if u64::from(e.len) > left as u64 {
                let (g, n) = e.tag;
                return Err(format!(
                    "element ({g:04X},{n:04X}) declares {} bytes, the file holds {left} after it",
                    e.len
                ));
            }
            self.at += e.len as usize;
            return Ok(());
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
                ITEM => self.value(&item, explicit, depth + 1)?,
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

    /// A Part 10 file: preamble, a meta group, then `data`.
    fn file(data: &[u8]) -> Vec<u8> {
        let mut b = vec![0; 128];
        b.extend(b"DICM");
        b.extend(explicit((2, 0x10), b"UI", b"1.2.840.10008.1.2.1\0", None));
        [b, data.to_vec()].concat()
    }

    /// Pixels beginning like a Pixel Data header declaring their own length.
    fn look_alike() -> Vec<u8> {
        explicit(PIXEL_DATA, b"OB", &[7; 6], None)
    }

    fn found(bytes: &[u8], start: usize, len: u64) -> Walked<Option<Value>> {
        assert_eq!(&bytes[start..start + len as usize], &look_alike()[..]);
        Ok(Some(Value { start, len }))
    }

    /// An icon's Pixel Data inside a sequence of undefined length (in an
    /// item of undefined length), a sequence of defined length holding a
    /// look-alike, then the top-level Pixel Data whose pixels are a
    /// look-alike too: the walk lands on the top level's value, 18 bytes.
    #[test]
    fn explicit_vr_steps_over_sequences_and_values() {
        let icon = explicit(PIXEL_DATA, b"OW", &[1, 2], None);
        let defined = implicit(ITEM, &look_alike(), None);
        let data = [
            explicit((0x0008, 0x0060), b"CS", b"CT", None),
            explicit((0x0088, 0x0200), b"SQ", &items(&[icon]), Some(UNDEFINED)),
            explicit((0x0089, 0x0001), b"SQ", &defined, None),
            explicit(PIXEL_DATA, b"OB", &look_alike(), None),
            b"trailing bytes no parser reads".to_vec(),
        ]
        .concat();
        let bytes = file(&data);
        let start = bytes.len() - 30 - 18;
        assert_eq!(pixel_data(&bytes, true), found(&bytes, start, 18));
    }

    /// Implicit VR: no VR bytes, a sequence known only by its undefined
    /// length; an explicit UN of undefined length holds implicit VR.
    #[test]
    fn implicit_vr_and_unknown_sequences() {
        let inner = implicit((0x0028, 0x0010), &[3, 0], None);
        let data = [
            implicit((0x0008, 0x0060), b"MR", None),
            implicit(
                (0x0088, 0x0200),
                &items(std::slice::from_ref(&inner)),
                Some(UNDEFINED),
            ),
            implicit(PIXEL_DATA, &look_alike(), None),
        ]
        .concat();
        let bytes = file(&data);
        let start = bytes.len() - 18;
        assert_eq!(pixel_data(&bytes, false), found(&bytes, start, 18));
        let un = items(&[inner]);
        let data = [
            explicit((0x0009, 0x1001), b"UN", &un, Some(UNDEFINED)),
            explicit(PIXEL_DATA, b"OW", &look_alike(), None),
        ]
        .concat();
        let bytes = file(&data);
        assert_eq!(
            pixel_data(&bytes, true),
            found(&bytes, bytes.len() - 18, 18)
        );
    }

    /// Without a top-level Pixel Data: None (an icon's does not count).
    #[test]
    fn no_pixel_data_is_none() {
        let icon = explicit(PIXEL_DATA, b"OW", &[1, 2], None);
        let data = explicit((0x0088, 0x0200), b"SQ", &items(&[icon]), Some(UNDEFINED));
        assert_eq!(pixel_data(&file(&data), true), Ok(None));
        assert_eq!(pixel_data(&file(&[]), true), Ok(None));
    }

    /// Each way a walk fails is said, never a panic or a long loop.
    #[test]
    fn damage_is_refused() {
        let walk = |data: &[u8]| pixel_data(&file(data), true).unwrap_err();
        let long = explicit((0x0008, 0x0060), b"OB", &[0; 4], Some(1000));
        assert_eq!(
            walk(&long),
            "element (0008,0060) declares 1000 bytes, the file holds 4 after it"
        );
        assert!(walk(&[8, 0, 0x60]).starts_with("file ends inside an element header"));
        let stray = [implicit((0x0008, 0x0060), &[], None), items(&[])].concat();
        let seq = explicit((0x0088, 0x0200), b"SQ", &stray, Some(UNDEFINED));
        assert_eq!(walk(&seq), "sequence holds (0008,0060), not an item");
        let open = explicit((0x0088, 0x0200), b"SQ", &[], Some(UNDEFINED));
        assert!(walk(&open).starts_with("file ends inside"));
        let compressed = explicit(PIXEL_DATA, b"OB", &[], Some(UNDEFINED));
        assert_eq!(walk(&compressed), "Pixel Data is encapsulated (compressed)");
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
            file(&value)
        };
        assert_eq!(pixel_data(&nest(MAX_DEPTH), true), Ok(None));
        let err = pixel_data(&nest(MAX_DEPTH + 1), true).unwrap_err();
        assert_eq!(err, format!("file nests sequences over {MAX_DEPTH} deep"));
    }
}
