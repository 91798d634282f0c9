//! Uploads: host data into device images, through a staging buffer or, on
//! unified memory, written in place.

use std::sync::Arc;

use super::OneOff;
use crate::error::Result;
use crate::render::texels::{self, Normalization, TexelFormat};
use crate::vk::{
    AccessFlags, Buffer, BufferUsageFlags, Device, Format, Image, ImageDesc, ImageLayout,
    ImageUsageFlags, PipelineStageFlags, Recorder, Transition,
};
use crate::volume::Volume;

const TO_TRANSFER_DST: Transition = Transition {
    old: ImageLayout::UNDEFINED,
    new: ImageLayout::TRANSFER_DST_OPTIMAL,
    src_stage: PipelineStageFlags::TOP_OF_PIPE,
    src_access: AccessFlags::empty(),
    dst_stage: PipelineStageFlags::TRANSFER,
    dst_access: AccessFlags::TRANSFER_WRITE,
};

const TO_SHADER_READ: Transition = Transition {
    old: ImageLayout::TRANSFER_DST_OPTIMAL,
    new: ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    src_stage: PipelineStageFlags::TRANSFER,
    src_access: AccessFlags::TRANSFER_WRITE,
    dst_stage: PipelineStageFlags::COMPUTE_SHADER,
    dst_access: AccessFlags::SHADER_READ,
};

/// Records the copy of `staging` into `image` and leaves it ready for shader reads.
pub fn record_copy<'a>(
    rec: &mut Recorder<'a>,
    staging: &'a Buffer,
    image: &'a Image,
) -> Result<()> {
    rec.transition(image, TO_TRANSFER_DST);
    rec.copy_buffer_to_image(staging, image)?;
    rec.transition(image, TO_SHADER_READ);
    Ok(())
}

/// The same, handing the staging buffer to the recorder to free after the submission.
pub fn record_staged<'a>(rec: &mut Recorder<'a>, staging: Buffer, image: &'a Image) -> Result<()> {
    rec.transition(image, TO_TRANSFER_DST);
    rec.copy_owned_buffer_to_image(staging, image)?;
    rec.transition(image, TO_SHADER_READ);
    Ok(())
}

/// An image with its texels on the way: in a staging buffer, or already
/// written in place by the host (unified memory), needing only a layout
/// transition.
pub struct Upload {
    pub image: Image,
    pub staging: Option<Buffer>,
}

impl Upload {
    /// Records what makes the image readable by shaders; the staging buffer
    /// goes to the recorder.
    pub fn record<'a>(
        image: &'a Image,
        staging: Option<Buffer>,
        rec: &mut Recorder<'a>,
    ) -> Result<()> {
        match staging {
            Some(staging) => record_staged(rec, staging, image),
            None => {
                rec.transition(
                    image,
                    Transition {
                        old: ImageLayout::PREINITIALIZED,
                        new: ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                        src_stage: PipelineStageFlags::HOST,
                        src_access: AccessFlags::HOST_WRITE,
                        dst_stage: PipelineStageFlags::COMPUTE_SHADER,
                        dst_access: AccessFlags::SHADER_READ,
                    },
                );
                Ok(())
            }
        }
    }

    /// Bytes of staging memory the upload takes (0 in place).
    pub fn staging_bytes(&self) -> u64 {
        self.staging.as_ref().map_or(0, Buffer::size)
    }
}

/// A sampled volume image filled row by row (`fill(row, bytes)`, row = z·height + y):
/// in place where the device shares memory with the host, else staged.
pub fn volume_image(
    device: &Arc<Device>,
    desc: ImageDesc,
    what: &str,
    mut fill: impl FnMut(usize, &mut [u8]),
) -> Result<Upload> {
    if device.unified_memory() {
        let sampled = ImageDesc {
            usage: desc.usage | ImageUsageFlags::SAMPLED,
            ..desc
        };
        if let Some(mut image) = Image::new_host_written(device, sampled, what)? {
            if image.write_rows(&mut fill) {
                return Ok(Upload {
                    image,
                    staging: None,
                });
            }
        }
    }
    let row_bytes = (desc.extent[0] as u64 * desc.texel_bytes()) as usize;
    let (image, staging) = staged_image(device, desc, what, |bytes| {
        for (row, chunk) in bytes.chunks_exact_mut(row_bytes).enumerate() {
            fill(row, chunk);
        }
    })?;
    Ok(Upload {
        image,
        staging: Some(staging),
    })
}

/// A sampled image plus the filled staging buffer its upload reads from.
/// `fill` writes the tightly packed texels straight into mapped memory, so
/// no second host copy of the data is made.
pub fn staged_image(
    device: &Arc<Device>,
    desc: ImageDesc,
    what: &str,
    fill: impl FnOnce(&mut [u8]),
) -> Result<(Image, Buffer)> {
    let desc = ImageDesc {
        usage: desc.usage | ImageUsageFlags::SAMPLED | ImageUsageFlags::TRANSFER_DST,
        ..desc
    };
    // The image first: its limit checks fail before the staging memory is taken.
    let image = Image::new(device, desc, what)?;
    let mut staging = Buffer::host(
        device,
        desc.bytes(),
        BufferUsageFlags::TRANSFER_SRC,
        &format!("staging for {what}"),
    )?;
    fill(staging.contents_mut());
    Ok((image, staging))
}

/// Writes RGBA f64 texels as RGBA32F bytes.
pub fn write_rgba32f(bytes: &mut [u8], texels: &[[f64; 4]]) {
    for (dst, v) in bytes.chunks_exact_mut(4).zip(texels.iter().flatten()) {
        dst.copy_from_slice(&(*v as f32).to_le_bytes());
    }
}

/// The transfer-function table as a 1D RGBA32F image with its staging
/// buffer, kept from frame to frame: each frame writes the staging buffer
/// and records the copy.
pub struct TableImage {
    pub image: Image,
    staging: Buffer,
}

impl TableImage {
    pub fn new(device: &Arc<Device>, len: usize) -> Result<TableImage> {
        let desc = ImageDesc::table(
            len as u32,
            Format::R32G32B32A32_SFLOAT,
            ImageUsageFlags::SAMPLED,
        );
        let (image, staging) = staged_image(device, desc, "transfer-function table", |_| {})?;
        Ok(TableImage { image, staging })
    }

    /// Entries the table holds.
    pub fn len(&self) -> usize {
        self.image.desc.extent[0] as usize
    }

    /// Whether the table holds no entry (never: tables have at least two).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes `table` for the next recorded upload (between submissions);
    /// it must have the image's length (the shaders are told it).
    pub fn write(&mut self, table: &[[f64; 4]]) -> Result<()> {
        if table.len() != self.len() {
            return Err(crate::Error::Internal(format!(
                "a TF table of {} entries for an image of {}",
                table.len(),
                self.len()
            )));
        }
        write_rgba32f(self.staging.contents_mut(), table);
        Ok(())
    }

    pub fn record<'a>(&'a self, rec: &mut Recorder<'a>) -> Result<()> {
        record_copy(rec, &self.staging, &self.image)
    }
}

/// The value texture and what it was made from.
pub struct ValueTexture {
    pub image: Image,
    pub spacing: [f64; 3],
    pub norm: Normalization,
    pub format: TexelFormat,
    /// Whether every texel is an R32F k / span for an integer k = v − lo
    /// ≤ R16_STEPS (integer values, an integer minimum, a span within
    /// R16_STEPS): what exact integration can hold in R16 words exactly
    /// (voxels.rs). Not looked for in R16 textures.
    pub integer_steps: bool,
    pub upload_ms: f64,
    /// Staging memory the upload took (0 when written in place).
    pub staging_bytes: u64,
}

impl ValueTexture {
    /// Voxels per axis.
    pub fn dims(&self) -> [u32; 3] {
        self.image.desc.extent
    }

    /// The value texture of `volume`, normalised by `norm` (the volume's
    /// own, or a whole volume's for one of its pieces), uploaded and ready
    /// for shader reads.
    pub fn upload(
        device: &Arc<Device>,
        volume: &Volume,
        format: Option<TexelFormat>,
        norm: Normalization,
    ) -> Result<ValueTexture> {
        let format = texels::choose_format(device, volume, format)?;
        // TRANSFER_SRC: exact integration copies the texels into a buffer (voxels.rs).
        let usage = ImageUsageFlags::SAMPLED | ImageUsageFlags::TRANSFER_SRC;
        let desc = ImageDesc::volume(volume.dims, format.vk(), usage);
        let row_len = volume.dims[0] as usize;
        let mut integers = true;
        let upload = volume_image(device, desc, "value texture", |row, bytes| {
            let values = &volume.data[row * row_len..(row + 1) * row_len];
            integers &= write_texels(bytes, values, &norm, format);
        })?;
        let staging_bytes = upload.staging_bytes();
        let Upload { image, staging } = upload;
        let one = OneOff::new(device)?;
        let mut rec = one.begin()?;
        one.start(&mut rec)?;
        Upload::record(&image, staging, &mut rec)?;
        one.stop(&mut rec)?;
        let upload_ms = one.finish(rec)?;
        let integer_steps = format == TexelFormat::R32F
            && norm.lo.fract() == 0.0
            && norm.span() <= texels::R16_STEPS
            && integers;
        Ok(ValueTexture {
            image,
            spacing: volume.spacing,
            norm,
            format,
            integer_steps,
            upload_ms,
            staging_bytes,
        })
    }
}

/// Writes `values` normalised by `norm` into `bytes` as `format` texels
/// (rounded as `Normalization::r32`/`r16` round them); whether every
/// v − lo is a whole number (R32F; an R16 texture does not look: false).
/// One pass, no libm call per value (`f32::fract` was one): the chest
/// CT's 12.6 M voxels in 54–58 ms against 78–97, most of it first touches
/// of the texture's pages.
fn write_texels(
    bytes: &mut [u8],
    values: &[f32],
    norm: &Normalization,
    format: TexelFormat,
) -> bool {
    let lo = norm.lo;
    match format {
        TexelFormat::R32F => {
            let mut whole = true;
            let mut put = |v: f32| {
                let k = v as f64 - lo;
                whole &= (k as i32) as f64 == k;
                norm.r32(v)
            };
            match bytemuck::try_cast_slice_mut::<u8, f32>(bytes) {
                Ok(texels) => {
                    for (t, &v) in texels.iter_mut().zip(values) {
                        *t = f32::from_bits(put(v).to_bits().to_le());
                    }
                }
                Err(_) => {
                    for (dst, &v) in bytes.chunks_exact_mut(4).zip(values) {
                        dst.copy_from_slice(&put(v).to_le_bytes());
                    }
                }
            }
            whole
        }
        TexelFormat::R16 => {
            for (dst, &v) in bytes.chunks_exact_mut(2).zip(values) {
                dst.copy_from_slice(&norm.r16(v).to_le_bytes());
            }
            false
        }
    }
}
