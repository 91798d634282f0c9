//! The gradient pass: (∇s, s) per voxel into an RGBA16F volume.

use std::sync::Arc;

use crate::error::Result;
use crate::vk::{
    AccessFlags, Binding, ComputePipeline, DescriptorSet, DescriptorType, Device, Image,
    ImageLayout, PipelineStageFlags, QueryPool, Recorder, Sampler, Transition,
};

pub const SPIRV: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/gradient.spv"));

pub const BINDINGS: [DescriptorType; 2] = [
    DescriptorType::COMBINED_IMAGE_SAMPLER,
    DescriptorType::STORAGE_IMAGE,
];

/// Workgroup edge (4×4×4) in gradient.comp.
pub const GROUP: u32 = 4;

/// Push constants: dims (ivec4) and spacing (vec4).
pub fn push_constants(dims: [u32; 3], spacing: [f64; 3]) -> Vec<u8> {
    let mut bytes: Vec<u8> = dims
        .iter()
        .chain(&[0])
        .flat_map(|d| (*d as i32).to_le_bytes())
        .collect();
    bytes.extend(
        spacing
            .iter()
            .chain(&[0.0])
            .flat_map(|s| (*s as f32).to_le_bytes()),
    );
    bytes
}

/// Runs the pass from `value` into `gradient` (left in GENERAL layout);
/// returns its GPU time in milliseconds.
pub fn run(
    device: &Arc<Device>,
    pipeline: &ComputePipeline,
    value: &Image,
    sampler: &Sampler,
    gradient: &Image,
    spacing: [f64; 3],
) -> Result<f64> {
    let dims = gradient.desc.extent;
    let set = DescriptorSet::new(
        device,
        pipeline,
        &[
            Binding::Sampled(value, sampler, ImageLayout::SHADER_READ_ONLY_OPTIMAL),
            Binding::Storage(gradient),
        ],
    )?;
    let queries = QueryPool::timestamps(device, 2)?;
    let mut rec = Recorder::begin(device)?;
    rec.reset_queries(&queries);
    rec.transition(gradient, Transition::TO_STORAGE_WRITE);
    rec.timestamp(&queries, 0);
    rec.dispatch(
        pipeline,
        &set,
        &push_constants(dims, spacing),
        dims.map(|d| d.div_ceil(GROUP)),
    );
    rec.timestamp(&queries, 1);
    rec.memory_barrier(
        (
            PipelineStageFlags::COMPUTE_SHADER,
            AccessFlags::SHADER_WRITE,
        ),
        (PipelineStageFlags::COMPUTE_SHADER, AccessFlags::SHADER_READ),
    );
    rec.submit()?;
    Ok(queries.elapsed_ms()?.first().copied().unwrap_or(0.0))
}

/// The gradient the pass computes at voxel (i, j, k) of `values` (x fastest),
/// in f64: central differences, one-sided at borders, zero across a single voxel.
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
