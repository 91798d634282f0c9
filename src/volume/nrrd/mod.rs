//! NRRD (teem) reader: attached or detached header, raw or gzip encoding,
//! either byte order, `spacings` or `space directions` in LPS/RAS/LAS (turned
//! to LPS), `space origin`, and 4D vector volumes (a `kinds` axis first or last).

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::Path;

mod header;

use self::header::{geometry, origin_lps, read_header, shape, Header, Shape, MAX_HEADER_BYTES};
use super::decode::{check_compressed_fits, decode_voxels, drain_compressed, GzStream};
use super::limit::admit;
use super::load::{detached, finish, leaves, Data, Decoded, Opened, ReadOptions};
use super::orientation::Placement;
use super::stored::InPlace;
use crate::error::{Error, Result};

pub(crate) fn read(path: &Path, options: &ReadOptions) -> Result<Opened> {
    let h = read_header(path)?;
    let Shape {
        dtype,
        dims,
        components,
        spatial,
    } = shape(path, &h)?;
    let encoding = h
        .fields
        .get("encoding")
        .map(String::as_str)
        .unwrap_or("raw");
    let raw = encoding == "raw";
    let leave = leaves(options, components.count, raw);
    let count = admit(dims, options, path, leave)?;
    let (spacing, directions) = geometry(path, &h, &spatial)?;
    let big_endian = h.fields.get("endian").is_some_and(|e| e == "big");

    let (data_path, base) = match h
        .fields
        .get("data file")
        .or_else(|| h.fields.get("datafile"))
    {
        Some(name) => (detached(path, name, options)?, 0),
        None => (path.to_path_buf(), h.data_offset),
    };
    let skips = Skips::of(path, &h, encoding)?;
    let file = crate::input::open_regular(&data_path)?;
    let file_len = file
        .metadata()
        .map_err(|e| Error::volume(&data_path, crate::output::io_message(&e)))?
        .len();
    let bytes = count * components.count as u64 * dtype.bytes() as u64;
    let mut reader = BufReader::new(file);
    let start = skips.position(&mut reader, &data_path, (base, file_len, bytes), raw)?;
    let origin = origin_lps(path, &h)?;
    let files = vec![path.to_path_buf(), data_path.clone()];
    let decoded = |data| Decoded {
        placement: Placement {
            dims,
            spacing,
            origin,
        },
        directions,
        dtype,
        components: components.count,
        data,
        files,
    };
    if leave {
        let at = InPlace {
            path: data_path,
            start,
            big_endian,
            scale: None,
        };
        return finish(path, decoded(Data::InPlace(at)), options);
    }
    let mut source = decoded_stream(
        reader,
        (path, &data_path),
        encoding,
        (bytes, file_len, start),
        skips.bytes,
    )?;
    let volume_data = decode_voxels(
        &mut source,
        (dtype, big_endian),
        count,
        components,
        options.component,
        &data_path,
    )?;
    if !raw {
        drain_compressed(&mut source, 0, &data_path)?;
    }
    finish(path, decoded(Data::Values(volume_data)), options)
}

/// The voxels' bytes from `reader` (at `start` of a file of `file_len`
/// bytes, `bytes` of them promised) as `encoding` stores them; a gzip
/// stream past its `byte skip` (which counts decoded bytes, as teem's).
fn decoded_stream<'a>(
    reader: BufReader<std::fs::File>,
    (path, data_path): (&Path, &Path),
    encoding: &str,
    (bytes, file_len, start): (u64, u64, u64),
    skip: u64,
) -> Result<Box<dyn Read + 'a>> {
    match encoding {
        "raw" => Ok(Box::new(reader)),
        "gzip" | "gz" => {
            check_compressed_fits(data_path, bytes, file_len.saturating_sub(start))?;
            let mut gz = GzStream::new(reader);
            let skipped = std::io::copy(&mut (&mut gz).take(skip), &mut std::io::sink())
                .map_err(|e| Error::volume(data_path, crate::output::io_message(&e)))?;
            if skipped < skip {
                return Err(Error::volume(
                    data_path,
                    format!("byte skip: {skip} is past the end of the decoded data"),
                ));
            }
            Ok(Box::new(gz))
        }
        other => Err(Error::volume(
            path,
            format!("unsupported NRRD encoding '{other}' (voxray reads raw and gzip)"),
        )),
    }
}

/// Where the data start (the NRRD spec's `line skip` and `byte skip`):
/// after `lines` lines, then `bytes` bytes (of the file for raw data, of the
/// decoded stream for gzip), or, for raw data with `byte skip: -1`, at the
/// end of the file less the data.
struct Skips {
    lines: u64,
    bytes: u64,
    from_end: bool,
}

impl Skips {
    fn of(path: &Path, h: &Header, encoding: &str) -> Result<Skips> {
        let field = |name: &str| h.fields.get(name).map(|v| v.trim());
        let bad = |name: &str, value: &str| {
            Error::volume(
                path,
                format!("NRRD '{name}: {value}' must be a whole number ≥ 0"),
            )
        };
        let lines = match field("line skip").or_else(|| field("lineskip")) {
            Some(v) => v.parse::<u64>().map_err(|_| bad("line skip", v))?,
            None => 0,
        };
        let (bytes, from_end) = match field("byte skip").or_else(|| field("byteskip")) {
            Some("-1") if encoding == "raw" => (0, true),
            Some("-1") => {
                return Err(Error::volume(
                    path,
                    format!("NRRD 'byte skip: -1' is for raw data, not {encoding}"),
                ))
            }
            Some(v) => (v.parse::<u64>().map_err(|_| bad("byte skip", v))?, false),
            None => (0, false),
        };
        Ok(Skips {
            lines,
            bytes,
            from_end,
        })
    }

    /// Moves `reader` (over a file of `len` bytes whose NRRD data start at
    /// `base` before the skips) to the `need` bytes of raw data, or to the
    /// compressed stream; returns that position. Refuses skips past the end.
    fn position(
        &self,
        reader: &mut BufReader<File>,
        path: &Path,
        (base, len, need): (u64, u64, u64),
        raw: bool,
    ) -> Result<u64> {
        let io = |e: std::io::Error| Error::volume(path, crate::output::io_message(&e));
        reader.seek(SeekFrom::Start(base)).map_err(io)?;
        let mut at = base;
        let mut line = Vec::new();
        for n in 0..self.lines {
            line.clear();
            let read = (&mut *reader)
                .take(MAX_HEADER_BYTES)
                .read_until(b'\n', &mut line)
                .map_err(io)?;
            if read == 0 || !line.ends_with(b"\n") {
                return Err(Error::volume(
                    path,
                    format!("line skip: {} but the data end after {n} lines", self.lines),
                ));
            }
            at += read as u64;
        }
        if self.from_end {
            return match len.checked_sub(need).filter(|&start| start >= at) {
                Some(start) => reader.seek(SeekFrom::Start(start)).map_err(io),
                None => Err(Error::volume(
                    path,
                    format!("{len} bytes cannot end in {need} bytes of data after {at} bytes"),
                )),
            };
        }
        if !raw {
            return Ok(at); // the byte skip counts decoded bytes
        }
        let start = at.saturating_add(self.bytes);
        if start.saturating_add(need) > len {
            return Err(Error::volume(
                path,
                format!(
                    "{len} bytes, but the data need {need} after {at} header bytes and a byte skip of {}",
                    self.bytes
                ),
            ));
        }
        reader.seek(SeekFrom::Start(start)).map_err(io)
    }
}
