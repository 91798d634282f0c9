//! What a scene shows when the user says nothing: the transfer function,
//! its window and the iso value, chosen from the data's histogram.

use std::path::Path;

use crate::render::{Classification, Mode, TransferFunction};
use crate::volume::histogram::Histogram;
use crate::volume::{Phantom, Share, Voxels};
use anyhow::{bail, Result};

use super::{tf_file, SceneArgs};

/// What a scene is resolved over: the volume, its histogram, the phantom
/// it is, a TF given as control points (by a host) instead of `--tf`, and
/// the processes that share passes over the volume (`mpirun`).
pub struct Over<'a> {
    pub volume: &'a dyn Voxels,
    pub share: &'a dyn Share,
    pub histogram: &'a Histogram,
    pub phantom: Option<Phantom>,
    pub tf: Option<&'a TransferFunction>,
}

/// What a scene shows when the user says nothing: the TF (and its window)
/// and the iso value, chosen from the data's histogram, with why.
pub struct Defaults {
    pub tf: TransferFunction,
    /// The TF's name (a preset) or file, as `--stats` reports it.
    pub tf_name: String,
    pub window: (f64, f64),
    pub iso: f64,
    pub classification: Classification,
    /// What was derived rather than given, one phrase each.
    pub chosen: Vec<String>,
}

/// Whether values look like CT in Hounsfield units: air near −1000 and
/// bone or contrast above +300 both present.
fn looks_like_ct(h: &Histogram) -> bool {
    h.lo <= -900.0 && h.lo >= -3100.0 && h.percentile(0.999) >= 300.0
}

pub(super) fn defaults(args: &SceneArgs, mode: Mode, over: &Over) -> Result<Defaults> {
    let (volume, h, phantom) = (over.volume, over.histogram, over.phantom);
    let mut chosen = Vec::new();
    let robust = (h.percentile(0.005), h.percentile(0.995));
    let robust = if robust.1 > robust.0 {
        robust
    } else {
        volume.value_range()
    };
    let ct = looks_like_ct(h);
    let tf_name = match (args.tf.as_deref(), mode, phantom) {
        _ if over.tf.is_some() => "points".into(),
        (Some(name), _, _) => name.to_string(),
        (None, Mode::Iso, _) => "white".into(),
        (None, Mode::Composite, Some(Phantom::Head)) => "head".into(),
        (None, Mode::Composite, None)
            if ct && args.window.or(args.level).is_none() && args.tf2d.is_none() =>
        {
            chosen.push("--tf ct-bone (values look like CT in HU)".into());
            "ct-bone".into()
        }
        _ => "gray".into(),
    };
    // The grey ramp is the one TF a window shapes (presets have values of their own).
    let ramp = matches!(tf_name.as_str(), "gray" | "grey");
    let window = match (args.window.or(args.level), mode) {
        (Some([lo, hi]), _) => (lo, hi),
        (None, Mode::Distance) => {
            let e = volume.extent();
            (0.0, (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt())
        }
        // A composite ramp starts where the object does (Otsu's split of
        // background from foreground), else it fogs the whole box.
        (None, Mode::Composite) if ramp && phantom.is_none() => {
            let w = (h.otsu(), robust.1);
            let w = if w.1 > w.0 { w } else { robust };
            chosen.push(format!(
                "--window {:.6},{:.6} (Otsu threshold to the 99.5th percentile)",
                w.0, w.1
            ));
            w
        }
        // A MIP shows ray maxima, a MinIP minima: the window keeps the far
        // end of the range (no saturated plateau) and drops outliers at the
        // near one; an average (a DRR) spans the bulk of the values.
        (None, Mode::Mip | Mode::Minip | Mode::Average) if ramp && phantom.is_none() => {
            let (w, why) = match mode {
                Mode::Mip => ((robust.0, h.hi), "0.5th percentile to the maximum"),
                Mode::Minip => ((h.lo, robust.1), "minimum to the 99.5th percentile"),
                _ => (robust, "0.5th to 99.5th percentile"),
            };
            chosen.push(format!("--window {:.6},{:.6} ({why})", w.0, w.1));
            w
        }
        (None, _) => volume.value_range(),
    };
    let iso = match (args.iso, volume.natural_iso()) {
        (Some(v), _) | (None, Some(v)) => v,
        (None, None) => {
            let v = h.otsu();
            if matches!(mode, Mode::Iso | Mode::Distance) {
                chosen.push(format!("--iso {v:.6} (Otsu threshold)"));
            }
            v
        }
    };
    let classification = classification(args, mode, &tf_name, &mut chosen);
    let mut tf = match over.tf {
        Some(tf) => tf.clone(),
        None => resolve_tf(&tf_name, window)?,
    };
    // A window on a TF with values of its own rescales them: its first to
    // last point onto LO..HI, as ParaView's "rescale transfer function".
    if let (Some([lo, hi]), false) = (args.window.or(args.level), ramp) {
        let (a, b) = tf.domain();
        tf.points
            .iter_mut()
            .for_each(|p| p.value = lo + (p.value - a) * (hi - lo) / (b - a));
    }
    if let Some(shift) = args.shift {
        tf.points.iter_mut().for_each(|p| p.value += shift);
    }
    Ok(Defaults {
        tf,
        tf_name,
        window,
        iso,
        classification,
        chosen,
    })
}

/// Post-classification samples α(s(x)) every step: where the value changes
/// across one step by more than a band of the TF, it aliases the band into
/// wood-grain rings. The head preset's bands are 40–50 HU wide, and the
/// head's edges change by ~120 HU per default step, so it is pre-integrated
/// (5.7× less error than post at δ ½: README, "Defaults without rings").
/// Slicer's presets ramp over ≥ 600 HU and keep post, 1.6–2.2× faster.
fn classification(
    args: &SceneArgs,
    mode: Mode,
    tf_name: &str,
    chosen: &mut Vec<String>,
) -> Classification {
    match args.classification {
        Some(c) => c,
        None if mode == Mode::Composite && tf_name == "head" && args.tf2d.is_none() => {
            if args.tolerance.is_some() {
                return Classification::Preint; // --tolerance chooses, and says so
            }
            chosen.push(
                "--classification preint (the head preset's thin bands would alias into rings)"
                    .into(),
            );
            Classification::Preint
        }
        None => Classification::Post,
    }
}

/// A preset by name, else a JSON file.
pub(super) fn resolve_tf(name: &str, window: (f64, f64)) -> Result<TransferFunction> {
    if let Some(tf) = TransferFunction::preset(name, window) {
        return Ok(tf);
    }
    // A file, perhaps with #NAME picking one entry of a presets file.
    let file = tf_file(name);
    if file.extension().is_some_and(|e| e == "json" || e == "xml") || file.exists() {
        return Ok(TransferFunction::load(Path::new(name))?);
    }
    let names: Vec<String> = crate::render::transfer::preset_names()
        .into_iter()
        .map(|p| p.0)
        .collect();
    let nearest = names
        .iter()
        .map(|n| (strsim::damerau_levenshtein(&name.to_lowercase(), n), n))
        .min()
        .filter(|(d, _)| *d <= 3)
        .map_or(String::new(), |(_, n)| format!("did you mean {n}? "));
    bail!(
        "--tf '{name}' is neither a preset nor a TF file (voxray or ParaView JSON, Slicer presets.xml#NAME); {nearest}`voxray tf --list` lists the presets"
    )
}
