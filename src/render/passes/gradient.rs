//! The gradient pass (`gradient.comp`): (∇s, s) per voxel into an RGBA16F
//! volume, block by block: a scene that skips empty bricks gets gradients
//! only in the blocks its useful bricks touch (its samples read no others),
//! and a later scene adds the blocks it needs that are missing.

use std::sync::Arc;

use super::shaders::{gradient, Gradient};
use super::shared::GRADIENT_BLOCK;
use super::OneOff;
use crate::error::{Error, Result};
use crate::vk::Shader;
use crate::vk::{
    AccessFlags, Buffer, BufferUsageFlags, ComputePipeline, Device, Format, Image, ImageDesc,
    ImageUsageFlags, PipelineStageFlags, Sampled, Sampler, Transition,
};

// A listed dispatch runs one workgroup a block.
const _: () = assert!(
    Gradient::LOCAL_SIZE[0] == GRADIENT_BLOCK
        && Gradient::LOCAL_SIZE[1] == GRADIENT_BLOCK
        && Gradient::LOCAL_SIZE[2] == GRADIENT_BLOCK
);

/// Blocks one dispatch covers: a workgroup each along z, within the 65535
/// workgroups every Vulkan device takes per axis.
const BLOCKS_PER_DISPATCH: usize = 65535;

/// The pass, its pipeline and its output, built on first use.
#[derive(Default)]
pub struct GradientPass {
    /// Over a list of blocks, and (a first run wanting every block) over the grid.
    listed: Option<ComputePipeline<Gradient>>,
    grid: Option<ComputePipeline<Gradient>>,
    texture: Option<Image>,
    /// Per GRADIENT_BLOCK³ block of voxels (x fastest): whether the
    /// texture holds its gradients.
    done: Vec<bool>,
    /// GPU time of the pass's last run.
    pub ms: f64,
}

/// The voxels a scene reads gradients at.
#[derive(Clone, Copy)]
pub enum Cover<'a> {
    /// Every voxel (no skipping: every sample may be taken).
    All,
    /// The voxels of the useful bricks: brick b spans voxels b·E … (b + 1)·E
    /// per axis, as the brick map's ranges do.
    Bricks {
        useful: &'a [bool],
        grid: [u32; 3],
        edges: [u32; 3],
    },
}

/// Blocks per axis over `dims` voxels.
fn block_grid(dims: [u32; 3]) -> [u32; 3] {
    dims.map(|d| d.div_ceil(GRADIENT_BLOCK))
}

/// Per block, whether `cover` reads a voxel of it.
pub fn blocks_wanted(cover: Cover, dims: [u32; 3]) -> Vec<bool> {
    let blocks = block_grid(dims);
    let count = blocks.iter().map(|&b| b as usize).product();
    let Cover::Bricks {
        useful,
        grid,
        edges,
    } = cover
    else {
        return vec![true; count];
    };
    let mut wanted = vec![false; count];
    let [gx, gy, _] = grid.map(|g| g as usize);
    for (i, _) in useful.iter().enumerate().filter(|(_, &u)| u) {
        let b = [i % gx, (i / gx) % gy, i / (gx * gy)];
        let span = [0, 1, 2].map(|a| {
            let lo = b[a] as u32 * edges[a];
            let hi = ((b[a] as u32 + 1) * edges[a]).min(dims[a] - 1);
            (lo / GRADIENT_BLOCK) as usize..=(hi / GRADIENT_BLOCK) as usize
        });
        for z in span[2].clone() {
            for y in span[1].clone() {
                for x in span[0].clone() {
                    wanted[(z * blocks[1] as usize + y) * blocks[0] as usize + x] = true;
                }
            }
        }
    }
    wanted
}

impl GradientPass {
    /// The RGBA16F texture (in GENERAL layout), once built.
    pub fn texture(&self) -> Option<&Image> {
        self.texture.as_ref()
    }

    /// The fraction of the volume's GRADIENT_BLOCK³ blocks whose gradients
    /// the texture holds (0 before it exists).
    pub fn coverage(&self) -> f64 {
        let done = self.done.iter().filter(|&&d| d).count();
        done as f64 / self.done.len().max(1) as f64
    }

    /// Fills the blocks `cover` reads that the texture lacks (making the
    /// texture first); `heap_used` is what the device-local heap already
    /// holds. Returns whether the pass ran now.
    pub fn ensure(
        &mut self,
        device: &Arc<Device>,
        value: (&Image, &Sampler),
        (spacing, heap_used): ([f64; 3], u64),
        cover: Cover,
    ) -> Result<bool> {
        let dims = value.0.desc.extent;
        let fresh = self.texture.is_none();
        if fresh {
            self.texture = Some(new_texture(device, dims, heap_used)?);
            self.done = vec![false; blocks_wanted(Cover::All, dims).len()];
        }
        let blocks = block_grid(dims);
        let missing: Vec<[u32; 4]> = blocks_wanted(cover, dims)
            .iter()
            .zip(&self.done)
            .enumerate()
            .filter(|(_, (&want, &done))| want && !done)
            .map(|(i, _)| {
                let i = i as u32;
                let b = [
                    i % blocks[0],
                    (i / blocks[0]) % blocks[1],
                    i / (blocks[0] * blocks[1]),
                ];
                [b[0], b[1], b[2], 0].map(|c| c * GRADIENT_BLOCK)
            })
            .collect();
        if missing.is_empty() {
            return Ok(false);
        }
        self.ms = self.run(device, value, (spacing, fresh), &missing)?;
        for b in &missing {
            let [x, y, z] = [b[0], b[1], b[2]].map(|c| (c / GRADIENT_BLOCK) as usize);
            self.done[(z * blocks[1] as usize + y) * blocks[0] as usize + x] = true;
        }
        Ok(true)
    }

    /// Dispatches the pass over `origins` (each block's first voxel) into
    /// the texture, `fresh` (its layout undefined) or holding earlier blocks
    /// that frames have read since; its GPU ms.
    fn run(
        &mut self,
        device: &Arc<Device>,
        (value, sampler): (&Image, &Sampler),
        (spacing, fresh): ([f64; 3], bool),
        origins: &[[u32; 4]],
    ) -> Result<f64> {
        let image = self
            .texture
            .as_ref()
            .ok_or_else(|| Error::Internal("gradient texture missing".into()))?;
        // Every block: the grid, without the list's indirection (about 10%
        // a voxel on lavapipe); the list binding then holds one block.
        let every = origins.len() == self.done.len();
        let listed = if every { &origins[..1] } else { origins };
        let mut list = Buffer::host(
            device,
            std::mem::size_of_val(listed) as u64,
            BufferUsageFlags::STORAGE_BUFFER,
            "gradient blocks",
        )?;
        list.write(bytemuck::cast_slice(listed));
        let slot = if every {
            &mut self.grid
        } else {
            &mut self.listed
        };
        let spec = gradient::Spec {
            listed: (!every).into(),
        };
        let pipeline = super::built(slot, || ComputePipeline::new(device, &spec))?;
        let one = OneOff::new(device)?;
        let mut rec = one.begin()?;
        if fresh {
            rec.transition(image, Transition::TO_STORAGE_WRITE);
        } else {
            // GENERAL already; earlier frames' reads come before these writes.
            let read_write = AccessFlags::SHADER_READ | AccessFlags::SHADER_WRITE;
            let compute = PipelineStageFlags::COMPUTE_SHADER;
            rec.memory_barrier((compute, read_write), (compute, AccessFlags::SHADER_WRITE));
        }
        let set = rec.bind(
            &one.pool,
            pipeline,
            gradient::Bindings {
                value: Sampled::read_only(value, sampler),
                gradient: image,
                blocks: &list,
            },
        )?;
        let dims = value.desc.extent;
        let push = |first: usize| gradient::Push {
            dims: super::ivec4(dims, 0),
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
}

/// The RGBA16F texture over `dims`, refused when it and what the heap
/// holds (`heap_used`) exceed the device-local heap.
fn new_texture(device: &Arc<Device>, dims: [u32; 3], heap_used: u64) -> Result<Image> {
    let desc = ImageDesc::volume(
        dims,
        Format::R16G16B16A16_SFLOAT,
        ImageUsageFlags::STORAGE | ImageUsageFlags::SAMPLED,
    );
    // Lavapipe accepts allocations past its heap: check the sum ourselves.
    let heap = device.limits.device_local_heap_bytes;
    let total = heap_used + desc.bytes();
    if total > heap {
        return Err(Error::DeviceLimit {
            what: "gradient texture".into(),
            detail: format!(
                "value + gradient textures need {total} bytes, the device-local heap holds {heap}; \
                 try --gradients on-the-fly, --shading off or --format r16"
            ),
        });
    }
    Image::new(device, desc, "gradient texture")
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
