//! NRRD (teem) reader: attached or detached header, raw or gzip encoding,
//! either byte order, `spacings` or axis-aligned `space directions`.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use flate2::read::GzDecoder;

use super::raw::{check_compressed_fits, decode_stream, DType};
use super::{dims_from, from_file, triple, voxel_count, Volume};
use crate::error::{Error, Result};

/// Headers longer than this are not NRRD headers.
const MAX_HEADER_BYTES: u64 = 1 << 20;

struct Header {
    fields: HashMap<String, String>,
    /// Byte offset of the data in the header's own file.
    data_offset: u64,
}

fn read_header(path: &Path) -> Result<Header> {
    let file = File::open(path).map_err(|e| Error::volume(path, e.to_string()))?;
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

/// Spacing from `spacings`, or from axis-aligned `space directions`.
fn spacing(path: &Path, h: &Header) -> Result<[f64; 3]> {
    if let Some(s) = h.fields.get("spacings") {
        let v = numbers(path, "spacings", s)?;
        if v.len() == 3 {
            return Ok([v[0].abs(), v[1].abs(), v[2].abs()]);
        }
        return Err(Error::volume(path, "NRRD 'spacings' needs 3 values"));
    }
    if let Some(s) = h.fields.get("space directions") {
        let vectors: Vec<&str> = s.split_whitespace().filter(|t| *t != "none").collect();
        let joined = vectors.join(" ");
        let v = numbers(path, "space directions", &joined)?;
        if v.len() != 9 {
            return Err(Error::volume(
                path,
                "NRRD 'space directions' needs three 3-vectors",
            ));
        }
        let mut out = [0.0; 3];
        for axis in 0..3 {
            let d = &v[axis * 3..axis * 3 + 3];
            let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
            let largest = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if largest < len * (1.0 - 1e-6) {
                return Err(Error::volume(
                    path,
                    "NRRD 'space directions' are oblique; voxray renders axis-aligned grids only",
                ));
            }
            out[axis] = len;
        }
        return Ok(out);
    }
    Ok([1.0; 3])
}

pub(crate) fn read(path: &Path) -> Result<Volume> {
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
    if dimension != 3 {
        return Err(Error::volume(
            path,
            format!("NRRD dimension {dimension}: voxray reads 3D scalar volumes"),
        ));
    }
    let sizes = numbers(path, "sizes", get("sizes")?)?;
    let dims = dims_from(&sizes)
        .ok_or_else(|| Error::volume(path, format!("bad NRRD sizes '{}'", h.fields["sizes"])))?;
    let count = voxel_count(dims).map_err(|e| Error::volume(path, e.to_string()))?;
    let spacing = spacing(path, &h)?;
    let big_endian = h.fields.get("endian").is_some_and(|e| e == "big");
    let encoding = h
        .fields
        .get("encoding")
        .map(String::as_str)
        .unwrap_or("raw");

    let (data_path, skip): (PathBuf, u64) = match h
        .fields
        .get("data file")
        .or_else(|| h.fields.get("datafile"))
    {
        Some(name) => (
            path.parent().unwrap_or(Path::new(".")).join(name),
            h.fields
                .get("byte skip")
                .and_then(|s| s.parse().ok())
                .unwrap_or(0),
        ),
        None => (path.to_path_buf(), h.data_offset),
    };
    let file = File::open(&data_path).map_err(|e| Error::volume(&data_path, e.to_string()))?;
    let file_len = file
        .metadata()
        .map_err(|e| Error::volume(&data_path, e.to_string()))?
        .len();
    let bytes = count * dtype.bytes() as u64;
    let mut reader = BufReader::new(file);
    let volume_data = match encoding {
        "raw" => {
            if file_len < skip + bytes {
                return Err(Error::volume(
                    &data_path,
                    format!(
                        "{file_len} bytes, but sizes {dims:?} of {} need {bytes} after {skip} header bytes",
                        dtype.name()
                    ),
                ));
            }
            std::io::copy(&mut (&mut reader).take(skip), &mut std::io::sink())
                .map_err(|e| Error::volume(&data_path, e.to_string()))?;
            decode_stream(&mut reader, dtype, big_endian, count, &data_path)?
        }
        "gzip" | "gz" => {
            check_compressed_fits(&data_path, bytes, file_len.saturating_sub(skip))?;
            std::io::copy(&mut (&mut reader).take(skip), &mut std::io::sink())
                .map_err(|e| Error::volume(&data_path, e.to_string()))?;
            let mut gz = GzDecoder::new(reader);
            decode_stream(&mut gz, dtype, big_endian, count, &data_path)?
        }
        other => {
            return Err(Error::volume(
                path,
                format!("unsupported NRRD encoding '{other}' (voxray reads raw and gzip)"),
            ))
        }
    };
    let origin = match h.fields.get("space origin") {
        Some(text) => triple(&numbers(path, "space origin", text)?)
            .ok_or_else(|| Error::volume(path, "NRRD 'space origin' needs 3 values"))?,
        None => [0.0; 3],
    };
    from_file(path, (dims, spacing, origin), dtype, volume_data)
}
