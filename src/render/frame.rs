//! A rendered frame and how it is written: PNG over a background, or EXR.

use std::path::Path;

use image::{ImageBuffer, Rgb, Rgba};

use crate::error::{Error, Result};

/// Linear, premultiplied RGBA; row 0 is the top of the image.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 4]>,
}

/// The output formats, by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    Png,
    Exr,
}

impl OutputKind {
    pub fn of(path: &Path) -> Result<OutputKind> {
        match path
            .extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .as_deref()
        {
            Some("png") => Ok(OutputKind::Png),
            Some("exr") => Ok(OutputKind::Exr),
            _ => Err(Error::Output {
                path: path.to_path_buf(),
                message: "output must end in .png or .exr".into(),
            }),
        }
    }
}

impl Frame {
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 4] {
        self.pixels[(y * self.width + x) as usize]
    }

    /// 8-bit RGB of the frame composited over `background` (linear values, no gamma).
    pub fn over(&self, background: [f32; 3]) -> Vec<[u8; 3]> {
        self.pixels
            .iter()
            .map(|p| {
                [0, 1, 2].map(|c| {
                    let v = p[c] + (1.0 - p[3]) * background[c];
                    (v.clamp(0.0, 1.0) * 255.0).round() as u8
                })
            })
            .collect()
    }

    /// Writes `.png` (over `background`) or `.exr` (linear RGBA32F). On failure
    /// no partial file is left behind.
    pub fn save(&self, path: &Path, background: [f32; 3]) -> Result<()> {
        let kind = OutputKind::of(path)?;
        let result = match kind {
            OutputKind::Png => {
                let rgb: Vec<u8> = self.over(background).into_iter().flatten().collect();
                ImageBuffer::<Rgb<u8>, _>::from_raw(self.width, self.height, rgb)
                    .map(|img| img.save(path))
            }
            OutputKind::Exr => {
                let rgba: Vec<f32> = self.pixels.iter().flatten().copied().collect();
                ImageBuffer::<Rgba<f32>, _>::from_raw(self.width, self.height, rgba)
                    .map(|img| img.save(path))
            }
        };
        let failure = match result {
            Some(Ok(())) => return Ok(()),
            Some(Err(e)) => e.to_string(),
            None => "pixel buffer does not match the image size".to_string(),
        };
        let _ = std::fs::remove_file(path);
        Err(Error::Output {
            path: path.to_path_buf(),
            message: failure,
        })
    }
}
