//! The meta group, as dicom-rs reads it: explicit VR little endian in every
//! syntax, its length element first, its elements up to the count.

use std::io::{Read, Seek};

use super::{u32_at, Walk, Walked, META_LENGTH, TRANSFER_SYNTAX};

impl<R: Read + Seek> Walk<R> {
    /// The Transfer Syntax UID, without its padding: at most 64 bytes.
    fn text(&mut self, len: u32) -> Walked<String> {
        let mut b = [0; 64];
        let b = b
            .get_mut(..len as usize)
            .ok_or_else(|| format!("Transfer Syntax UID of {len} bytes (a UID has 64 at most)"))?;
        self.source
            .read_exact(b)
            .map_err(|_| "file ends inside its meta group")?;
        self.at += u64::from(len);
        let text = String::from_utf8_lossy(b);
        // Trimmed as the parser trims it before it looks the syntax up.
        let padding = |c: char| c.is_whitespace() || c == '\0';
        Ok(text.trim_end_matches(padding).to_string())
    }

    /// The meta group, explicit VR in every syntax: its length element
    /// (0002,0000) first, then elements while fewer bytes than it counts
    /// were read (the parser's rule: one that straddles the count is read
    /// whole, and the data set starts after it); the Transfer Syntax UID.
    pub(super) fn meta(&mut self) -> Walked<String> {
        let first = self.header(true)?;
        if first.tag != META_LENGTH || first.len != 4 {
            return Err("meta group does not begin with its length, (0002,0000) of 4 bytes".into());
        }
        let count = u64::from(u32_at(&self.take::<4>()?));
        let start = self.at;
        let mut syntax = String::new();
        while self.at - start < count {
            let e = self.header(true)?;
            let (g, n) = e.tag;
            match (g, self.end(&e)?) {
                (0x0002, Some(_)) if e.tag == TRANSFER_SYNTAX => syntax = self.text(e.len)?,
                (0x0002, Some(end)) => self.seek_to(end)?,
                (0x0002, None) => {
                    return Err(format!(
                        "meta group element (0002,{n:04X}) has an undefined length"
                    ))
                }
                _ => return Err(format!("meta group holds ({g:04X},{n:04X})")),
            }
        }
        match syntax.is_empty() {
            true => Err("meta group lacks a Transfer Syntax UID".into()),
            false => Ok(syntax),
        }
    }
}
