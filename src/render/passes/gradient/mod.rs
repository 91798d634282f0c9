//! The gradient pass (`gradient.comp`): (∇s, s) per voxel into an RGBA16F
//! volume (RGBA32F: its `gradient_f32` variant), block by block: a scene that skips empty bricks gets gradients
//! only in the blocks its useful bricks touch (its samples read no others),
//! and a later scene adds the blocks it needs that are missing.

use std::sync::Arc;

use super::shaders::{gradient, Gradient, GradientF32};
use super::shared::GRADIENT_BLOCK;
use super::OneOff;
use crate::error::{Error, Result};
use crate::vk::Shader;
use crate::vk::{
    AccessFlags, Buffer, BufferUsageFlags, ComputePipeline, Device, Format, FormatFeatureFlags,
    Image, ImageDesc, ImageUsageFlags, PipelineStageFlags, Recorder, Sampled, Sampler, Transition,
};

mod blocks;

use blocks::{block_grid, cell};
pub use blocks::{blocks_wanted, Cover};

// A listed dispatch runs one workgroup a block.
const _: () = assert!(
    Gradient::LOCAL_SIZE[0] == GRADIENT_BLOCK
        && Gradient::LOCAL_SIZE[1] == GRADIENT_BLOCK
        && Gradient::LOCAL_SIZE[2] == GRADIENT_BLOCK
);

/// Blocks one dispatch covers: a workgroup each along z, within the 65535
/// workgroups every Vulkan device takes per axis.
const BLOCKS_PER_DISPATCH: usize = 65535;

/// The pass' pipelines for one shader variant (one storage format): over a
/// list of blocks, and (a first run wanting every block) over the grid.
struct Pipelines<S: Shader> {
    listed: Option<ComputePipeline<S>>,
    grid: Option<ComputePipeline<S>>,
}

impl<S: Shader> Default for Pipelines<S> {
    fn default() -> Self {
        Pipelines {
            listed: None,
            grid: None,
        }
    }
}

/// The pass, its pipelines and its output, built on first use.
#[derive(Default)]
pub struct GradientPass {
    half: Pipelines<Gradient>,
    full: Pipelines<GradientF32>,
    texture: Option<Image>,
    /// Per GRADIENT_BLOCK³ block of voxels (x fastest): whether the
    /// texture holds its gradients.
    done: Vec<bool>,
    /// Whether the texture is in GENERAL layout (cleared, or written).
    laid_out: bool,
    /// GPU time of the pass's last run.
    pub ms: f64,
}

impl GradientPass {
    /// The texture (in GENERAL layout), once built.
    pub fn texture(&self) -> Option<&Image> {
        self.texture.as_ref()
    }

    /// Drops the texture (another volume's piece comes); the pipelines stay.
    pub fn forget_texture(&mut self) {
        self.texture = None;
        self.done.clear();
    }

    /// The fraction of the volume's GRADIENT_BLOCK³ blocks whose gradients
    /// the texture holds (0 before it exists).
    pub fn coverage(&self) -> f64 {
        let done = self.done.iter().filter(|&&d| d).count();
        done as f64 / self.done.len().max(1) as f64
    }

    /// Fills the blocks `cover` reads that the texture lacks (making the
    /// texture in `format` first, or again in another); `data`: the voxels
    /// the value texture holds (its extent, or less where a piece of a
    /// bricked volume is padded: texels past them repeat the last);
    /// `heap_used` is what the device-local heap already holds. Returns
    /// whether the pass ran now.
    pub fn ensure(
        &mut self,
        device: &Arc<Device>,
        value: (&Image, &Sampler),
        (spacing, data, heap_used): ([f64; 3], [u32; 3], u64),
        cover: Cover,
        format: Format,
    ) -> Result<bool> {
        let dims = value.0.desc.extent;
        if self
            .texture
            .as_ref()
            .is_some_and(|t| t.desc.format != format)
        {
            self.texture = None;
        }
        if self.texture.is_some() && self.done.iter().all(|&d| d) {
            return Ok(false);
        }
        let wanted = blocks_wanted(cover, dims);
        if self.texture.is_none() {
            // A texture filled in part is cleared first: a sample at a
            // brick face may interpolate, with a weight of rounding error, a
            // texel beyond its brick, which must then be finite.
            let partial = wanted.iter().any(|&w| !w);
            self.texture = Some(new_texture(device, (dims, format), heap_used, partial)?);
            self.laid_out = partial;
            self.done = vec![false; wanted.len()];
        }
        let blocks = block_grid(dims);
        let missing: Vec<usize> = (0..wanted.len())
            .filter(|&i| wanted[i] && !self.done[i])
            .collect();
        if missing.is_empty() {
            return Ok(false);
        }
        let origins: Vec<[u32; 4]> = missing
            .iter()
            .map(|&i| {
                let [x, y, z] = cell(i, blocks).map(|c| c as u32 * GRADIENT_BLOCK);
                [x, y, z, 0]
            })
            .collect();
        let texture = self
            .texture
            .as_ref()
            .ok_or_else(|| Error::Internal("gradient texture missing".into()))?;
        let target = Target {
            texture,
            laid_out: self.laid_out,
            value,
            spacing,
            data,
        };
        let blocks = self.done.len();
        self.ms = match format {
            Format::R32G32B32A32_SFLOAT => run(&mut self.full, target, device, &origins, blocks)?,
            Format::R16G16B16A16_SFLOAT => run(&mut self.half, target, device, &origins, blocks)?,
            other => {
                return Err(Error::Internal(format!(
                    "no gradient pass writes {other:?}"
                )))
            }
        };
        self.laid_out = true;
        missing.iter().for_each(|&i| self.done[i] = true);
        Ok(true)
    }
}

/// Where the pass writes and what it reads: the texture (`laid_out`: in
/// GENERAL layout already), the value texture, the spacing, the voxels
/// the value texture holds.
struct Target<'a> {
    texture: &'a Image,
    laid_out: bool,
    value: (&'a Image, &'a Sampler),
    spacing: [f64; 3],
    data: [u32; 3],
}

/// Dispatches variant `S` over `origins` (each block's first voxel; all
/// `blocks` of them: the grid) into the texture; its GPU ms.
fn run<S>(
    pipelines: &mut Pipelines<S>,
    target: Target<'_>,
    device: &Arc<Device>,
    origins: &[[u32; 4]],
    blocks: usize,
) -> Result<f64>
where
    S: for<'b> Shader<
        Push = gradient::Push,
        Spec = gradient::Spec,
        Bindings<'b> = gradient::Bindings<'b>,
    >,
{
    let Target {
        texture: image,
        laid_out,
        value: (value, sampler),
        spacing,
        data,
    } = target;
    // Every block: the grid, without the list's indirection (about 10%
    // a voxel on lavapipe); the list binding then holds one block.
    let every = origins.len() == blocks;
    let list = block_list(device, if every { &origins[..1] } else { origins })?;
    let slot = if every {
        &mut pipelines.grid
    } else {
        &mut pipelines.listed
    };
    let spec = gradient::Spec {
        listed: (!every).into(),
    };
    let pipeline = super::built(slot, || ComputePipeline::<S>::new(device, &spec))?;
    let one = OneOff::new(device)?;
    let mut rec = one.begin()?;
    if laid_out {
        // GENERAL already: the clear, or earlier frames' reads, come first.
        let compute = PipelineStageFlags::COMPUTE_SHADER | PipelineStageFlags::TRANSFER;
        let write = AccessFlags::SHADER_WRITE;
        rec.memory_barrier((compute, AccessFlags::TRANSFER_WRITE), (compute, write));
    } else {
        rec.transition(image, Transition::TO_STORAGE_WRITE);
    }
    let set = rec.bind(
        &one.pool,
        pipeline,
        gradient::Bindings {
            value: Sampled::read_only(value, sampler),
            gradient: image,
            blocks: (&list).into(),
        },
    )?;
    let dims = value.desc.extent;
    let push = |first: usize| gradient::Push {
        dims: super::ivec4(data, 0),
        spacing: super::vec4(relative_spacing(spacing), 0.0),
        first: [first as u32, 0, 0, 0],
    };
    one.start(&mut rec)?;
    if every {
        rec.dispatch(pipeline, set, &push(0), dims)?;
    } else {
        for first in (0..origins.len()).step_by(BLOCKS_PER_DISPATCH) {
            let n = (origins.len() - first).min(BLOCKS_PER_DISPATCH) as u32;
            let b = GRADIENT_BLOCK;
            rec.dispatch(pipeline, set, &push(first), [b, b, b * n])?;
        }
    }
    one.stop(&mut rec)?;
    super::after_compute_writes(&mut rec, false);
    one.finish(rec)
}

/// The blocks' origins in a storage buffer for the listed dispatch.
fn block_list(device: &Arc<Device>, origins: &[[u32; 4]]) -> Result<Buffer> {
    let mut list = Buffer::host(
        device,
        std::mem::size_of_val(origins) as u64,
        BufferUsageFlags::STORAGE_BUFFER,
        "gradient blocks",
    )?;
    list.write(bytemuck::cast_slice(origins));
    Ok(list)
}

/// The texture over `dims` in `format`, refused when it and what the heap
/// holds (`heap_used`) exceed the device-local heap; `cleared` to zero in
/// GENERAL layout, else left undefined for a pass that writes all of it.
fn new_texture(
    device: &Arc<Device>,
    (dims, format): ([u32; 3], Format),
    heap_used: u64,
    cleared: bool,
) -> Result<Image> {
    let desc = ImageDesc::volume(
        dims,
        format,
        ImageUsageFlags::STORAGE | ImageUsageFlags::SAMPLED | ImageUsageFlags::TRANSFER_DST,
    );
    // Linear filtering and storage of RGBA16F are every device's; of RGBA32F, optional.
    let needed =
        FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR | FormatFeatureFlags::STORAGE_IMAGE;
    if !device.format_features(format).contains(needed) {
        return Err(Error::Unsupported(format!(
            "{} cannot store and filter {format:?} gradients; use --gradients texture",
            device.name()
        )));
    }
    // Lavapipe accepts allocations past its heap: check the sum ourselves.
    let heap = device.limits.device_local_heap_bytes;
    let total = heap_used + desc.bytes();
    if total > heap {
        return Err(Error::DeviceLimit {
            what: "gradient texture".into(),
            detail: format!(
                "value + gradient textures need {total} bytes, the device-local heap holds {heap}; \
                 try --gradients on-the-fly (or texture, not texture-f32), --shading off or --format r16"
            ),
        });
    }
    let image = Image::new(device, desc, "gradient texture")?;
    if cleared {
        let mut rec = Recorder::begin(device)?;
        rec.transition(&image, Transition::TO_CLEAR);
        rec.clear_to_zero(&image);
        let shader = AccessFlags::SHADER_READ | AccessFlags::SHADER_WRITE;
        rec.memory_barrier(
            (PipelineStageFlags::TRANSFER, AccessFlags::TRANSFER_WRITE),
            (PipelineStageFlags::COMPUTE_SHADER, shader),
        );
        rec.submit()?;
    }
    Ok(image)
}

/// World units per gradient unit: the finest spacing. Gradients are
/// stored per finest voxel (spacing relative to the finest axis), so their
/// size is the same whatever unit the file's spacing is in (f16 holds
/// neither 10^6 per µm nor 10^-6 per m) and shading cannot depend on it.
pub fn gradient_unit(spacing: [f64; 3]) -> f64 {
    crate::volume::finest_spacing(spacing)
}

/// The spacing gradients are differenced over: in finest voxels.
pub fn relative_spacing(spacing: [f64; 3]) -> [f64; 3] {
    let unit = gradient_unit(spacing);
    spacing.map(|s| s / unit)
}

/// The gradient the pass computes at voxel (i, j, k) of `values` (x fastest),
/// in f64: central differences over `spacing` (the pass uses
/// [`relative_spacing`]), one-sided at borders, zero across a single voxel.
pub fn central_difference(
    values: &[f64],
    dims: [u32; 3],
    spacing: [f64; 3],
    p: [usize; 3],
) -> [f64; 3] {
    let d = dims.map(|d| d as usize);
    let at = |q: [usize; 3]| values[(q[2] * d[1] + q[1]) * d[0] + q[0]];
    [0, 1, 2].map(|axis| {
        let mut lo = p;
        let mut hi = p;
        lo[axis] = p[axis].saturating_sub(1);
        hi[axis] = (p[axis] + 1).min(d[axis] - 1);
        let span = (hi[axis] - lo[axis]) as f64 * spacing[axis];
        if span > 0.0 {
            (at(hi) - at(lo)) / span
        } else {
            0.0
        }
    })
}
