//! Raw voxel arrays: element types, byte order, and decoding to f32.

use std::io::Read;
use std::path::Path;

use super::decode::{decode_voxels, Components};
use super::limit::admit;
use super::load::{detached, finish, leaves, Data, Decoded, Opened, ReadOptions};
use super::orientation::Placement;
use super::stored::InPlace;
use super::voxel_count;
use crate::error::{Error, Result};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DType {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    F32,
    F64,
}

impl DType {
    pub fn bytes(self) -> usize {
        match self {
            DType::U8 | DType::I8 => 1,
            DType::U16 | DType::I16 => 2,
            DType::U32 | DType::I32 | DType::F32 => 4,
            DType::F64 => 8,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            DType::U8 => "u8",
            DType::I8 => "i8",
            DType::U16 => "u16",
            DType::I16 => "i16",
            DType::U32 => "u32",
            DType::I32 => "i32",
            DType::F32 => "f32",
            DType::F64 => "f64",
        }
    }

    /// Parses voxray's names (`u8`…`f64`) and the common long ones (`uint8`, `float32`, `short`…).
    pub fn parse(name: &str) -> Option<DType> {
        Some(match name.trim().to_lowercase().as_str() {
            "u8" | "uint8" | "uchar" | "unsigned char" | "uint8_t" => DType::U8,
            "i8" | "int8" | "signed char" | "int8_t" | "char" => DType::I8,
            "u16" | "uint16" | "ushort" | "unsigned short" | "unsigned short int" | "uint16_t" => {
                DType::U16
            }
            "i16" | "int16" | "short" | "short int" | "signed short" | "signed short int"
            | "int16_t" => DType::I16,
            "u32" | "uint32" | "uint" | "unsigned int" | "uint32_t" => DType::U32,
            "i32" | "int32" | "int" | "signed int" | "int32_t" => DType::I32,
            "f32" | "float32" | "float" => DType::F32,
            "f64" | "float64" | "double" => DType::F64,
            _ => return None,
        })
    }

    /// Decodes `bytes` (a whole number of elements) to f32 values.
    pub fn decode(self, bytes: &[u8], big_endian: bool, out: &mut Vec<f32>) {
        macro_rules! each {
            ($t:ty, $n:expr) => {
                out.extend(bytes.chunks_exact($n).map(|c| {
                    let a: [u8; $n] = c.try_into().unwrap_or([0; $n]);
                    (if big_endian {
                        <$t>::from_be_bytes(a)
                    } else {
                        <$t>::from_le_bytes(a)
                    }) as f32
                }))
            };
        }
        match self {
            DType::U8 => out.extend(bytes.iter().map(|&b| b as f32)),
            DType::I8 => out.extend(bytes.iter().map(|&b| b as i8 as f32)),
            DType::U16 => each!(u16, 2),
            DType::I16 => each!(i16, 2),
            DType::U32 => each!(u32, 4),
            DType::I32 => each!(i32, 4),
            DType::F32 => each!(f32, 4),
            DType::F64 => each!(f64, 8),
        }
    }
}

/// How a headerless file is laid out (the `--dims/--dtype/...` flags).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawLayout {
    pub dims: [u32; 3],
    pub dtype: DType,
    pub spacing: [f64; 3],
    pub header_bytes: u64,
    pub big_endian: bool,
    /// Values per voxel, interleaved (a vector volume has more than one).
    pub components: u32,
}

impl RawLayout {
    /// Bytes of voxel data the layout implies.
    pub fn data_bytes(&self) -> Result<u64> {
        let n = voxel_count(self.dims)?;
        n.checked_mul(self.dtype.bytes() as u64)
            .ok_or_else(|| Error::InvalidVolume(format!("dims {:?} overflow", self.dims)))
    }
}

pub(crate) fn read(path: &Path, layout: &RawLayout, options: &ReadOptions) -> Result<Opened> {
    let leave = leaves(options, layout.components, true);
    let voxels = admit(layout.dims, options, path, leave)?;
    check_size(path, layout)?;
    let components = layout.components;
    let placement = Placement {
        dims: layout.dims,
        spacing: layout.spacing,
        origin: [0.0; 3],
    };
    let at = InPlace {
        path: path.to_path_buf(),
        start: layout.header_bytes,
        big_endian: layout.big_endian,
        scale: None,
    };
    let decoded = |data| Decoded {
        placement,
        directions: None,
        dtype: layout.dtype,
        components,
        data,
        files: vec![path.to_path_buf()],
    };
    if leave {
        return finish(path, decoded(Data::InPlace(at)), options);
    }
    let file = crate::input::open_regular(path)?;
    let mut reader = std::io::BufReader::new(file);
    std::io::copy(
        &mut (&mut reader).take(layout.header_bytes),
        &mut std::io::sink(),
    )
    .map_err(|e| Error::volume(path, crate::output::io_message(&e)))?;
    let data = decode_voxels(
        &mut reader,
        (layout.dtype, layout.big_endian),
        voxels,
        Components {
            count: components,
            planar: false,
        },
        options.component,
        path,
    )?;
    finish(path, decoded(Data::Values(data)), options)
}

/// Refuses a component count outside 1–64 and a file whose size is not the
/// header bytes and the voxels' exactly.
fn check_size(path: &Path, layout: &RawLayout) -> Result<()> {
    if layout.components == 0 || layout.components > 64 {
        return Err(Error::volume(
            path,
            format!(
                "components {}: a voxel has 1 to 64 values",
                layout.components
            ),
        ));
    }
    let components = layout.components;
    let wanted = layout
        .data_bytes()?
        .checked_mul(components as u64)
        .ok_or_else(|| Error::volume(path, "dims × components overflow"))?;
    let size = std::fs::metadata(path)
        .map_err(|e| Error::volume(path, crate::output::io_message(&e)))?
        .len();
    let expected = wanted.checked_add(layout.header_bytes).ok_or_else(|| {
        Error::volume(
            path,
            format!("header bytes {} lie past any file", layout.header_bytes),
        )
    })?;
    if size != expected {
        return Err(Error::volume(
            path,
            format!(
                "file has {size} bytes, but dims {:?} × {components} × {} ({} bytes each) + {} header bytes need {expected}",
                layout.dims,
                layout.dtype.name(),
                layout.dtype.bytes(),
                layout.header_bytes
            ),
        ));
    }
    Ok(())
}

/// A raw file described by a JSON sidecar (`dims_xyz`, `dtype`,
/// `spacing_xyz`, `byte_order`, `components`, `raw_file`), the kind that
/// sits beside the volumes in `../shared/data`.
pub(crate) fn read_sidecar(path: &Path, options: &ReadOptions) -> Result<Opened> {
    #[derive(serde::Deserialize)]
    struct Sidecar {
        raw_file: String,
        dims_xyz: [u32; 3],
        dtype: String,
        /// null where the spacing is unknown (1 is assumed, with a warning).
        #[serde(default = "unit_spacing")]
        spacing_xyz: [Option<f64>; 3],
        #[serde(default)]
        byte_order: Option<String>,
        #[serde(default)]
        components: Option<u32>,
        #[serde(default)]
        header_bytes: u64,
    }
    fn unit_spacing() -> [Option<f64>; 3] {
        [Some(1.0); 3]
    }
    let text = crate::input::read_text(path, 1 << 20)?;
    // Errors name the field: "dims_xyz[1]: invalid type: null, expected u32".
    let meta: Sidecar = serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(
        &text,
    ))
    .map_err(|e| {
        Error::volume(
            path,
            format!("not a raw-volume sidecar: {}: {}", e.path(), e.inner()),
        )
    })?;
    let unknown: Vec<String> = (0..3)
        .filter(|&a| meta.spacing_xyz[a].is_none())
        .map(|a| format!("spacing_xyz[{a}]"))
        .collect();
    let dtype = DType::parse(&meta.dtype)
        .ok_or_else(|| Error::volume(path, format!("unknown dtype '{}'", meta.dtype)))?;
    let big_endian = match meta.byte_order.as_deref() {
        None | Some("little") => false,
        Some("big") => true,
        Some(other) => {
            return Err(Error::volume(
                path,
                format!("byte_order '{other}' (expected little or big)"),
            ))
        }
    };
    let raw = detached(path, &meta.raw_file, options)?;
    if !raw.is_file() {
        return Err(Error::volume(
            path,
            format!("the sidecar's raw_file {} is not there", raw.display()),
        ));
    }
    let layout = RawLayout {
        dims: meta.dims_xyz,
        dtype,
        spacing: meta.spacing_xyz.map(|s| s.unwrap_or(1.0)),
        header_bytes: meta.header_bytes,
        big_endian,
        components: meta.components.unwrap_or(1),
    };
    let mut volume = read(&raw, &layout, options)?;
    let (files, warnings) = volume.notes_mut();
    files.insert(0, path.to_path_buf());
    if !unknown.is_empty() {
        warnings.push(format!(
            "{}: {} null (unknown); assuming 1",
            path.display(),
            unknown.join(", ")
        ));
    }
    Ok(volume)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every name a header or sidecar may use, voxray's and the long ones.
    #[test]
    fn dtype_names_and_aliases() {
        let cases = [
            (
                DType::U8,
                &["u8", "uint8", "uchar", "unsigned char", "uint8_t"][..],
            ),
            (
                DType::U16,
                &["u16", "uint16", "ushort", "unsigned short", "uint16_t"],
            ),
            (
                DType::U32,
                &["u32", "uint32", "uint", "unsigned int", "uint32_t"],
            ),
            (DType::I8, &["i8", "int8", "signed char", "int8_t", "char"]),
            (
                DType::I16,
                &[
                    "i16",
                    "int16",
                    "short",
                    "short int",
                    "signed short",
                    "int16_t",
                ],
            ),
            (
                DType::I32,
                &["i32", "int32", "int", "signed int", "int32_t"],
            ),
            (DType::F32, &["f32", "float32", "float"]),
            (DType::F64, &["f64", "float64", "double"]),
        ];
        for (dtype, names) in cases {
            for name in names {
                assert_eq!(DType::parse(name), Some(dtype), "{name}");
            }
            assert_eq!(DType::parse(dtype.name()), Some(dtype));
        }
        assert_eq!(DType::parse("u31"), None);
    }
}
