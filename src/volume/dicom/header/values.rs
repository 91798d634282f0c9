//! How a file's stored pixels become values: the cell and the bits of it
//! that hold the value, whether the image is grey, and the rescale.

use dicom_dictionary_std::tags;
use dicom_object::mem::InMemDicomObject;
use dicom_object::Tag;

use super::{find, nested, string, Fields};
use crate::error::{Error, Result};
use crate::volume::raw::DType;

/// The pixels' cell (Bits Allocated, Pixel Representation) and how many of
/// its low bits hold the value (Bits Stored, whose top bit must be High
/// Bit): the bits above are masked off when the pixels are read, and a
/// signed value's sign extended from its top bit.
pub(super) fn dtype(f: &Fields) -> Result<(DType, u32)> {
    let refuse = |why: String| Err(Error::volume(f.path, format!("DICOM {why}")));
    let bits = f.required(tags::BITS_ALLOCATED, "Bits Allocated", 1)?;
    let representation = f.count(tags::PIXEL_REPRESENTATION, "Pixel Representation", 0)?;
    let signed = match representation.unwrap_or(0) {
        0 => false,
        1 => true,
        n => {
            return refuse(format!(
                "Pixel Representation {n} must be 0 (unsigned) or 1 (signed)"
            ))
        }
    };
    let stored = f
        .count(tags::BITS_STORED, "Bits Stored", 1)?
        .unwrap_or(bits);
    let high = f
        .count(tags::HIGH_BIT, "High Bit", 0)?
        .unwrap_or(stored - 1);
    if stored > bits {
        return refuse(format!(
            "Bits Stored {stored} exceeds Bits Allocated {bits}"
        ));
    }
    if high != stored - 1 {
        let why = "voxray reads values in the low bits (High Bit = Bits Stored − 1)";
        return refuse(format!("High Bit {high} with Bits Stored {stored}: {why}"));
    }
    if bits == 32 && stored < 32 {
        return refuse(format!(
            "Bits Stored {stored} of 32 allocated is not supported"
        ));
    }
    let dtype = match (bits, signed) {
        (8, false) => DType::U8,
        (8, true) => DType::I8,
        (16, false) => DType::U16,
        (16, true) => DType::I16,
        (32, false) => DType::U32,
        (32, true) => DType::I32,
        _ => return refuse(format!("Bits Allocated {bits} is not supported")),
    };
    Ok((dtype, stored))
}

/// Whether the image is MONOCHROME1 (its lowest value shown brightest);
/// refused when it is not grey (PALETTE COLOR's values index a palette).
pub(super) fn inverted(f: &Fields) -> Result<bool> {
    match string(f.obj, tags::PHOTOMETRIC_INTERPRETATION).as_str() {
        "" | "MONOCHROME2" => Ok(false),
        "MONOCHROME1" => Ok(true),
        other => Err(Error::volume(
            f.path,
            format!("DICOM Photometric Interpretation '{other}': voxray reads grey images (MONOCHROME1 or 2)"),
        )),
    }
}

/// The rescale of stored values: Rescale Slope and Intercept, then an RT
/// Dose's Dose Grid Scaling (to Gy), where the file has one.
pub(super) fn rescale(f: &Fields) -> Result<(f64, f64)> {
    let (slope, intercept) = modality_rescale(f)?;
    let Some(e) = find(f.obj, tags::DOSE_GRID_SCALING) else {
        return Ok((slope, intercept));
    };
    let why = "must be a positive number (Gy per stored unit)";
    let scale = f.numbers(e, "Dose Grid Scaling", 1, |x| x > 0.0, why)?[0];
    Ok((slope * scale, intercept * scale))
}

/// Rescale Slope and Intercept: the data set's, else (an enhanced file)
/// its shared Pixel Value Transformation, else its frames', which must
/// agree (voxray applies one per file).
fn modality_rescale(f: &Fields) -> Result<(f64, f64)> {
    let given = |o: &InMemDicomObject| {
        find(o, tags::RESCALE_SLOPE).is_some() || find(o, tags::RESCALE_INTERCEPT).is_some()
    };
    if given(f.obj) {
        return rescale_in(f, f.obj);
    }
    let shared = nested(
        f.obj,
        tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE,
        tags::PIXEL_VALUE_TRANSFORMATION_SEQUENCE,
    );
    if let Some(group) = shared.filter(|g| given(g)) {
        return rescale_in(f, group);
    }
    let frames = find(f.obj, tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE).and_then(|e| e.items());
    let transforms = frames.into_iter().flatten().filter_map(|item| {
        let group = find(item, tags::PIXEL_VALUE_TRANSFORMATION_SEQUENCE)?;
        group.items()?.first()
    });
    let mut found = transforms.map(|t| rescale_in(f, t));
    let Some(first) = found.next().transpose()? else {
        return Ok((1.0, 0.0));
    };
    for (k, other) in found.enumerate() {
        if other? != first {
            let why = format!("DICOM frame {} has another Rescale Slope/Intercept than frame 1: voxray applies one per file", k + 2);
            return Err(Error::volume(f.path, why));
        }
    }
    Ok(first)
}

/// Rescale Slope (not 0; 1 when absent) and Intercept (0) in `obj`.
fn rescale_in(f: &Fields, obj: &InMemDicomObject) -> Result<(f64, f64)> {
    let one = |tag: Tag, name: &str, default: f64| -> Result<f64> {
        match find(obj, tag) {
            None => Ok(default),
            Some(e) => f
                .numbers(e, name, 1, |_| true, "must be a finite number")
                .map(|v| v[0]),
        }
    };
    let slope = one(tags::RESCALE_SLOPE, "Rescale Slope", 1.0)?;
    if slope == 0.0 {
        return Err(Error::volume(
            f.path,
            "DICOM Rescale Slope '0' maps every pixel to one value",
        ));
    }
    Ok((
        slope,
        one(tags::RESCALE_INTERCEPT, "Rescale Intercept", 0.0)?,
    ))
}
