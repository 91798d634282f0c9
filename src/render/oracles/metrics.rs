//! Image error against a reference: RMSE, largest error, PSNR and SSIM, on
//! the premultiplied RGB a frame shows over black (what a PNG of it holds).

use crate::error::{Error, Result};
use crate::render::frame::Frame;

/// How far a frame is from its reference.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ImageError {
    /// Root-mean-square error over R, G and B.
    pub rmse: f64,
    /// Largest error of any channel of any pixel.
    pub max_abs: f64,
    /// 20·log10(1 / RMSE) in dB (peak 1); infinite for identical images.
    pub psnr: f64,
    /// Mean structural similarity of the luminance (Wang et al. 2004:
    /// 11×11 Gaussian window, σ = 1.5, K1 = 0.01, K2 = 0.03); 1 is identical.
    pub ssim: f64,
}

impl ImageError {
    /// Compares `frame` with `reference` (same size).
    pub fn between(frame: &Frame, reference: &Frame) -> Result<ImageError> {
        if (frame.width, frame.height) != (reference.width, reference.height) {
            return Err(Error::Scene(format!(
                "comparing a {}x{} frame with a {}x{} reference",
                frame.width, frame.height, reference.width, reference.height
            )));
        }
        let mut sum = 0.0;
        let mut max_abs: f64 = 0.0;
        for (p, q) in frame.pixels.iter().zip(&reference.pixels) {
            for c in 0..3 {
                let d = p[c] as f64 - q[c] as f64;
                sum += d * d;
                max_abs = max_abs.max(d.abs());
            }
        }
        let rmse = (sum / (3 * frame.pixels.len()).max(1) as f64).sqrt();
        Ok(ImageError {
            rmse,
            max_abs,
            psnr: if rmse > 0.0 {
                -20.0 * rmse.log10()
            } else {
                f64::INFINITY
            },
            ssim: ssim(
                &luminance(frame),
                &luminance(reference),
                frame.width as usize,
                frame.height as usize,
            ),
        })
    }
}

/// Rec. 709 luminance of each pixel's RGB.
fn luminance(frame: &Frame) -> Vec<f64> {
    frame
        .pixels
        .iter()
        .map(|p| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64)
        .collect()
}

/// Mean SSIM over every window position, the Gaussian window cut at the image
/// edges and renormalised (so small images still get a value).
fn ssim(a: &[f64], b: &[f64], width: usize, height: usize) -> f64 {
    const RADIUS: isize = 5;
    const SIGMA: f64 = 1.5;
    let (c1, c2) = (0.01f64.powi(2), 0.03f64.powi(2));
    let weight: Vec<f64> = (-RADIUS..=RADIUS)
        .map(|d| (-(d * d) as f64 / (2.0 * SIGMA * SIGMA)).exp())
        .collect();
    let mut total = 0.0;
    for y in 0..height as isize {
        for x in 0..width as isize {
            let (mut w_sum, mut ma, mut mb, mut aa, mut bb, mut ab) =
                (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
            for dy in -RADIUS..=RADIUS {
                let yy = y + dy;
                if yy < 0 || yy >= height as isize {
                    continue;
                }
                for dx in -RADIUS..=RADIUS {
                    let xx = x + dx;
                    if xx < 0 || xx >= width as isize {
                        continue;
                    }
                    let w = weight[(dy + RADIUS) as usize] * weight[(dx + RADIUS) as usize];
                    let i = yy as usize * width + xx as usize;
                    w_sum += w;
                    ma += w * a[i];
                    mb += w * b[i];
                    aa += w * a[i] * a[i];
                    bb += w * b[i] * b[i];
                    ab += w * a[i] * b[i];
                }
            }
            let (ma, mb) = (ma / w_sum, mb / w_sum);
            let va = (aa / w_sum - ma * ma).max(0.0);
            let vb = (bb / w_sum - mb * mb).max(0.0);
            let cov = ab / w_sum - ma * mb;
            total += ((2.0 * ma * mb + c1) * (2.0 * cov + c2))
                / ((ma * ma + mb * mb + c1) * (va + vb + c2));
        }
    }
    total / (width * height).max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(width: u32, height: u32, f: impl Fn(u32, u32) -> f32) -> Frame {
        let pixels = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| {
                let v = f(x, y);
                [v, v, v, 1.0]
            })
            .collect();
        Frame {
            width,
            height,
            pixels,
        }
    }

    /// Two flat images, pure red against pure green: no variance, so SSIM
    /// is its luminance term alone, (2·μa·μb + C1)/(μa² + μb² + C1), with
    /// μ the Rec. 709 weights 0.2126 and 0.7152 and C1 = 0.01².
    #[test]
    fn ssim_of_flat_colours_is_the_luminance_term() {
        let flat = |rgb: [f32; 3]| Frame {
            width: 13,
            height: 7,
            pixels: vec![[rgb[0], rgb[1], rgb[2], 1.0]; 91],
        };
        let e = ImageError::between(&flat([1.0, 0.0, 0.0]), &flat([0.0, 1.0, 0.0]))
            .unwrap_or_else(|e| panic!("{e}"));
        let (a, b, c1) = (0.2126, 0.7152, 1e-4);
        let expected = (2.0 * a * b + c1) / (a * a + b * b + c1);
        assert!(
            (e.ssim - expected).abs() < 1e-12,
            "{} vs {expected}",
            e.ssim
        );
        // Blue's weight, 0.0722, against black.
        let e = ImageError::between(&flat([0.0, 0.0, 1.0]), &flat([0.0; 3]))
            .unwrap_or_else(|e| panic!("{e}"));
        let expected = c1 / (0.0722f64.powi(2) + c1);
        assert!(
            (e.ssim - expected).abs() < 1e-12,
            "{} vs {expected}",
            e.ssim
        );
    }

    #[test]
    fn identical_images_are_perfect() {
        let a = frame(16, 12, |x, y| (x * y) as f32 / 200.0);
        let e = ImageError::between(&a, &a).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((e.rmse, e.max_abs), (0.0, 0.0));
        assert!(e.psnr.is_infinite() && (e.ssim - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_constant_offset_has_known_rmse_and_psnr() {
        // Every channel off by 0.1: RMSE 0.1, PSNR 20 dB; SSIM of a
        // textured image shifted by a constant stays high but below 1.
        let a = frame(32, 32, |x, y| ((x + 2 * y) % 7) as f32 / 10.0);
        let b = frame(32, 32, |x, y| ((x + 2 * y) % 7) as f32 / 10.0 + 0.1);
        let e = ImageError::between(&b, &a).unwrap_or_else(|e| panic!("{e}"));
        assert!((e.rmse - 0.1).abs() < 1e-6 && (e.max_abs - 0.1).abs() < 1e-6);
        assert!((e.psnr - 20.0).abs() < 1e-4, "{}", e.psnr);
        assert!(e.ssim > 0.8 && e.ssim < 1.0, "{}", e.ssim);
        // Noise of the same RMSE destroys structure: SSIM much lower.
        let noise = frame(32, 32, |x, y| {
            ((x + 2 * y) % 7) as f32 / 10.0 + if (x * 7 + y * 13) % 2 == 0 { 0.1 } else { -0.1 }
        });
        let n = ImageError::between(&noise, &a).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            (n.rmse - 0.1).abs() < 1e-6 && n.ssim < e.ssim,
            "{} vs {}",
            n.ssim,
            e.ssim
        );
    }
}
