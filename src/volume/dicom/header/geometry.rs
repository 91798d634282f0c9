//! Where a file's frames lie: pixel spacing, orientation and slice gap
//! (from the data set or an enhanced file's functional groups, the frames
//! agreeing), and each frame's position.

use dicom_dictionary_std::tags;
use dicom_object::mem::{InMemDicomObject, InMemElement};
use dicom_object::Tag;
use glam::DVec3;

use super::{find, nested, Fields};
use crate::error::{Error, Result};

/// Refuses an enhanced file whose frames give different orientations or
/// pixel spacings (a multi-stack MR): voxray reads one per file, the first
/// frame's, and would project the other stacks onto it.
pub(super) fn frames_agree(f: &Fields) -> Result<()> {
    let frames = find(f.obj, tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE).and_then(|e| e.items());
    let Some((first, rest)) = frames.and_then(|items| items.split_first()) else {
        return Ok(());
    };
    let fields = [
        (
            tags::PLANE_ORIENTATION_SEQUENCE,
            tags::IMAGE_ORIENTATION_PATIENT,
            "Image Orientation Patient",
        ),
        (
            tags::PIXEL_MEASURES_SEQUENCE,
            tags::PIXEL_SPACING,
            "Pixel Spacing",
        ),
    ];
    for (seq, tag, name) in fields {
        let value = |item: &InMemDicomObject| {
            let group = find(item, seq)?.items()?.first()?;
            find(group, tag)?.to_multi_float64().ok()
        };
        let expected = value(first);
        let close = |v: &Vec<f64>, w: &Vec<f64>| {
            v.len() == w.len() && v.iter().zip(w).all(|(a, b)| (a - b).abs() <= 1e-4)
        };
        let differs = rest.iter().position(|item| match (&expected, value(item)) {
            (Some(a), Some(b)) => !close(a, &b),
            (None, None) => false,
            _ => true,
        });
        if let Some(k) = differs {
            let why = format!(
                "DICOM frame {}'s {name} differs from frame 1's: voxray reads one per file",
                k + 2
            );
            return Err(Error::volume(f.path, why));
        }
    }
    Ok(())
}

type Geometry = (Option<(f64, f64)>, Option<(DVec3, DVec3)>, Option<f64>);

/// Pixel spacing, orientation and slice thickness, from the data set or an
/// enhanced file's shared functional groups, else its first frame's.
pub(super) fn geometry(f: &Fields) -> Result<Geometry> {
    let shared = |seq: Tag, tag: Tag| {
        find(f.obj, tag)
            .or_else(|| {
                nested(f.obj, tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE, seq)
                    .and_then(|m| find(m, tag))
            })
            .or_else(|| {
                nested(f.obj, tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE, seq)
                    .and_then(|m| find(m, tag))
            })
    };
    let positive = |x: f64| x > 0.0;
    let spacing = shared(tags::PIXEL_MEASURES_SEQUENCE, tags::PIXEL_SPACING)
        .map(|e| {
            f.numbers(
                e,
                "Pixel Spacing",
                2,
                positive,
                "must be two positive numbers (row\\column spacing, mm)",
            )
        })
        .transpose()?
        .map(|v| (v[1], v[0]));
    let orientation = shared(
        tags::PLANE_ORIENTATION_SEQUENCE,
        tags::IMAGE_ORIENTATION_PATIENT,
    )
    .map(|e| {
        let why = "must be two orthogonal unit vectors (six numbers)";
        let v = f.numbers(e, "Image Orientation Patient", 6, |_| true, why)?;
        let (row, column) = (DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5]));
        let unit = |d: DVec3| (d.length() - 1.0).abs() < 1e-3;
        match unit(row) && unit(column) && row.dot(column).abs() < 1e-3 {
            true => Ok((row.normalize(), column.normalize())),
            false => Err(f.bad("Image Orientation Patient", e, why)),
        }
    })
    .transpose()?;
    // Spacing Between Slices where it is a positive number, else Slice
    // Thickness where it is one.
    let gap = |tag: Tag| {
        let e = shared(tags::PIXEL_MEASURES_SEQUENCE, tag)?;
        f.numbers(e, "", 1, positive, "").ok().map(|v| v[0])
    };
    let thickness = gap(tags::SPACING_BETWEEN_SLICES).or_else(|| gap(tags::SLICE_THICKNESS));
    Ok((spacing, orientation, thickness))
}

/// Image Position Patient per frame: an enhanced file's per-frame groups
/// (all or none), else the data set's own for the first frame and the
/// others one slice thickness apart along the normal.
pub(super) fn positions(
    f: &Fields,
    frames: u32,
    orientation: Option<(DVec3, DVec3)>,
    thickness: Option<f64>,
) -> Result<Positions> {
    let why = "must be three finite numbers (mm)";
    let position = |e: &InMemElement| {
        f.numbers(e, "Image Position Patient", 3, |_| true, why)
            .map(|v| DVec3::new(v[0], v[1], v[2]))
    };
    let per_frame = find(f.obj, tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE).and_then(|e| e.items());
    if let Some(items) = per_frame {
        if items.len() != frames as usize {
            return Err(Error::volume(
                f.path,
                format!(
                    "DICOM Number of Frames is {frames}, the Per-frame Functional Groups hold {} items",
                    items.len()
                ),
            ));
        }
        let found: Vec<Option<DVec3>> = items
            .iter()
            .map(|item| {
                let p = find(item, tags::PLANE_POSITION_SEQUENCE)
                    .and_then(|s| s.items()?.first())
                    .and_then(|p| find(p, tags::IMAGE_POSITION_PATIENT));
                p.map(position).transpose()
            })
            .collect::<Result<_>>()?;
        let given = found.iter().filter(|p| p.is_some()).count();
        if given == found.len() {
            return Ok(Positions::Given(found));
        }
        if given > 0 {
            return Err(Error::volume(
                f.path,
                format!("DICOM gives Image Position Patient for {given} of {frames} frames (all or none)"),
            ));
        }
    }
    let own = find(f.obj, tags::IMAGE_POSITION_PATIENT)
        .map(position)
        .transpose()?;
    if frames == 1 {
        return Ok(Positions::Given(vec![own]));
    }
    let shared = nested(
        f.obj,
        tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE,
        tags::PLANE_POSITION_SEQUENCE,
    );
    if shared.is_some_and(|p| find(p, tags::IMAGE_POSITION_PATIENT).is_some()) {
        let why = format!("DICOM gives all {frames} frames one Image Position Patient (Shared Functional Groups): frames at one place are not a volume (a time series?)");
        return Err(Error::volume(f.path, why));
    }
    let normal = orientation.map_or(DVec3::Z, normal);
    let first = own.unwrap_or(DVec3::ZERO);
    if let Some(e) = find(f.obj, tags::GRID_FRAME_OFFSET_VECTOR) {
        // RT Dose: each frame's offset along the normal, from the first
        // frame's (relative, its first 0) or as plane coordinates (absolute,
        // its first the position's): the same steps either way.
        let name = "Grid Frame Offset Vector";
        let why = format!("must be {frames} finite numbers (mm), one a frame");
        let offsets = f.numbers(e, name, frames as usize, |_| true, &why)?;
        let at = |&o: &f64| Some(first + normal * (o - offsets[0]));
        return Ok(Positions::Given(offsets.iter().map(at).collect()));
    }
    let gap = thickness.unwrap_or(1.0);
    let step = normal * gap;
    Ok(Positions::Stacked {
        first,
        step,
        frames,
    })
}

/// Where a file's frames lie.
#[derive(Clone, Debug, PartialEq)]
pub(in crate::volume::dicom) enum Positions {
    /// Each frame's Image Position Patient (None: a single frame that has
    /// none).
    Given(Vec<Option<DVec3>>),
    /// Frames without positions of their own, placed by the header:
    /// `frames` of them from `first`, `step` apart (held as a rule, not a
    /// list: a file of a million one-pixel frames costs no more).
    Stacked {
        first: DVec3,
        step: DVec3,
        frames: u32,
    },
}

impl Positions {
    pub fn len(&self) -> usize {
        match self {
            Positions::Given(v) => v.len(),
            Positions::Stacked { frames, .. } => *frames as usize,
        }
    }

    /// Frame `k`'s position (`k` < len).
    pub fn get(&self, k: usize) -> Option<DVec3> {
        match self {
            Positions::Given(v) => v[k],
            Positions::Stacked { first, step, .. } => Some(*first + *step * k as f64),
        }
    }
}

/// The slice normal of a row and a column direction (row × column).
pub(super) fn normal((row, column): (DVec3, DVec3)) -> DVec3 {
    row.cross(column).normalize_or(DVec3::Z)
}
