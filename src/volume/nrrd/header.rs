//! The NRRD header: its fields, and what they say of the grid (type,
//! sizes, a vector axis, spacing and directions, the origin in LPS).

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use super::super::decode::Components;
use super::super::load::Directions;
use super::super::raw::DType;
use super::super::{dims_from, triple};
use crate::error::{Error, Result};

/// Headers longer than this are not NRRD headers.
pub(super) const MAX_HEADER_BYTES: u64 = 1 << 20;

pub(super) struct Header {
    pub fields: HashMap<String, String>,
    /// Byte offset of the data in the header's own file.
    pub data_offset: u64,
}

pub(super) fn read_header(path: &Path) -> Result<Header> {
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

pub(super) fn numbers(path: &Path, field: &str, text: &str) -> Result<Vec<f64>> {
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
pub(super) fn geometry(
    path: &Path,
    h: &Header,
    spatial: &[usize],
) -> Result<([f64; 3], Option<Directions>)> {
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

/// What a header says of the voxels: their type, the grid, the components
/// (a vector axis, if any) and which axes are spatial.
pub(super) struct Shape {
    pub dtype: DType,
    pub dims: [u32; 3],
    pub components: Components,
    pub spatial: Vec<usize>,
}

pub(super) fn shape(path: &Path, h: &Header) -> Result<Shape> {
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
    let component_axis = component_axis(path, h, dimension)?;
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
    Ok(Shape {
        dtype,
        dims,
        components,
        spatial,
    })
}

/// `space origin` in LPS (it is given in the file's space).
pub(super) fn origin_lps(path: &Path, h: &Header) -> Result<[f64; 3]> {
    let origin = match h.fields.get("space origin") {
        Some(text) => triple(&numbers(path, "space origin", text)?)
            .ok_or_else(|| Error::volume(path, "NRRD 'space origin' needs 3 values"))?,
        None => [0.0; 3],
    };
    let signs = h
        .fields
        .get("space")
        .and_then(|s| to_lps(s))
        .unwrap_or([1.0; 3]);
    Ok([0, 1, 2].map(|w| origin[w] * signs[w]))
}
