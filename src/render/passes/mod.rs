//! The GPU passes: [`upload`], [`gradient`], [`bricks`], [`classify`],
//! [`shadow`], [`march`] (and [`voxels`], the texels as a buffer), each `shaders/<pass>.comp` ↔ its module, which owns
//! its pipeline(s), fills its shader's generated push or uniform struct and
//! records its dispatches (README, "How it works", has the table of what
//! invalidates each cache). [`shared`] holds the numbers Rust and GLSL
//! share; [`shaders`] the interfaces reflected from the SPIR-V.

pub(crate) mod brick_distance;
pub mod bricks;
pub mod classify;
pub mod gradient;
pub mod march;
pub mod shaders;
pub mod shadow;
pub mod shared;
pub mod upload;
pub mod voxels;

use std::sync::Arc;

use crate::error::Result;
use crate::vk::{
    AccessFlags, ComputePipeline, DescriptorPool, Device, PipelineStageFlags, QueryPool, Recorder,
    SetId, Shader,
};

/// The value in `slot`, made by `make` the first time.
pub(crate) fn built<T>(slot: &mut Option<T>, make: impl FnOnce() -> Result<T>) -> Result<&mut T> {
    let value = match slot.take() {
        Some(v) => v,
        None => make()?,
    };
    Ok(slot.insert(value))
}

/// Makes a compute pass' shader writes visible to the compute passes after it
/// (`also_host`: and to the host).
pub(crate) fn after_compute_writes(rec: &mut Recorder<'_>, also_host: bool) {
    let (stages, access) = if also_host {
        (
            PipelineStageFlags::HOST | PipelineStageFlags::COMPUTE_SHADER,
            AccessFlags::HOST_READ | AccessFlags::SHADER_READ,
        )
    } else {
        (PipelineStageFlags::COMPUTE_SHADER, AccessFlags::SHADER_READ)
    };
    rec.memory_barrier(
        (
            PipelineStageFlags::COMPUTE_SHADER,
            AccessFlags::SHADER_WRITE,
        ),
        (stages, access),
    );
}

/// Three values and a fourth as a GLSL `ivec4`.
pub(crate) fn ivec4(xyz: [u32; 3], w: i32) -> [i32; 4] {
    [xyz[0] as i32, xyz[1] as i32, xyz[2] as i32, w]
}

/// Three values and a fourth as a GLSL `vec4`.
pub(crate) fn vec4(xyz: [f64; 3], w: f64) -> [f32; 4] {
    [xyz[0] as f32, xyz[1] as f32, xyz[2] as f32, w as f32]
}

/// A pass run once in a submission of its own (the value upload, the
/// gradient texture, the brick map), timed by the two timestamps its caller
/// writes around the part that counts (`start`, `stop`).
pub(crate) struct OneOff {
    device: Arc<Device>,
    pub pool: DescriptorPool,
    queries: QueryPool,
}

impl OneOff {
    pub fn new(device: &Arc<Device>) -> Result<OneOff> {
        Ok(OneOff {
            device: Arc::clone(device),
            pool: DescriptorPool::new(device, 1, 4)?,
            queries: QueryPool::timestamps(device, 2)?,
        })
    }

    /// A recorder with the timestamps reset.
    pub fn begin(&self) -> Result<Recorder<'_>> {
        let mut rec = Recorder::begin(&self.device)?;
        rec.reset_queries(&self.queries);
        Ok(rec)
    }

    /// The timestamp before the timed commands.
    pub fn start<'a>(&'a self, rec: &mut Recorder<'a>) -> Result<()> {
        rec.timestamp(&self.queries, 0)
    }

    /// The timestamp after them.
    pub fn stop<'a>(&'a self, rec: &mut Recorder<'a>) -> Result<()> {
        rec.timestamp(&self.queries, 1)
    }

    /// One dispatch between the two timestamps.
    pub fn dispatch<'a, S: Shader>(
        &'a self,
        rec: &mut Recorder<'a>,
        (pipeline, set): (&'a ComputePipeline<S>, SetId),
        push: &S::Push,
        threads: [u32; 3],
    ) -> Result<()> {
        self.start(rec)?;
        rec.dispatch(pipeline, set, push, threads)?;
        self.stop(rec)
    }

    /// Submits and waits; the GPU milliseconds between `start` and `stop`.
    pub fn finish(&self, rec: Recorder<'_>) -> Result<f64> {
        rec.submit()?;
        Ok(self.queries.elapsed_ms()?.first().copied().unwrap_or(0.0))
    }
}

/// A frame's baked tables: the 1D TF (opacity corrected for the step in
/// composite mode only) and, with a 2D TF, its table and column count.
pub struct Tables {
    pub table: Vec<[f64; 4]>,
    pub tf2d: Option<(Vec<[f64; 4]>, usize)>,
}

impl Tables {
    pub fn bake(scene: &crate::render::Scene) -> Tables {
        let correction = (scene.mode == crate::render::Mode::Composite).then_some(scene.step);
        Tables {
            table: scene.tf.bake(correction, scene.tables.tf),
            tf2d: scene.tf2d.as_ref().map(|t| (t.bake(scene.step), t.columns)),
        }
    }
}
