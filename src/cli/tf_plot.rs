//! `voxray tf … -o tf.png`: a transfer function drawn over a volume's
//! histogram, so a user sees what the TF will pick before rendering.
//!
//! The x axis spans the volume's range (or the TF's points without a
//! volume). Grey bars: the histogram, log-scaled. White curve: opacity.
//! Bottom strip: the TF colour. No text, so no font is needed.

use std::path::Path;

use crate::render::TransferFunction;
use crate::volume::Volume;
use anyhow::{Context, Result};
use image::{Rgb, RgbImage};

const WIDTH: u32 = 512;
const HEIGHT: u32 = 256;
/// Rows of the colour strip at the bottom.
const STRIP: u32 = 24;

pub fn write(tf: &TransferFunction, volume: Option<&Volume>, path: &Path) -> Result<()> {
    let (lo, hi) = match volume {
        Some(v) => v.value_range(),
        None => tf.domain(),
    };
    let hi = if hi > lo { hi } else { lo + 1.0 };
    let value_at = |x: u32| lo + (hi - lo) * (x as f64 + 0.5) / WIDTH as f64;
    let plot = HEIGHT - STRIP;
    let mut img = RgbImage::from_pixel(WIDTH, HEIGHT, Rgb([24, 24, 32]));

    if let Some(v) = volume {
        let mut bins = vec![0u64; WIDTH as usize];
        for &s in &v.data {
            let b = (((s as f64 - lo) / (hi - lo)) * WIDTH as f64) as usize;
            bins[b.min(WIDTH as usize - 1)] += 1;
        }
        let top = bins
            .iter()
            .map(|&c| ((c + 1) as f64).ln())
            .fold(0.0, f64::max);
        for (x, &c) in bins.iter().enumerate() {
            let h = (((c + 1) as f64).ln() / top.max(1e-9) * (plot - 1) as f64) as u32;
            for y in plot - h..plot {
                img.put_pixel(x as u32, y, Rgb([90, 90, 100]));
            }
        }
    }
    let mut last: Option<u32> = None;
    for x in 0..WIDTH {
        let c = tf.eval(value_at(x));
        let y = plot - 1 - (c[3].clamp(0.0, 1.0) * (plot - 1) as f64).round() as u32;
        // Join consecutive points so steep ramps stay connected.
        let (a, b) = match last {
            Some(p) => (p.min(y), p.max(y)),
            None => (y, y),
        };
        for yy in a..=b {
            img.put_pixel(x, yy, Rgb([255, 255, 255]));
        }
        last = Some(y);
        let rgb = Rgb([0, 1, 2].map(|k| (c[k].clamp(0.0, 1.0) * 255.0).round() as u8));
        for y in plot..HEIGHT {
            img.put_pixel(x, y, rgb);
        }
    }
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png)
        .context("encoding the TF picture")?;
    Ok(crate::output::write_atomically(path, &png.into_inner())?)
}
