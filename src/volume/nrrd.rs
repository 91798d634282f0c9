//! NRRD (teem) reader: attached or detached header, raw or gzip encoding,
//! either byte order, `spacings` or `space directions` in LPS/RAS/LAS (turned
//! to LPS), `space origin`, and 4D vector volumes (a `kinds` axis first or last).

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use super::decode::{check_compressed_fits, decode_voxels, drain_compressed, Components, GzStream};
use super::limit::admit;
use super::load::{detached, finish, leaves, Data, Decoded, Directions, Opened, ReadOptions};
use super::orientation::Placement;
use super::raw::DType;
use super::stored::InPlace;
use super::{dims_from, triple};
use crate::error::{Error, Result};

/// Headers longer than this are not NRRD headers.
const MAX_HEADER_BYTES: u64 = 1 << 20;

struct Header {
    fields: HashMap<String, String>,
    /// Byte offset of the data in the header's own file.
    data_offset: u64,
}

fn read_header(path: &Path) -> Result<Header> {
    let file = crate::input::open_regular(path)?;
    let mut reader = BufReader::new(file);
    let mut line = String::new();
    let mut offset = 0u64;
    let mut fields = HashMap::new();
    let mut first = true;
    loop {
        line.clear();
        let n = (&mut reader)
            .take(MAX_HEADER_BYTES)
            .read_line(&mut line)
            .map_err(|e| Error::volume(path, format!("unreadable NRRD header: {e}")))?;
        offset += n as u64;
        if offset > MAX_HEADER_BYTES {
            return Err(Error::volume(path, "NRRD header longer than 1 MiB"));
        }
        let text = line.trim_end_matches(['\n', '\r']);
        if first {
            if !text.starts_with("NRRD000") {
                return Err(Error::volume(path, "not a NRRD file (no NRRD000x magic)"));
            }
            first = false;
            continue;
        }
        if n == 0 || text.is_empty() {
            break;
        }
        if text.starts_with('#') {
            continue;
        }
        if let Some((key, value)) = text.split_once(": ") {
            fields.insert(key.trim().to_lowercase(), value.trim().to_string());
        } else if text.contains(":=") {
            continue; // key/value pairs: metadata voxray does not use
        } else {
            return Err(Error::volume(
                path,
                format!("bad NRRD header line '{text}'"),
            ));
        }
    }
    Ok(Header {
        fields,
        data_offset: offset,
    })
}

fn numbers(path: &Path, field: &str, text: &str) -> Result<Vec<f64>> {
    text.split(|c: char| c.is_whitespace() || c == ',' || c == '(' || c == ')')
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| Error::volume(path, format!("NRRD field '{field}': bad number '{t}'")))
        })
        .collect()
}

/// Signs that take a NRRD `space` to LPS, or None for a non-anatomical frame.
fn to_lps(space: &str) -> Option<[f64; 3]> {
    Some(match space.to_lowercase().as_str() {
        "left-posterior-superior" | "lps" | "left-posterior-superior-time" | "lpst" => {
            [1.0, 1.0, 1.0]
        }
        "right-anterior-superior" | "ras" | "right-anterior-superior-time" | "rast" => {
            [-1.0, -1.0, 1.0]
        }
        "left-anterior-superior" | "las" | "left-anterior-superior-time" | "last" => {
            [1.0, -1.0, 1.0]
        }
        _ => return None,
    })
}

/// Spacing of the three spatial axes (`spatial` are their indices among
/// the file's axes) from `spacings`, or from `space directions` with the
/// directions in LPS.
fn geometry(path: &Path, h: &Header, spatial: &[usize]) -> Result<([f64; 3], Option<Directions>)> {
    if let Some(text) = h.fields.get("space directions") {
        let vectors: Vec<&str> = text.split_whitespace().collect();
        let mut directions = [[0.0; 3]; 3];
        let mut spacing = [1.0; 3];
        for (out, &axis) in spatial.iter().enumerate() {
            let v = vectors.get(axis).filter(|v| **v != "none").ok_or_else(|| {
                Error::volume(path, "NRRD 'space directions' lacks a spatial axis' vector")
            })?;
            let d = triple(&numbers(path, "space directions", v)?)
                .ok_or_else(|| Error::volume(path, "NRRD 'space directions' needs 3-vectors"))?;
            let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(len.is_finite() && len > 0.0) {
                return Err(Error::volume(
                    path,
                    format!("NRRD space direction {d:?} has no length"),
                ));
            }
            spacing[out] = len;
            directions[out] = d.map(|x| x / len);
        }
        let space = h.fields.get("space").map(String::as_str).unwrap_or("");
        let signs = to_lps(space);
        if let Some(signs) = signs {
            for d in &mut directions {
                for w in 0..3 {
                    d[w] *= signs[w];
                }
            }
        }
        return Ok((spacing, Some((directions, signs.is_some()))));
    }
    if let Some(text) = h.fields.get("spacings") {
        let v = numbers(path, "spacings", text)?;
        let picked: Option<Vec<f64>> = spatial.iter().map(|&a| v.get(a).map(|s| s.abs())).collect();
        return match picked.as_deref().and_then(triple) {
            Some(s) => Ok((s, None)),
            None => Err(Error::volume(
                path,
                "NRRD 'spacings' needs a value per axis",
            )),
        };
    }
    Ok(([1.0; 3], None))
}

/// Which of a 3D or 4D file's axes hold components: none, the first
/// (interleaved) or the last (planar), from `kinds` or, lacking it, the
/// `space directions` entry that is `none`.
fn component_axis(path: &Path, h: &Header, dimension: usize) -> Result<Option<usize>> {
    if dimension == 3 {
        return Ok(None);
    }
    let spatial_kinds = ["domain", "space", "time"];
    let is_component = |axis: usize| -> Option<bool> {
        if let Some(kinds) = h.fields.get("kinds") {
            let k = kinds.split_whitespace().nth(axis)?.to_lowercase();
            return Some(!spatial_kinds.contains(&k.as_str()) && k != "???" && k != "none");
        }
        let dirs = h.fields.get("space directions")?;
        Some(dirs.split_whitespace().nth(axis)? == "none")
    };
    match (is_component(0), is_component(dimension - 1)) {
        (Some(true), _) => Ok(Some(0)),
        (_, Some(true)) => Ok(Some(dimension - 1)),
        (None, None) => Ok(Some(0)),
        _ => Err(Error::volume(
            path,
            "4D NRRD without a vector axis (kinds) first or last: voxray reads 3D volumes and vector volumes",
        )),
    }
}

pub(crate) fn read(path: &Path, options: &ReadOptions) -> Result<Opened> {
    let h = read_header(path)?;
    let get = |k: &str| {
        h.fields
            .get(k)
            .ok_or_else(|| Error::volume(path, format!("NRRD header lacks '{k}'")))
    };
    let dtype = DType::parse(get("type")?).ok_or_else(|| {
        Error::volume(
            path,
            format!("unsupported NRRD type '{}'", h.fields["type"]),
        )
    })?;
    let dimension: usize = get("dimension")?
        .parse()
        .map_err(|_| Error::volume(path, "bad NRRD 'dimension'"))?;
    if !(3..=4).contains(&dimension) {
        return Err(Error::volume(
            path,
            format!("NRRD dimension {dimension}: voxray reads 3D volumes and 4D vector volumes"),
        ));
    }
    let sizes = numbers(path, "sizes", get("sizes")?)?;
    if sizes.len() != dimension {
        return Err(Error::volume(
            path,
            format!(
                "NRRD sizes '{}' has not {dimension} values",
                h.fields["sizes"]
            ),
        ));
    }
    let component_axis = component_axis(path, &h, dimension)?;
    let spatial: Vec<usize> = (0..dimension)
        .filter(|&a| Some(a) != component_axis)
        .collect();
    let spatial_sizes: Vec<f64> = spatial.iter().map(|&a| sizes[a]).collect();
    let dims = dims_from(&spatial_sizes)
        .ok_or_else(|| Error::volume(path, format!("bad NRRD sizes '{}'", h.fields["sizes"])))?;
    let components = match component_axis {
        Some(a) => Components {
            count: dims_from(&[sizes[a], 1.0, 1.0])
                .map(|d| d[0])
                .filter(|&c| c <= 64)
                .ok_or_else(|| {
                    Error::volume(
                        path,
                        format!("NRRD vector axis of size {} (at most 64)", sizes[a]),
                    )
                })?,
            planar: a != 0,
        },
        None => Components::SCALAR,
    };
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
    let origin = match h.fields.get("space origin") {
        Some(text) => triple(&numbers(path, "space origin", text)?)
            .ok_or_else(|| Error::volume(path, "NRRD 'space origin' needs 3 values"))?,
        None => [0.0; 3],
    };
    // The origin is in the file's space: to LPS with the axes.
    let signs = h
        .fields
        .get("space")
        .and_then(|s| to_lps(s))
        .unwrap_or([1.0; 3]);
    let files = vec![path.to_path_buf(), data_path.clone()];
    let decoded = |data| Decoded {
        placement: Placement {
            dims,
            spacing,
            origin: [0, 1, 2].map(|w| origin[w] * signs[w]),
        },
        directions,
        dtype,
        components: components.count,
        data,
        files,
    };
    let at = InPlace {
        path: data_path.clone(),
        start,
        big_endian,
        scale: None,
    };
    if leave {
        return finish(path, decoded(Data::InPlace(at)), options);
    }
    let mut source: Box<dyn Read + '_> = match encoding {
        "raw" => Box::new(reader),
        "gzip" | "gz" => {
            check_compressed_fits(&data_path, bytes, file_len.saturating_sub(start))?;
            let mut gz = GzStream::new(reader);
            // A compressed file's byte skip counts decoded bytes (teem).
            let skipped = std::io::copy(&mut (&mut gz).take(skips.bytes), &mut std::io::sink())
                .map_err(|e| Error::volume(&data_path, crate::output::io_message(&e)))?;
            if skipped < skips.bytes {
                return Err(Error::volume(
                    &data_path,
                    format!(
                        "byte skip: {} is past the end of the decoded data",
                        skips.bytes
                    ),
                ));
            }
            Box::new(gz)
        }
        other => {
            return Err(Error::volume(
                path,
                format!("unsupported NRRD encoding '{other}' (voxray reads raw and gzip)"),
            ))
        }
    };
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
