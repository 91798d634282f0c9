//! A rendered frame and how it is written: PNG over a background, or EXR.

use std::path::Path;

use image::{ImageBuffer, Rgba};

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
    /// A frame of f64 pixels (the CPU oracles'), rounded to f32.
    pub fn from_f64(width: u32, height: u32, pixels: &[[f64; 4]]) -> Frame {
        Frame {
            width,
            height,
            pixels: pixels.iter().map(|c| c.map(|v| v as f32)).collect(),
        }
    }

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

    /// The bytes of an 8-bit RGB PNG over `background` carrying `text` as
    /// iTXt chunks (keyword, UTF-8 text): how a render records its parameters.
    pub fn encode_png(&self, background: [f32; 3], text: &[(&str, &str)]) -> Result<Vec<u8>> {
        encode_rgb_png((self.width, self.height), &[self.rgb(background)], text, 0)
    }

    /// The frame over `background` as 8-bit RGB bytes, row 0 first.
    pub fn rgb(&self, background: [f32; 3]) -> Vec<u8> {
        self.over(background).into_iter().flatten().collect()
    }

    /// The file bytes of `.png` (8-bit over `background`) or `.exr` (linear RGBA32F).
    pub fn encode(&self, kind: OutputKind, background: [f32; 3]) -> Result<Vec<u8>> {
        let mut bytes = std::io::Cursor::new(Vec::new());
        let encoded = match kind {
            OutputKind::Png => return self.encode_png(background, &[]),
            OutputKind::Exr => {
                let rgba: Vec<f32> = self.pixels.iter().flatten().copied().collect();
                ImageBuffer::<Rgba<f32>, _>::from_raw(self.width, self.height, rgba)
                    .map(|img| img.write_to(&mut bytes, image::ImageFormat::OpenExr))
            }
        };
        match encoded {
            Some(Ok(())) => Ok(bytes.into_inner()),
            Some(Err(e)) => Err(Error::Scene(format!("encoding the image: {e}"))),
            None => Err(Error::Internal(
                "pixel buffer does not match the image size".into(),
            )),
        }
    }

    /// Writes `.png` (over `background`) or `.exr` (linear RGBA32F), whole or
    /// not at all: a failure leaves no partial file and an old one in place.
    pub fn save(&self, path: &Path, background: [f32; 3]) -> Result<()> {
        let bytes = self.encode(OutputKind::of(path)?, background)?;
        crate::output::write_atomically(path, &bytes)
    }
}

/// The bytes of an 8-bit RGB PNG of `frames` (each `size`, as
/// [`Frame::rgb`] gives them) with `text` as iTXt chunks: one frame is a
/// still image, more an animated PNG (APNG) that loops, showing each frame
/// `delay_ms`. Viewers without APNG show the first frame.
pub fn encode_rgb_png(
    size: (u32, u32),
    frames: &[Vec<u8>],
    text: &[(&str, &str)],
    delay_ms: u16,
) -> Result<Vec<u8>> {
    let fail = |e: png::EncodingError| Error::Scene(format!("encoding the image: {e}"));
    let bytes_per_frame = size.0 as usize * size.1 as usize * 3;
    if frames.is_empty() || frames.iter().any(|f| f.len() != bytes_per_frame) {
        return Err(Error::Scene(
            "the frames of an animated PNG must share one size".into(),
        ));
    }
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, size.0, size.1);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    // fdeflate: several times faster than the default level, files
    // within a few per cent of its size on rendered images.
    encoder.set_compression(png::Compression::Fast);
    if frames.len() > 1 {
        let count = u32::try_from(frames.len())
            .map_err(|_| Error::Scene("too many frames for one PNG".into()))?;
        encoder.set_animated(count, 0).map_err(fail)?;
        encoder.set_frame_delay(delay_ms, 1000).map_err(fail)?;
    }
    for (keyword, value) in text {
        encoder
            .add_itxt_chunk(keyword.to_string(), value.to_string())
            .map_err(fail)?;
    }
    let mut writer = encoder.write_header().map_err(fail)?;
    for rgb in frames {
        writer.write_image_data(rgb).map_err(fail)?;
    }
    writer.finish().map_err(fail)?;
    Ok(bytes)
}
