//! DICOM through dicom-rs: a folder of single-frame slices (one series,
//! sorted by Image Position Patient along the slice normal, spacing from
//! the positions) or one enhanced multi-frame file; Rescale Slope/Intercept
//! applied (CT → HU). Native (uncompressed) little-endian transfer syntaxes.
//!
//! Headers first (every file read up to its Pixel Data and checked, the
//! series chosen, the size admitted), then the pixels.

mod header;
mod pixels;
mod stack;
mod walk;

use std::path::{Path, PathBuf};

use glam::DVec3;

use self::header::Header;
use self::stack::{consistent, order, z_spacing};
use super::limit::admit;
use super::load::{detached, finish_values, Data, Decoded, ReadOptions};
use super::orientation::Placement;
use super::Volume;
use crate::error::{Error, Result};

/// One frame of the series: where it sits, and where its pixels are.
struct Slice<'a> {
    position: DVec3,
    header: &'a Header,
    frame: usize,
}

/// Reads a series folder or a single file.
pub(crate) fn read(path: &Path, options: &ReadOptions) -> Result<Volume> {
    let (reads, mut warnings) = headers(path, options)?;
    let series = choose_series(path, &reads, options.series.as_deref())?;
    let first = series[0];
    for h in &series[1..] {
        consistent(first, h)?;
    }
    let slices = order(path, &series)?;
    let z_spacing = z_spacing(path, first, &slices)?;
    let dims = [first.columns, first.rows, slices.len() as u32];
    let voxels = admit(dims, options, path, false)?;
    let pixel_spacing = first.pixel_spacing.unwrap_or_else(|| {
        warnings.push(format!(
            "{}: DICOM gives no Pixel Spacing; assuming 1 × 1 mm",
            first.file.display()
        ));
        (1.0, 1.0)
    });
    let (row, column) = first.orientation.unwrap_or_else(|| {
        warnings.push(format!(
            "{}: DICOM gives no Image Orientation Patient; assuming axial (1\\0\\0\\0\\1\\0)",
            first.file.display()
        ));
        (DVec3::X, DVec3::Y)
    });
    let stacked = series
        .iter()
        .find(|h| matches!(h.positions, header::Positions::Stacked { .. }));
    if let Some(h) = stacked {
        warnings.push(format!(
            "{}: DICOM gives its {} frames no positions of their own: stacked {} mm apart (Spacing Between Slices or Slice Thickness; 1 when neither) from the file's position",
            h.file.display(),
            h.positions.len(),
            z_spacing
        ));
    }
    if first.inverted {
        warnings.push(format!(
            "{}: DICOM MONOCHROME1 (the lowest value shown brightest): values kept as stored",
            first.file.display()
        ));
    }
    let data = pixels::pixels(&series, &slices, voxels)?;
    let decoded = Decoded {
        placement: Placement {
            dims,
            spacing: [pixel_spacing.0, pixel_spacing.1, z_spacing],
            origin: slices[0].position.to_array(),
        },
        directions: Some(([row, column, first.normal()].map(|d| d.to_array()), true)),
        dtype: first.dtype,
        components: 1,
        data: Data::Values(data),
        files: series.iter().map(|h| h.file.clone()).collect(),
    };
    let mut volume = finish_values(path, decoded, options)?;
    warnings.append(&mut volume.warnings);
    volume.warnings = warnings;
    Ok(volume)
}

/// Every DICOM image's header: the file itself, or a folder's files less
/// those that are not DICOM images (a README, a DICOMDIR, a report), which
/// are named in a warning.
fn headers(path: &Path, options: &ReadOptions) -> Result<(Vec<header::Read>, Vec<String>)> {
    if !path.is_dir() {
        drop(crate::input::open_regular(path)?); // a FIFO would block dicom-rs
        let read = header::read(path);
        read.header
            .as_ref()
            .map_err(|e| Error::volume(path, strip(e, path)))?;
        return Ok((vec![read], Vec::new()));
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| Error::volume(path, crate::output::io_message(&e)))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    let mut skipped = Vec::new();
    let mut unreadable = Vec::new();
    let mut reads = Vec::new();
    for file in files {
        if options.confine_data {
            let name = file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            detached(&file, &name, options)?;
        }
        let read = is_dicom_file(&file).then(|| header::read(&file));
        match read {
            Some(r) if r.image => reads.push(r),
            Some(r) if r.series.is_none() => unreadable.push(r),
            _ => skipped.push(file),
        }
    }
    let warnings = skip_warnings(&unreadable, &skipped);
    if reads.is_empty() {
        let why = match unreadable.is_empty() {
            true => String::new(),
            false => format!("; {}", warnings[0]),
        };
        return Err(Error::volume(
            path,
            format!("no DICOM images in this folder{why}"),
        ));
    }
    Ok((reads, warnings))
}

/// The warnings for a folder's files left out: the first unreadable DICOM
/// file and why (a damaged slice at either end would shorten the series
/// unseen), then the files that are not DICOM images.
fn skip_warnings(unreadable: &[header::Read], skipped: &[PathBuf]) -> Vec<String> {
    let first = unreadable.first().map(|r| {
        let why = r.header.as_ref().err().map(|e| strip(e, &r.file));
        let more = match unreadable.len() {
            1 => String::new(),
            n => format!(" ({} more unreadable)", n - 1),
        };
        let file = r.file.display();
        format!("skipped {file}: {}{more}", why.unwrap_or_default())
    });
    let others = match skipped {
        [] => None,
        [one] => Some(format!("skipped {}: not a DICOM image", one.display())),
        [one, rest @ ..] => Some(format!(
            "skipped {} files that are not DICOM images ({} and {} more)",
            rest.len() + 1,
            one.display(),
            rest.len()
        )),
    };
    first.into_iter().chain(others).collect()
}

/// An error's message without the `path: ` prefix it already carries.
fn strip(e: &Error, path: &Path) -> String {
    let text = e.to_string();
    let prefix = format!("{}: ", path.display());
    text.strip_prefix(&prefix)
        .map_or(text.clone(), str::to_string)
}

fn is_dicom_file(file: &Path) -> bool {
    let mut start = [0u8; walk::PREFIX];
    crate::input::open_regular(file)
        .ok()
        .is_some_and(|mut f| std::io::Read::read_exact(&mut f, &mut start).is_ok())
        && walk::is_part10(&start)
}

/// The headers of one series: the only one, or the one `choice` names (a
/// Series Instance UID, or its number in the list the error prints). A
/// file of that series whose header is unusable fails the read.
fn choose_series<'a>(
    path: &Path,
    reads: &'a [header::Read],
    choice: Option<&str>,
) -> Result<Vec<&'a Header>> {
    let uid = |r: &'a header::Read| r.series.as_deref().unwrap_or("");
    let mut uids: Vec<&str> = reads.iter().map(uid).collect();
    uids.sort();
    uids.dedup();
    let listed = || list(reads, &uids);
    let pick = match choice {
        None if uids.len() == 1 => uids[0],
        None => {
            return Err(Error::volume(
                path,
                format!(
                    "holds {} series; choose one with --series N or UID: {}",
                    uids.len(),
                    listed()
                ),
            ))
        }
        Some(n) if n.bytes().all(|b| b.is_ascii_digit()) => {
            match n
                .parse::<usize>()
                .ok()
                .and_then(|i| uids.get(i.checked_sub(1)?))
            {
                Some(uid) => uid,
                None => {
                    return Err(Error::volume(
                        path,
                        format!(
                            "--series {n}: the folder holds series 1 to {}: {}",
                            uids.len(),
                            listed()
                        ),
                    ))
                }
            }
        }
        Some(wanted) => match uids.iter().find(|u| **u == wanted) {
            Some(u) => u,
            None => {
                return Err(Error::volume(
                    path,
                    format!(
                        "--series {wanted}: no such Series Instance UID here: {}",
                        listed()
                    ),
                ))
            }
        },
    };
    reads
        .iter()
        .filter(|r| uid(r) == pick)
        .map(|r| {
            r.header
                .as_ref()
                .map_err(|e| Error::volume(&r.file, strip(e, &r.file)))
        })
        .collect()
}

/// "1: UID 'description' (N files); 2: …" on one line.
fn list(reads: &[header::Read], uids: &[&str]) -> String {
    let entry = |(i, uid): (usize, &&str)| {
        let files: Vec<&header::Read> = reads
            .iter()
            .filter(|r| r.series.as_deref().unwrap_or("") == *uid)
            .collect();
        let description = files
            .iter()
            .find_map(|r| r.header.as_ref().ok())
            .map_or("", |h| h.description.as_str());
        let uid = if uid.is_empty() { "(no UID)" } else { uid };
        format!("{}: {uid} '{description}' ({} files)", i + 1, files.len())
    };
    uids.iter()
        .enumerate()
        .map(entry)
        .collect::<Vec<_>>()
        .join("; ")
}
