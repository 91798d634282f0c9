//! A series' slices as one stack: each file consistent with the first,
//! every frame ordered along the slice normal, and the stack even and
//! straight, as voxray places it (the mean gap along the normal).

use std::path::Path;

use glam::DVec3;

use super::header::Header;
use super::Slice;
use crate::error::{Error, Result};

/// Refuses a slice whose size, type, spacing or orientation differs from
/// the series' first.
pub(super) fn consistent(first: &Header, h: &Header) -> Result<()> {
    let differs = |what: &str| {
        Err(Error::volume(
            &h.file,
            format!(
                "{what} differs from the rest of the series ({})",
                first.file.display()
            ),
        ))
    };
    if (first.rows, first.columns, first.dtype) != (h.rows, h.columns, h.dtype) {
        return differs("slice size or type");
    }
    if first.inverted != h.inverted {
        return differs("Photometric Interpretation");
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-4 * a.abs().max(b.abs()).max(1.0);
    match (first.pixel_spacing, h.pixel_spacing) {
        (Some(a), Some(b)) if close(a.0, b.0) && close(a.1, b.1) => {}
        (None, None) => {}
        _ => return differs("Pixel Spacing"),
    }
    let same = |a: DVec3, b: DVec3| (a - b).length() <= 1e-4;
    match (first.orientation, h.orientation) {
        (Some(a), Some(b)) if same(a.0, b.0) && same(a.1, b.1) => Ok(()),
        (None, None) => Ok(()),
        _ => differs("Image Orientation Patient"),
    }
}

/// Every frame of the series in order along the slice normal. A series
/// of several files needs every position (to order them).
pub(super) fn order<'a>(path: &Path, series: &[&'a Header]) -> Result<Vec<Slice<'a>>> {
    let normal = series[0].normal();
    let mut slices = Vec::new();
    for h in series {
        for frame in 0..h.positions.len() {
            let position = h.positions.get(frame);
            let position = match (position, series.len()) {
                (Some(p), _) => p,
                // One single-frame file (the header places a multi-frame
                // file's frames without positions): at the origin.
                (None, 1) => DVec3::ZERO,
                (None, n) => {
                    return Err(Error::volume(
                        &h.file,
                        format!("DICOM lacks Image Position Patient, which orders the {n} files of the series"),
                    ))
                }
            };
            slices.push(Slice {
                position,
                header: h,
                frame,
            });
        }
    }
    let depth = |s: &Slice| s.position.dot(normal);
    slices.sort_by(|a, b| depth(a).total_cmp(&depth(b)));
    if let Some(w) = slices
        .windows(2)
        .find(|w| depth(&w[1]) - depth(&w[0]) <= 1e-6)
    {
        return Err(Error::volume(
            path,
            format!(
                "{} and {} share a slice position: two series in one folder?",
                w[0].header.file.display(),
                w[1].header.file.display()
            ),
        ));
    }
    Ok(slices)
}

/// The mean gap along the normal (first to last over n − 1), or the slice
/// thickness for a single slice. Refuses gaps more than 20% off the mean
/// (a missing slice would otherwise stretch the whole stack).
pub(super) fn z_spacing(path: &Path, first: &Header, slices: &[Slice]) -> Result<f64> {
    let depth = |s: &Slice| s.position.dot(first.normal());
    let n = slices.len();
    if n < 2 {
        return Ok(first.thickness.unwrap_or(1.0));
    }
    let mean = (depth(&slices[n - 1]) - depth(&slices[0])) / (n - 1) as f64;
    if let Some(w) = slices
        .windows(2)
        .find(|w| (depth(&w[1]) - depth(&w[0]) - mean).abs() > 0.2 * mean)
    {
        return Err(Error::volume(
            path,
            format!(
                "slices are not evenly spaced: {:.4} mm between {} and {}, {mean:.4} mm on average (a slice missing?)",
                depth(&w[1]) - depth(&w[0]),
                w[0].header.file.display(),
                w[1].header.file.display()
            ),
        ));
    }
    if let Some((k, s)) = slices
        .iter()
        .enumerate()
        .find(|(k, s)| (depth(s) - depth(&slices[0]) - *k as f64 * mean).abs() > 0.2 * mean)
    {
        let off = depth(s) - depth(&slices[0]) - k as f64 * mean;
        return Err(Error::volume(
            path,
            format!(
                "slices drift from even spacing: {} lies {off:.4} mm from where {n} slices {mean:.4} mm apart put it",
                s.header.file.display()
            ),
        ));
    }
    straight(path, first, slices)?;
    Ok(mean)
}

/// Refuses a stack whose positions step across the slice normal by more
/// than a quarter of the smaller pixel spacing (a gantry tilt, or a stack
/// shifted sideways): voxray stacks slices straight along the normal.
fn straight(path: &Path, first: &Header, slices: &[Slice]) -> Result<()> {
    let normal = first.normal();
    let (x, y) = first.pixel_spacing.unwrap_or((1.0, 1.0));
    let tolerance = 0.25 * x.min(y);
    let origin = slices[0].position;
    let across = |s: &Slice| {
        let step = s.position - origin;
        (step - normal * step.dot(normal)).length()
    };
    match slices.iter().find(|s| across(s) > tolerance) {
        None => Ok(()),
        Some(s) => Err(Error::volume(
            path,
            format!(
                "Image Position Patient of {} lies {:.4} mm across the slice normal from {}'s (a gantry tilt?): voxray stacks slices straight along the normal",
                s.header.file.display(),
                across(s),
                slices[0].header.file.display()
            ),
        )),
    }
}
