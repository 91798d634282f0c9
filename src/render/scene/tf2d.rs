//! Two-dimensional transfer functions over (value, gradient magnitude)
//! (Kniss et al.'s classification domain): colour and opacity per value
//! *and* per |∇v|, so boundaries between materials can be picked apart from
//! their interiors. Read from JSON — 1D TFs at given gradient magnitudes
//! ("bands"), linear in between — or from a PNG (x: value, y: |∇v| from the
//! bottom, RGBA8) named by a small JSON; baked to a 2D RGBA32F table.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::render::transfer::TransferFunction;

/// Table columns (value axis) when built from bands.
const BAND_COLUMNS: usize = 1024;
/// Table rows (gradient axis) when built from bands.
const BAND_ROWS: usize = 128;

/// A sampled 2D TF: `rows` × `columns` RGBA, row 0 at |∇v| = 0, column 0 at
/// the value range's start; opacity per voxel length like the 1D TF's.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction2D {
    pub value_range: (f64, f64),
    /// |∇v| of the last row, data units per world unit.
    pub gradient_max: f64,
    pub columns: usize,
    pub rows: usize,
    pub rgba: Vec<[f64; 4]>,
}

#[derive(Deserialize)]
struct Band {
    gradient: f64,
    points: Vec<crate::render::transfer::ControlPoint>,
}

#[derive(Deserialize)]
struct BandsFile {
    gradient_range: [f64; 2],
    bands: Vec<Band>,
}

#[derive(Deserialize)]
struct ImageFile {
    image: String,
    value_range: [f64; 2],
    gradient_range: [f64; 2],
}

fn invalid(message: impl Into<String>) -> Error {
    Error::TransferFunction(format!("2D TF: {}", message.into()))
}

impl TransferFunction2D {
    /// Reads the JSON form (bands, or an image with its ranges).
    pub fn load(path: &Path) -> Result<TransferFunction2D> {
        let text = crate::input::read_text(path, crate::input::MAX_TEXT_BYTES)?;
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| invalid(format!("{}: {e}", path.display())))?;
        if value.get("bands").is_none() && value.get("image").is_none() {
            return Err(invalid(format!(
                "{}: expected {{\"gradient_range\", \"bands\"}} or {{\"image\", \"value_range\", \"gradient_range\"}} (a 1D TF goes to --tf)",
                path.display()
            )));
        }
        let located = |e: serde_json::Error| invalid(format!("{}: {e}", path.display()));
        let tf = if value.get("bands").is_some() {
            let f: BandsFile = serde_json::from_value(value).map_err(located)?;
            Self::from_bands(f.gradient_range[1], f.bands)?
        } else {
            let f: ImageFile = serde_json::from_value(value).map_err(located)?;
            let png = path.parent().unwrap_or(Path::new(".")).join(f.image);
            Self::from_png(
                &png,
                (f.value_range[0], f.value_range[1]),
                f.gradient_range[1],
            )?
        };
        tf.validate()?;
        Ok(tf)
    }

    /// Each band a 1D TF at its |∇v|; rows between bands interpolate
    /// linearly, beyond them repeat the nearest. The value axis spans all
    /// bands' points.
    fn from_bands(gradient_max: f64, mut bands: Vec<Band>) -> Result<TransferFunction2D> {
        if bands.is_empty() {
            return Err(invalid("no bands"));
        }
        bands.sort_by(|a, b| a.gradient.total_cmp(&b.gradient));
        let tfs: Vec<(f64, TransferFunction)> = bands
            .into_iter()
            .map(|b| {
                let tf = TransferFunction { points: b.points };
                tf.validate().map(|_| (b.gradient, tf))
            })
            .collect::<Result<_>>()?;
        let lo = tfs
            .iter()
            .map(|(_, t)| t.domain().0)
            .fold(f64::INFINITY, f64::min);
        let hi = tfs
            .iter()
            .map(|(_, t)| t.domain().1)
            .fold(f64::NEG_INFINITY, f64::max);
        let hi = if hi > lo { hi } else { lo + 1.0 };
        let mut rgba = Vec::with_capacity(BAND_COLUMNS * BAND_ROWS);
        for row in 0..BAND_ROWS {
            let g = gradient_max * row as f64 / (BAND_ROWS - 1) as f64;
            let above = tfs
                .iter()
                .position(|(bg, _)| *bg >= g)
                .unwrap_or(tfs.len() - 1);
            let below = above.saturating_sub(1);
            let (g0, g1) = (tfs[below].0, tfs[above].0);
            let f = if g1 > g0 {
                ((g - g0) / (g1 - g0)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            for col in 0..BAND_COLUMNS {
                let v = lo + (hi - lo) * col as f64 / (BAND_COLUMNS - 1) as f64;
                let (a, b) = (tfs[below].1.eval(v), tfs[above].1.eval(v));
                rgba.push([0, 1, 2, 3].map(|k| a[k] * (1.0 - f) + b[k] * f));
            }
        }
        Ok(TransferFunction2D {
            value_range: (lo, hi),
            gradient_max,
            columns: BAND_COLUMNS,
            rows: BAND_ROWS,
            rgba,
        })
    }

    /// An RGBA PNG: x runs over `value_range`, y from |∇v| = 0 at the bottom
    /// to `gradient_max` at the top; colour is linear, alpha the opacity.
    fn from_png(
        path: &Path,
        value_range: (f64, f64),
        gradient_max: f64,
    ) -> Result<TransferFunction2D> {
        drop(crate::input::open_regular(path)?);
        let img = image::open(path)
            .map_err(|e| invalid(format!("{}: {e}", path.display())))?
            .to_rgba8();
        let (w, h) = img.dimensions();
        if w < 2 || h < 2 || w > 4096 || h > 4096 {
            return Err(invalid(format!(
                "{}: {w}x{h}, each side must be 2..=4096",
                path.display()
            )));
        }
        let mut rgba = Vec::with_capacity((w * h) as usize);
        for row in 0..h {
            for col in 0..w {
                let p = img.get_pixel(col, h - 1 - row).0;
                rgba.push(p.map(|c| c as f64 / 255.0));
            }
        }
        Ok(TransferFunction2D {
            value_range,
            gradient_max,
            columns: w as usize,
            rows: h as usize,
            rgba,
        })
    }

    pub fn validate(&self) -> Result<()> {
        let (lo, hi) = self.value_range;
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err(invalid(format!("value range [{lo}, {hi}] must ascend")));
        }
        if !(self.gradient_max.is_finite() && self.gradient_max > 0.0) {
            return Err(invalid("gradient range must end above 0"));
        }
        if self.rgba.len() != self.rows * self.columns
            || self.rgba.iter().flatten().any(|c| !(0.0..=1.0).contains(c))
        {
            return Err(invalid("colours and opacities must be in [0, 1]"));
        }
        Ok(())
    }

    /// The table with opacity corrected for `step` voxels, RGBA, row by row.
    pub fn bake(&self, step: f64) -> Vec<[f64; 4]> {
        self.rgba
            .iter()
            .map(|&[r, g, b, a]| [r, g, b, 1.0 - (1.0 - a.min(1.0)).powf(step)])
            .collect()
    }

    /// Per value column, the largest baked opacity over every gradient: what
    /// empty-space skipping may assume of a brick whose values it knows.
    pub fn alpha_over_gradients(baked: &[[f64; 4]], columns: usize) -> Vec<[f64; 4]> {
        (0..columns)
            .map(|col| {
                let a = baked
                    .iter()
                    .skip(col)
                    .step_by(columns)
                    .map(|c| c[3])
                    .fold(0.0, f64::max);
                [0.0, 0.0, 0.0, a]
            })
            .collect()
    }
}
