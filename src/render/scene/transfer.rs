//! Transfer functions: piecewise-linear RGBA over data values, presets, and
//! the lookup table the shaders sample.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Entries in the baked lookup table (the guaranteed maxImageDimension1D).
pub const LUT_SIZE: usize = 4096;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControlPoint {
    pub value: f64,
    /// Linear colour, and opacity per voxel length δ₀.
    pub rgba: [f64; 4],
}

/// Control points with ascending values; constant beyond both ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransferFunction {
    pub points: Vec<ControlPoint>,
}

/// voxray's own presets, with where their numbers came from; Slicer's
/// follow in [`crate::render::presets`]. `ct-skin` is Slicer's CT-Soft-Tissue.
pub const OWN_PRESETS: [(&str, &str); 4] = [
    (
        "gray",
        "linear ramp of colour and opacity over --window (default: the data range)",
    ),
    ("white", "constant white, opaque: iso-surfaces"),
    (
        "ct-skin",
        "3D Slicer presets.xml 'CT-Soft-Tissue' (opaque from -160 HU: the skin)",
    ),
    (
        "head",
        "voxray's own preset for the built-in head: skin veil over bone",
    ),
];

/// Every preset name `--tf` takes, with its source: voxray's and Slicer's
/// (lower case; Slicer's own spelling works too).
pub fn preset_names() -> Vec<(String, String)> {
    OWN_PRESETS
        .iter()
        .map(|(n, s)| (n.to_string(), s.to_string()))
        .chain(crate::render::presets::SLICER.iter().map(|p| {
            (
                p.name.to_lowercase(),
                format!("3D Slicer presets.xml '{}'", p.name),
            )
        }))
        .collect()
}

/// Builds points from Slicer's flat lists: opacity `x a …`, colour `x r g b …`.
/// Every knot of either list becomes a point, so none moves.
pub(crate) fn slicer(opacity: &[f64], color: &[f64]) -> TransferFunction {
    let mut values: Vec<f64> = opacity
        .chunks(2)
        .map(|c| c[0])
        .chain(color.chunks(4).map(|c| c[0]))
        .collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    let lerp_table = |table: &[f64], stride: usize, v: f64, k: usize| -> f64 {
        let rows: Vec<&[f64]> = table.chunks(stride).collect();
        piecewise(rows.len(), |i| rows[i][0], |i| rows[i][1 + k], v)
    };
    let points = values
        .into_iter()
        .map(|v| ControlPoint {
            value: v,
            rgba: [
                lerp_table(color, 4, v, 0),
                lerp_table(color, 4, v, 1),
                lerp_table(color, 4, v, 2),
                lerp_table(opacity, 2, v, 0),
            ],
        })
        .collect();
    TransferFunction { points }
}

/// Piecewise-linear interpolation over `n` knots, constant beyond the ends.
fn piecewise(n: usize, x: impl Fn(usize) -> f64, y: impl Fn(usize) -> f64, v: f64) -> f64 {
    if n == 0 {
        return 0.0;
    }
    if v <= x(0) {
        return y(0);
    }
    for i in 1..n {
        if v <= x(i) {
            let (x0, x1) = (x(i - 1), x(i));
            let f = if x1 > x0 { (v - x0) / (x1 - x0) } else { 1.0 };
            // This form returns the knots' values exactly at f = 0 and f = 1.
            return y(i - 1) * (1.0 - f) + y(i) * f;
        }
    }
    y(n - 1)
}

impl TransferFunction {
    /// A linear ramp of grey and opacity from 0 at `lo` to 1 at `hi`.
    pub fn gray(lo: f64, hi: f64) -> TransferFunction {
        TransferFunction {
            points: vec![
                ControlPoint {
                    value: lo,
                    rgba: [0.0; 4],
                },
                ControlPoint {
                    value: hi,
                    rgba: [1.0; 4],
                },
            ],
        }
    }

    /// A named preset; `window` sets the ramp of `gray`.
    pub fn preset(name: &str, window: (f64, f64)) -> Option<TransferFunction> {
        Some(match name {
            "gray" | "grey" => TransferFunction::gray(window.0, window.1),
            "white" => TransferFunction {
                points: vec![ControlPoint {
                    value: 0.0,
                    rgba: [1.0; 4],
                }],
            },
            "ct-skin" => crate::render::presets::find("CT-Soft-Tissue")?.transfer_function(),
            "head" => TransferFunction {
                points: vec![
                    cp(-1000.0, [0.0, 0.0, 0.0, 0.0]),
                    cp(-400.0, [0.9, 0.65, 0.55, 0.0]),
                    cp(-150.0, [0.9, 0.65, 0.55, 0.015]),
                    cp(0.0, [0.9, 0.65, 0.55, 0.015]),
                    cp(40.0, [0.9, 0.3, 0.25, 0.0]),
                    cp(90.0, [0.9, 0.2, 0.15, 0.6]),
                    cp(140.0, [0.9, 0.2, 0.15, 0.0]),
                    cp(300.0, [0.95, 0.9, 0.8, 0.0]),
                    cp(1000.0, [1.0, 0.97, 0.9, 0.3]),
                ],
            },
            other => crate::render::presets::find(other)?.transfer_function(),
        })
    }

    /// Parses the JSON file format and checks it.
    pub fn from_json(text: &str) -> Result<TransferFunction> {
        let tf: TransferFunction =
            serde_json::from_str(text).map_err(|e| Error::TransferFunction(e.to_string()))?;
        tf.validate()?;
        Ok(tf)
    }

    /// Reads a TF file: voxray's JSON, a ParaView colour-map JSON (RGBPoints
    /// and opacity Points), or a 3D Slicer presets file (`presets.xml#CT-Bone`
    /// picks one VolumeProperty by name; without `#NAME` the file must hold one).
    pub fn load(path: &Path) -> Result<TransferFunction> {
        let text = path.to_string_lossy();
        let (file, name) = match text.rsplit_once('#') {
            Some((f, n)) => (Path::new(f), Some(n)),
            None => (path, None),
        };
        let content = crate::input::read_text(file, crate::input::MAX_TEXT_BYTES)?;
        let located = |e: Error| {
            Error::TransferFunction(format!(
                "{}: {}",
                path.display(),
                e.to_string().trim_start_matches("transfer function: ")
            ))
        };
        let tf = if content.trim_start().starts_with('<') {
            crate::render::scene::transfer_import::slicer_presets(&content, name)
        } else if content.contains("\"RGBPoints\"") {
            crate::render::scene::transfer_import::paraview(&content, name)
        } else {
            TransferFunction::from_json(&content)
        };
        tf.and_then(|tf| tf.validate().map(|()| tf))
            .map_err(located)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    pub fn validate(&self) -> Result<()> {
        if self.points.is_empty() {
            return Err(Error::TransferFunction("no control points".into()));
        }
        for p in &self.points {
            if !p.value.is_finite() || p.rgba.iter().any(|c| !c.is_finite() || *c < 0.0) {
                return Err(Error::TransferFunction(format!(
                    "point at {} has a non-finite value or negative colour",
                    p.value
                )));
            }
            if p.rgba[3] > 1.0 {
                return Err(Error::TransferFunction(format!(
                    "opacity {} at {} is over 1",
                    p.rgba[3], p.value
                )));
            }
        }
        for w in self.points.windows(2) {
            if w[1].value < w[0].value {
                return Err(Error::TransferFunction(format!(
                    "values must ascend ({} then {})",
                    w[0].value, w[1].value
                )));
            }
        }
        Ok(())
    }

    /// The exact RGBA at data value `v`.
    pub fn eval(&self, v: f64) -> [f64; 4] {
        let p = &self.points;
        [0, 1, 2, 3].map(|k| piecewise(p.len(), |i| p[i].value, |i| p[i].rgba[k], v))
    }

    /// The data values the table spans: first to last control point, widened
    /// to a unit span when they coincide.
    pub fn domain(&self) -> (f64, f64) {
        let lo = self.points.first().map_or(0.0, |p| p.value);
        let hi = self.points.last().map_or(1.0, |p| p.value);
        if hi > lo {
            (lo, hi)
        } else {
            (lo, lo + 1.0)
        }
    }

    /// The lookup table: `entries` (≥ 2) spanning `domain()` end to end.
    /// With `step` (in voxels) the opacity is corrected for that step,
    /// α' = 1 − (1 − α)^step, so the shader needs no `pow` per sample.
    pub fn bake(&self, step: Option<f64>, entries: u32) -> Vec<[f64; 4]> {
        let (lo, hi) = self.domain();
        let last = entries.max(2) - 1;
        (0..=last)
            .map(|i| {
                let v = lo + (hi - lo) * i as f64 / last as f64;
                let mut c = self.eval(v);
                if let Some(step) = step {
                    c[3] = 1.0 - (1.0 - c[3].min(1.0)).powf(step);
                }
                c
            })
            .collect()
    }
}

fn cp(value: f64, rgba: [f64; 4]) -> ControlPoint {
    ControlPoint { value, rgba }
}

/// Linear interpolation in a baked table at table coordinate `u` ∈ [0, 1],
/// as the shader's exact lookup does it.
pub fn lookup(table: &[[f64; 4]], u: f64) -> [f64; 4] {
    let x = u.clamp(0.0, 1.0) * (table.len() - 1) as f64;
    let i = (x.floor() as usize).min(table.len() - 1);
    let j = (i + 1).min(table.len() - 1);
    let f = x - i as f64;
    [0, 1, 2, 3].map(|k| table[i][k] * (1.0 - f) + table[j][k] * f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A step at one value (two points at 5: blue at and below, red above)
    /// gets a unit-wide table, 5 to 6, blue at its first entry (values ≤ 5
    /// clamp there) and red at its last (values ≥ 6).
    #[test]
    fn coincident_points_widen_the_domain() {
        let (blue, red) = ([0.0, 0.0, 1.0, 1.0], [1.0, 0.0, 0.0, 1.0]);
        let step = TransferFunction {
            points: vec![cp(5.0, blue), cp(5.0, red)],
        };
        assert_eq!(step.domain(), (5.0, 6.0));
        let table = step.bake(None, LUT_SIZE as u32);
        assert_eq!(table[0], blue);
        assert_eq!(table[LUT_SIZE - 1], red);
        assert_eq!(step.eval(4.0), blue);
        assert_eq!(step.eval(5.5), red);
        let ramp = TransferFunction::gray(-2.0, 3.0);
        assert_eq!(ramp.domain(), (-2.0, 3.0));
    }
}
