//! A volume left in its file ([`Stored`]): an uncompressed scalar raw, NRRD
//! or NIfTI file whose header has been read, whose voxels have been scanned
//! once for their range and NaN/Inf count (no more than a chunk held), and
//! whose boxes are read on demand: each box of the LPS grid is a box of the
//! file's grid, turned (the LPS turn permutes and flips axes).

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::ops::Range;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use super::decode::decode_chunks;
use super::load::NanPolicy;
use super::orientation::{turn, turned, Orientation, Placement, SignedAxis};
use super::raw::DType;
use super::share::Share;
use super::voxels::{check_box, gather, Voxels};
use crate::error::{Error, Result};

/// Where a file keeps its voxels, uncompressed and one value each, so that
/// any box of them can be read in place.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct InPlace {
    pub path: PathBuf,
    /// The byte the first voxel starts at.
    pub start: u64,
    pub big_endian: bool,
    /// NIfTI's `scl_slope`, `scl_inter`, when they change the values.
    pub scale: Option<(f32, f32)>,
}

impl InPlace {
    /// A decoded element as the file means it (NIfTI's scaling applied).
    fn scaled(&self, v: f32) -> f32 {
        match self.scale {
            Some((slope, inter)) => v * slope + inter,
            None => v,
        }
    }
}

/// How non-finite voxels read under a `--nan` policy that keeps the file:
/// NaN as `nan`, +Inf as the largest finite value, −Inf as the smallest.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Fix {
    nan: f32,
    lo: f32,
    hi: f32,
}

/// A volume whose voxels stay in their file, read a box at a time.
#[derive(Debug)]
pub struct Stored {
    /// The LPS grid: dims, spacing, and the first voxel's centre.
    pub placement: Placement,
    /// How the file's index axes lay before turning, when it says.
    pub orientation: Option<Orientation>,
    pub dtype: DType,
    /// NaN/Inf voxels the `--nan` policy replaces.
    pub non_finite: u64,
    pub warnings: Vec<String>,
    pub files: Vec<PathBuf>,
    file: File,
    at: InPlace,
    /// The file's own grid, and where each of its axes goes in LPS.
    file_dims: [u32; 3],
    axes: [SignedAxis; 3],
    fix: Option<Fix>,
    range: (f64, f64),
}

/// The running statistics of the scan.
struct Scan {
    lo: f32,
    hi: f32,
    nan: u64,
    inf: u64,
    first: Option<u64>,
    seen: u64,
}

/// A file's voxels left in place, not yet scanned: what a reader found.
#[derive(Debug)]
pub(crate) struct Unscanned {
    /// The header, for messages.
    pub path: PathBuf,
    pub at: InPlace,
    /// The file's own grid (before the turn to LPS) and element type.
    pub grid: (Placement, DType),
    pub orientation: Option<Orientation>,
    pub nan: NanPolicy,
    pub files: Vec<PathBuf>,
    pub warnings: Vec<String>,
}

impl Unscanned {
    /// Scans every voxel once for the range and the NaN/Inf count, shared
    /// out by `share` (each process its part of the file, the counts and
    /// extremes reduced), and applies the `--nan` policy as the in-memory
    /// readers do.
    pub(crate) fn scan(self, share: &dyn Share) -> Result<Stored> {
        let Unscanned {
            path,
            at,
            grid: (placement, dtype),
            orientation,
            nan,
            files,
            warnings,
        } = self;
        let file = crate::input::open_regular(&at.path)?;
        let voxels = super::voxel_count(placement.dims)?;
        let mut s = scan(&file, &at, dtype, share.part(voxels))?;
        let first = s.first.map_or(f64::INFINITY, |f| f as f64);
        let (mut lows, mut highs, mut counts) =
            ([f64::from(s.lo), first], [f64::from(s.hi)], [s.nan, s.inf]);
        share.min(&mut lows);
        share.max(&mut highs);
        share.sum(&mut counts);
        s.lo = lows[0] as f32;
        s.hi = highs[0] as f32;
        s.first = lows[1].is_finite().then_some(lows[1] as u64);
        [s.nan, s.inf] = counts;
        let (fix, range) = policy(&s, nan).map_err(|m| Error::volume(&path, m))?;
        let axes = orientation.map_or(SignedAxis::IDENTITY, |o| o.axes);
        Ok(Stored {
            placement: orientation.map_or(placement, |o| turned(placement, &o)),
            orientation,
            dtype,
            non_finite: s.nan + s.inf,
            warnings,
            files,
            file,
            at,
            file_dims: placement.dims,
            axes,
            fix,
            range,
        })
    }
}

impl Stored {
    /// A decoded value as the volume holds it: scaled, then fixed.
    fn value(&self, v: f32) -> f32 {
        let v = self.at.scaled(v);
        match self.fix {
            Some(f) if v.is_nan() => f.nan,
            Some(f) if v == f32::INFINITY => f.hi,
            Some(f) if v == f32::NEG_INFINITY => f.lo,
            _ => v,
        }
    }

    /// The box of `n` voxels from `lo` on the file's grid, in file order.
    fn read_file_box(&self, lo: [u32; 3], n: [u32; 3]) -> Result<Vec<f32>> {
        let [fx, fy, _] = self.file_dims.map(u64::from);
        let [lx, ly, lz] = lo.map(u64::from);
        let [nx, ny, nz] = n.map(u64::from);
        // Runs of consecutive elements: whole planes, whole rows, or rows' parts.
        let runs: Vec<(u64, u64)> = if nx == fx && ny == fy {
            vec![(lz * fx * fy, nx * ny * nz)]
        } else if nx == fx {
            (lz..lz + nz)
                .map(|k| ((k * fy + ly) * fx, nx * ny))
                .collect()
        } else {
            (lz..lz + nz)
                .flat_map(|k| (ly..ly + ny).map(move |j| ((k * fy + j) * fx + lx, nx)))
                .collect()
        };
        let mut out = Vec::with_capacity((nx * ny * nz) as usize);
        for (first, span) in spans(&runs) {
            let elem = self.dtype.bytes() as u64;
            let end = span.last().map_or(first, |&(f, c)| f + c);
            let mut bytes = vec![0u8; ((end - first) * elem) as usize];
            let offset = self.at.start + first * elem;
            self.file
                .read_exact_at(&mut bytes, offset)
                .map_err(|e| Error::volume(&self.at.path, crate::output::io_message(&e)))?;
            for &(f, c) in &span {
                let from = out.len();
                let run = &bytes[((f - first) * elem) as usize..((f - first + c) * elem) as usize];
                self.dtype.decode(run, self.at.big_endian, &mut out);
                out[from..].iter_mut().for_each(|v| *v = self.value(*v));
            }
        }
        Ok(out)
    }
}

/// Elements read at once, at most (16 MiB of f32).
const READ_ELEMENTS: u64 = 1 << 22;
/// Voxels handed to a layer pass at once, at most (unless one layer is more).
const LAYER_ELEMENTS: u64 = 1 << 23;
/// Runs of elements this close (in elements) are read as one span: a read
/// costs about what copying a few KiB from the page cache does.
const GAP_ELEMENTS: u64 = 1 << 10;

/// `runs` (first element, count; in increasing order) cut to at most
/// [`READ_ELEMENTS`] each and grouped into spans read at once: each span's
/// first element and its runs, consecutive runs at most [`GAP_ELEMENTS`]
/// apart and the span at most [`READ_ELEMENTS`] long.
fn spans(runs: &[(u64, u64)]) -> Vec<(u64, Vec<(u64, u64)>)> {
    let pieces = runs.iter().flat_map(|&(first, count)| {
        (0..count.div_ceil(READ_ELEMENTS)).map(move |p| {
            let at = p * READ_ELEMENTS;
            (first + at, (count - at).min(READ_ELEMENTS))
        })
    });
    let mut spans: Vec<(u64, Vec<(u64, u64)>)> = Vec::new();
    for (f, c) in pieces {
        match spans.last_mut() {
            Some((start, span))
                if span
                    .last()
                    .is_some_and(|&(g, d)| f >= g + d && f - (g + d) <= GAP_ELEMENTS)
                    && f + c - *start <= READ_ELEMENTS =>
            {
                span.push((f, c))
            }
            _ => spans.push((f, vec![(f, c)])),
        }
    }
    spans
}

impl Voxels for Stored {
    fn dims(&self) -> [u32; 3] {
        self.placement.dims
    }

    fn spacing(&self) -> [f64; 3] {
        self.placement.spacing
    }

    fn dtype(&self) -> DType {
        self.dtype
    }

    fn value_range(&self) -> (f64, f64) {
        self.range
    }

    fn natural_iso(&self) -> Option<f64> {
        None
    }

    fn read_box(&self, origin: [u32; 3], size: [u32; 3]) -> Result<Vec<f32>> {
        let dims = self.placement.dims;
        check_box(dims, origin, size)?;
        // The part inside the volume, on the file's grid.
        let n = [0, 1, 2].map(|w| size[w].min(dims[w] - origin[w]));
        let (mut lo_f, mut n_f) = ([0u32; 3], [0u32; 3]);
        for (a, s) in self.axes.iter().enumerate() {
            let w = s.axis as usize;
            n_f[a] = n[w];
            lo_f[a] = match s.negative {
                true => self.file_dims[a] - origin[w] - n[w],
                false => origin[w],
            };
        }
        let file_order = self.read_file_box(lo_f, n_f)?;
        let inside = turn(file_order, n_f, &self.axes, n);
        Ok(match n == size {
            true => inside,
            false => gather(&inside, n, [0; 3], size),
        })
    }

    fn layers_in(&self, z: Range<u32>, each: &mut dyn FnMut(u32, &[f32])) -> Result<()> {
        let [dx, dy, dz] = self.placement.dims;
        let step = layers_per_read(u64::from(dx) * u64::from(dy), dz);
        let end = z.end.min(dz);
        for z in (z.start..end).step_by(step as usize) {
            let values = self.read_box([0, 0, z], [dx, dy, step.min(end - z)])?;
            each(z, &values);
        }
        Ok(())
    }
}

/// Whole layers of `layer` elements a read of `layers_in` takes: as many
/// as [`LAYER_ELEMENTS`] hold, at least one, at most the volume's `dz`.
fn layers_per_read(layer: u64, dz: u32) -> u32 {
    (LAYER_ELEMENTS / layer.max(1)).clamp(1, u64::from(dz.max(1))) as u32
}

/// Decodes the voxels `part` (in file order) once, a chunk at a time: their
/// finite range and NaN and Inf counts, with the first non-finite voxel's
/// index in the file.
fn scan(file: &File, at: &InPlace, dtype: DType, part: std::ops::Range<u64>) -> Result<Scan> {
    let mut reader = BufReader::with_capacity(1 << 20, file);
    let start = at.start + part.start * dtype.bytes() as u64;
    reader
        .seek(SeekFrom::Start(start))
        .map_err(|e| Error::volume(&at.path, crate::output::io_message(&e)))?;
    let mut s = Scan {
        lo: f32::INFINITY,
        hi: f32::NEG_INFINITY,
        nan: 0,
        inf: 0,
        first: None,
        seen: part.start,
    };
    let mut source: &mut dyn Read = &mut reader;
    let path: &Path = &at.path;
    decode_chunks(&mut source, dtype, at.big_endian, part, 1, path, |values| {
        for &v in values {
            let v = at.scaled(v);
            if v.is_finite() {
                s.lo = s.lo.min(v);
                s.hi = s.hi.max(v);
            } else {
                s.first.get_or_insert(s.seen);
                match v.is_nan() {
                    true => s.nan += 1,
                    false => s.inf += 1,
                }
            }
            s.seen += 1;
        }
    })?;
    Ok(s)
}

/// The `--nan` policy over a scan: how non-finite voxels read, and the
/// range of the values as read (what the in-memory readers' policy gives).
fn policy(s: &Scan, nan: NanPolicy) -> std::result::Result<(Option<Fix>, (f64, f64)), String> {
    let count = s.nan + s.inf;
    if count == 0 {
        return Ok((None, (f64::from(s.lo), f64::from(s.hi))));
    }
    if nan == NanPolicy::Reject {
        let first = s.first.unwrap_or(0);
        return Err(format!(
            "{count} NaN/Inf voxel(s), the first at index {first} (see --nan)"
        ));
    }
    if !s.lo.is_finite() {
        return Err("every voxel is NaN or Inf".to_string());
    }
    let value = match nan {
        NanPolicy::Value(v) => v,
        NanPolicy::Min | NanPolicy::Reject => s.lo,
    };
    let fix = Fix {
        nan: value,
        lo: s.lo,
        hi: s.hi,
    };
    let (mut lo, mut hi) = (s.lo, s.hi);
    if s.nan > 0 {
        (lo, hi) = (lo.min(value), hi.max(value));
    }
    Ok((Some(fix), (f64::from(lo), f64::from(hi))))
}

#[cfg(test)]
mod tests;
