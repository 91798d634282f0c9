//! MetaImage (ITK): `.mha` with the data after the header, or `.mhd` naming
//! a data file; raw or zlib-compressed (`CompressedData = True`); interleaved
//! channels (`ElementNumberOfChannels`); `TransformMatrix` in LPS.

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use flate2::read::ZlibDecoder;

use super::decode::{check_compressed_fits, decode_voxels, drain_compressed, Components};
use super::limit::admit;
use super::load::{detached, finish_values, Data, Decoded, ReadOptions};
use super::orientation::Placement;
use super::raw::DType;
use super::{dims_from, triple, Volume};
use crate::error::{Error, Result};

fn dtype(name: &str) -> Option<DType> {
    Some(match name {
        "MET_UCHAR" => DType::U8,
        "MET_CHAR" => DType::I8,
        "MET_USHORT" => DType::U16,
        "MET_SHORT" => DType::I16,
        "MET_UINT" => DType::U32,
        "MET_INT" => DType::I32,
        "MET_FLOAT" => DType::F32,
        "MET_DOUBLE" => DType::F64,
        _ => return None,
    })
}

fn numbers(path: &Path, key: &str, text: &str) -> Result<Vec<f64>> {
    text.split_whitespace()
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| Error::volume(path, format!("MetaImage {key}: bad number '{t}'")))
        })
        .collect()
}

pub(crate) fn read(path: &Path, options: &ReadOptions) -> Result<Volume> {
    let file = crate::input::open_regular(path)?;
    let mut reader = BufReader::new(file);
    let mut fields = HashMap::new();
    let mut line = String::new();
    loop {
        line.clear();
        let n = (&mut reader)
            .take(1 << 16)
            .read_line(&mut line)
            .map_err(|e| Error::volume(path, format!("unreadable MetaImage header: {e}")))?;
        if n == 0 {
            break;
        }
        let Some((key, value)) = line.split_once('=') else {
            return Err(Error::volume(
                path,
                format!("bad MetaImage header line '{}'", line.trim()),
            ));
        };
        let key = key.trim().to_string();
        let last = key == "ElementDataFile";
        fields.insert(key, value.trim().to_string());
        if last {
            break; // the data (LOCAL) or nothing follows
        }
        if fields.len() > 200 {
            return Err(Error::volume(
                path,
                "MetaImage header has no ElementDataFile",
            ));
        }
    }
    let get = |k: &str| {
        fields
            .get(k)
            .ok_or_else(|| Error::volume(path, format!("MetaImage header lacks '{k}'")))
    };
    let ndims = get("NDims")?;
    if ndims != "3" {
        return Err(Error::volume(
            path,
            format!("MetaImage NDims = {ndims}: voxray reads 3D volumes"),
        ));
    }
    let channels = match fields.get("ElementNumberOfChannels") {
        None => 1,
        Some(c) => c
            .parse::<u32>()
            .ok()
            .filter(|c| (1..=64).contains(c))
            .ok_or_else(|| {
                Error::volume(
                    path,
                    format!("MetaImage ElementNumberOfChannels = {c} (1..64)"),
                )
            })?,
    };
    let components = Components {
        count: channels,
        planar: false,
    };
    let sizes = numbers(path, "DimSize", get("DimSize")?)?;
    let dims = dims_from(&sizes)
        .ok_or_else(|| Error::volume(path, "MetaImage DimSize needs 3 whole positive numbers"))?;
    let count = admit(dims, options, path, false)?;
    let type_name = get("ElementType")?;
    let dtype = dtype(type_name).ok_or_else(|| {
        Error::volume(
            path,
            format!("unsupported MetaImage ElementType {type_name}"),
        )
    })?;
    let spacing = match fields
        .get("ElementSpacing")
        .or_else(|| fields.get("ElementSize"))
    {
        Some(s) => {
            let v = numbers(path, "ElementSpacing", s)?;
            if v.len() != 3 {
                return Err(Error::volume(
                    path,
                    "MetaImage ElementSpacing needs 3 values",
                ));
            }
            [v[0].abs(), v[1].abs(), v[2].abs()]
        }
        None => [1.0; 3],
    };
    // MetaIO's booleans: true from a first letter T, t or 1; false from F,
    // f or 0 (or the field's absence).
    let flag = |k: &str| match fields.get(k).map(|v| v.as_bytes().first()) {
        None | Some(Some(b'F' | b'f' | b'0')) => Ok(false),
        Some(Some(b'T' | b't' | b'1')) => Ok(true),
        Some(_) => Err(Error::volume(
            path,
            format!("MetaImage {k} '{}' must be True or False", fields[k]),
        )),
    };
    let big_endian = flag("BinaryDataByteOrderMSB")? || flag("ElementByteOrderMSB")?;
    let compressed = flag("CompressedData")?;
    let data_file = get("ElementDataFile")?.clone();
    let need = count * channels as u64 * dtype.bytes() as u64;
    let io = |p: &Path, e: std::io::Error| Error::volume(p, crate::output::io_message(&e));
    let (mut data, data_path, base) = if data_file == "LOCAL" {
        let at = reader.stream_position().map_err(|e| io(path, e))?;
        (reader, path.to_path_buf(), at)
    } else {
        let data_path = detached(path, &data_file, options)?;
        let f = crate::input::open_regular(&data_path)?;
        (BufReader::new(f), data_path, 0)
    };
    let len = data
        .get_ref()
        .metadata()
        .map_err(|e| io(&data_path, e))?
        .len();
    let start = data_start(path, &fields, compressed, (base, len, need))?;
    data.seek(SeekFrom::Start(start))
        .map_err(|e| io(&data_path, e))?;
    let mut source: Box<dyn Read> = if compressed {
        check_compressed_fits(path, need, len - start)?;
        Box::new(ZlibDecoder::new(data))
    } else if start + need > len {
        return Err(Error::volume(
            &data_path,
            format!(
                "data ends early: {} bytes after the header, DimSize {dims:?} × {channels} of {type_name} needs {need}",
                len - start
            ),
        ));
    } else {
        Box::new(data)
    };
    let data = decode_voxels(
        &mut source,
        (dtype, big_endian),
        count,
        components,
        options.component,
        path,
    )?;
    if compressed {
        drain_compressed(&mut source, 0, path)?;
    }
    let origin = match ["Offset", "Origin", "Position"]
        .iter()
        .find_map(|k| fields.get(*k))
    {
        Some(text) => triple(&numbers(path, "Offset", text)?)
            .ok_or_else(|| Error::volume(path, "MetaImage Offset needs 3 values"))?,
        None => [0.0; 3],
    };
    // TransformMatrix lists each index axis' direction in turn, in ITK's LPS.
    let directions = match ["TransformMatrix", "Rotation", "Orientation"]
        .iter()
        .find_map(|k| fields.get(*k))
    {
        Some(text) => {
            let m = numbers(path, "TransformMatrix", text)?;
            if m.len() != 9 {
                return Err(Error::volume(
                    path,
                    "MetaImage TransformMatrix needs 9 values",
                ));
            }
            Some((
                [[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]],
                true,
            ))
        }
        None => None,
    };
    let decoded = Decoded {
        placement: Placement {
            dims,
            spacing,
            origin,
        },
        directions,
        dtype,
        components: channels,
        data: Data::Values(data),
        files: vec![path.to_path_buf(), data_path.to_path_buf()],
    };
    finish_values(path, decoded, options)
}

/// Where the data start in a file of `len` bytes whose data would follow
/// `base` (the header's end, or 0 in a data file of their own): with
/// `HeaderSize = N`, N bytes from the start of that file (as ITK seeks; for
/// LOCAL data N cannot lie inside the header), with `HeaderSize = -1`
/// (uncompressed) the last `need` bytes of the file.
fn data_start(
    path: &Path,
    fields: &HashMap<String, String>,
    compressed: bool,
    (base, len, need): (u64, u64, u64),
) -> Result<u64> {
    let Some(text) = fields.get("HeaderSize") else {
        return Ok(base);
    };
    let start = match text.trim().parse::<i64>() {
        Ok(-1) if !compressed => len.checked_sub(need).filter(|&s| s >= base),
        // MetaIO skips only for a positive HeaderSize: 0 is "right after".
        Ok(0) => Some(base),
        Ok(n) if n >= 0 && (n as u64) < base => {
            return Err(Error::volume(
                path,
                format!("MetaImage HeaderSize = {n} lies inside the {base}-byte header"),
            ))
        }
        Ok(n) if n >= 0 => Some(n as u64).filter(|&s| s <= len),
        _ => {
            return Err(Error::volume(
                path,
                format!("MetaImage HeaderSize = {text}: a whole number ≥ 0, or -1 (uncompressed)"),
            ))
        }
    };
    start.ok_or_else(|| {
        Error::volume(
            path,
            format!("MetaImage HeaderSize = {text} lies past the end of the {len}-byte data"),
        )
    })
}
