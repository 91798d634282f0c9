//! What a DICOM file says before its pixels, read with dicom-rs up to the
//! Pixel Data element and checked: every field voxray uses is present and
//! sane, or refused naming the field and its value, or (where a default is
//! customary) assumed with a warning that names the value.

use std::io::{BufReader, Read as _, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use dicom_dictionary_std::tags;
use dicom_object::file::ReadPreamble;
use dicom_object::mem::{InMemDicomObject, InMemElement};
use dicom_object::{DefaultDicomObject, OpenFileOptions, Tag};
use glam::DVec3;

use super::walk::{self, Layout, Pixels};
use crate::error::{Error, Result};
use crate::volume::raw::DType;
pub(super) use geometry::Positions;
use geometry::{frames_agree, geometry, positions};
use values::{dtype, inverted, rescale};

mod geometry;
mod values;

/// Native (uncompressed) little-endian: implicit VR, explicit VR.
const NATIVE: [&str; 2] = [walk::IMPLICIT_VR, walk::EXPLICIT_VR];
/// Bytes a DICOM file may hold before its pixels (or in all, without
/// pixels: a DICOMDIR, a report) before it is refused rather than parsed.
const MAX_HEADER_BYTES: u64 = 256 << 20;
/// Value separators (`\`) a header may hold: dicom-rs keeps each value of
/// a multi-valued string as a String of its own (24 bytes and more), so a
/// header of backslashes would cost 24–36× its size (2^21: ~75 MB at most;
/// counted over every byte, binary values too, which at 1 in 256 cannot
/// reach it within MAX_HEADER_BYTES).
const MAX_SEPARATORS: usize = 1 << 21;

/// One file's header, checked.
pub(super) struct Header {
    pub file: PathBuf,
    pub description: String,
    pub rows: u32,
    pub columns: u32,
    pub dtype: DType,
    /// (column spacing = x, row spacing = y); None when the file gives none.
    pub pixel_spacing: Option<(f64, f64)>,
    /// Image Orientation Patient: a row's (x) and a column's (y) direction;
    /// None when the file gives none.
    pub orientation: Option<(DVec3, DVec3)>,
    pub thickness: Option<f64>,
    /// Where the frames lie.
    pub positions: Positions,
    pub rescale: (f64, f64),
    /// The low bits of each pixel's cell that hold its value (Bits Stored).
    pub bits_stored: u32,
    /// MONOCHROME1: the lowest value is shown brightest.
    pub inverted: bool,
    /// Where the file's Pixel Data lies, as declared; None when it has none.
    pub pixels: Option<Pixels>,
}

impl Header {
    pub fn frame_bytes(&self) -> u64 {
        self.rows as u64 * self.columns as u64 * self.dtype.bytes() as u64
    }

    /// The slice normal (row × column), axial when the file gives no orientation.
    pub fn normal(&self) -> DVec3 {
        self.orientation.map_or(DVec3::Z, geometry::normal)
    }
}

fn find(obj: &InMemDicomObject, tag: Tag) -> Option<&InMemElement> {
    obj.element_opt(tag).ok().flatten()
}

/// The first item of sequence `seq`, then of `inner` inside it.
fn nested(obj: &InMemDicomObject, seq: Tag, inner: Tag) -> Option<&InMemDicomObject> {
    let outer = find(obj, seq)?.items()?.first()?;
    find(outer, inner)?.items()?.first()
}

/// Reads fields off one data set, refusing what is present but unusable.
struct Fields<'a> {
    path: &'a Path,
    obj: &'a InMemDicomObject,
}

impl Fields<'_> {
    fn text(&self, e: &InMemElement) -> String {
        e.to_str()
            .map_or_else(|_| "(unreadable)".into(), |s| s.trim().to_string())
    }

    fn bad(&self, name: &str, e: &InMemElement, why: &str) -> Error {
        let value = self.text(e);
        Error::volume(self.path, format!("DICOM {name} '{value}' {why}"))
    }

    /// A whole number ≥ `min`; None when absent.
    fn count(&self, tag: Tag, name: &str, min: u32) -> Result<Option<u32>> {
        let Some(e) = find(self.obj, tag) else {
            return Ok(None);
        };
        match e.to_int::<i64>() {
            Ok(n) if n >= min as i64 && n <= u32::MAX as i64 => Ok(Some(n as u32)),
            _ => Err(self.bad(
                name,
                e,
                &format!("must be a whole number of at least {min}"),
            )),
        }
    }

    fn required(&self, tag: Tag, name: &str, min: u32) -> Result<u32> {
        self.count(tag, name, min)?
            .ok_or_else(|| Error::volume(self.path, format!("DICOM lacks {name}")))
    }

    /// `n` finite numbers from `e`, each passing `ok`.
    fn numbers(
        &self,
        e: &InMemElement,
        name: &str,
        n: usize,
        ok: fn(f64) -> bool,
        why: &str,
    ) -> Result<Vec<f64>> {
        match e.to_multi_float64() {
            Ok(v) if v.len() == n && v.iter().all(|x| x.is_finite() && ok(*x)) => Ok(v),
            _ => Err(self.bad(name, e, why)),
        }
    }
}

/// A file's header as far as it could be read: its series (when it could
/// be parsed at all), then the checked header or why it is unusable.
pub(super) struct Read {
    pub file: PathBuf,
    pub series: Option<String>,
    /// Whether the file is an image at all (it has Rows): a DICOMDIR, a
    /// structured report or a presentation state beside a series is not.
    pub image: bool,
    pub header: Result<Header>,
}

/// Reads and checks the header of `path` (the caller knows it is DICOM):
/// the file walked first, then the bytes before its Pixel Data parsed with
/// dicom-rs, every length in them checked against the file by the walk.
pub(super) fn read(path: &Path) -> Read {
    let read = |series, image, header| Read {
        file: path.to_path_buf(),
        series,
        image,
        header,
    };
    let (layout, bytes) = match walked(path) {
        Ok(walked) => walked,
        Err(e) => return read(None, false, Err(e)),
    };
    let obj = OpenFileOptions::new()
        .read_preamble(ReadPreamble::Always)
        .read_until(tags::PIXEL_DATA)
        .from_reader(bytes.as_slice())
        .map_err(|e| Error::volume(path, format!("not a readable DICOM file: {e}")));
    let parsed = obj.as_ref().ok();
    read(
        parsed.map(|o| string(o, tags::SERIES_INSTANCE_UID)),
        parsed.is_some_and(|o| find(o, tags::ROWS).is_some()),
        obj.and_then(|o| checked(path, &o, &layout)),
    )
}

/// The file's layout and its bytes before the Pixel Data (all of them
/// when it has none); refused past MAX_HEADER_BYTES, or in a syntax the
/// walk cannot follow.
fn walked(path: &Path) -> Result<(Layout, Vec<u8>)> {
    let unreadable = |why: String| Error::volume(path, format!("not a readable DICOM file: {why}"));
    let io = |e: std::io::Error| Error::volume(path, crate::output::io_message(&e));
    let mut file = crate::input::open_regular(path)?;
    let size = file.metadata().map_err(io)?.len();
    let layout = walk::layout(BufReader::new(&file), size).map_err(unreadable)?;
    if walk::OPAQUE.contains(&layout.syntax.as_str()) {
        return Err(unsupported(path, &layout.syntax));
    }
    if layout.header_end > MAX_HEADER_BYTES {
        let why = format!("{} bytes before its pixels", layout.header_end);
        return Err(unreadable(why));
    }
    let mut bytes = Vec::with_capacity(layout.header_end as usize);
    let read = file
        .seek(SeekFrom::Start(0))
        .and_then(|_| (&file).take(layout.header_end).read_to_end(&mut bytes));
    read.map_err(io)?;
    let separators = bytes.iter().filter(|&&b| b == b'\\').count();
    if separators > MAX_SEPARATORS {
        let why =
            format!("{separators} value separators before its pixels (at most {MAX_SEPARATORS})");
        return Err(unreadable(why));
    }
    Ok((layout, bytes))
}

fn unsupported(path: &Path, syntax: &str) -> Error {
    let why = format!("DICOM transfer syntax {syntax} (compressed, deflated or big-endian) is not supported; native little-endian only");
    Error::volume(path, why)
}

fn checked(path: &Path, obj: &DefaultDicomObject, layout: &Layout) -> Result<Header> {
    if !NATIVE.contains(&layout.syntax.as_str()) {
        return Err(unsupported(path, &layout.syntax));
    }
    let f = Fields { path, obj };
    let rows = f.required(tags::ROWS, "Rows", 1)?;
    let columns = f.required(tags::COLUMNS, "Columns", 1)?;
    let samples = f
        .count(tags::SAMPLES_PER_PIXEL, "Samples per Pixel", 1)?
        .unwrap_or(1);
    if samples != 1 {
        return Err(Error::volume(
            path,
            format!("DICOM with {samples} samples per pixel: voxray reads grey images"),
        ));
    }
    let frames = f
        .count(tags::NUMBER_OF_FRAMES, "Number of Frames", 1)?
        .unwrap_or(1);
    let (dtype, bits_stored) = dtype(&f)?;
    let inverted = inverted(&f)?;
    // The pixels are in the file: a frame count past its size is refused
    // before anything is allocated for it.
    let need = [rows, columns, dtype.bytes() as u32]
        .iter()
        .fold(u128::from(frames), |n, &f| n * u128::from(f)); // < 2^99
    let size = layout.size;
    if need > u128::from(size) {
        return Err(Error::volume(
            path,
            format!("DICOM Number of Frames {frames} of {columns}×{rows} needs {need} bytes of Pixel Data, the file holds {size}"),
        ));
    }
    frames_agree(&f)?;
    let (pixel_spacing, orientation, thickness) = geometry(&f)?;
    let positions = positions(&f, frames, orientation, thickness)?;
    Ok(Header {
        file: path.to_path_buf(),
        description: string(obj, tags::SERIES_DESCRIPTION),
        rows,
        columns,
        dtype,
        bits_stored,
        inverted,
        pixel_spacing,
        orientation,
        thickness,
        positions,
        rescale: rescale(&f)?,
        pixels: layout.pixels,
    })
}

fn string(obj: &InMemDicomObject, tag: Tag) -> String {
    find(obj, tag)
        .and_then(|e| e.to_str().ok())
        .map(|s| s.trim_end_matches('\0').trim().to_string())
        .unwrap_or_default()
}
