//! The march's pipelines and its dispatch: each specialisation runs one
//! family of `march.comp` (its variants), compiled alone.

use std::collections::hash_map::{Entry, HashMap};
use std::sync::Arc;

use super::super::shaders::{march, MarchComposite, MarchExact, MarchReduce, MarchSurface};
use super::super::shared;
use super::Targets;
use crate::error::Result;
use crate::vk::{
    Buffer, ComputePipeline, DescriptorPool, Device, Image, Recorder, Sampled, Sampler, TexelBuffer,
};

/// What the march reads beside the value texture: each binding that a
/// scene leaves unused gets a stand-in its pipeline never reads.
pub struct Inputs<'a> {
    pub value: &'a Image,
    pub sampler: &'a Sampler,
    pub gradient: Sampled<'a>,
    pub lut: &'a Image,
    pub targets: &'a Targets,
    pub params: &'a Buffer,
    pub ranges: &'a Buffer,
    pub occupancy: &'a Buffer,
    pub classified: Sampled<'a>,
    pub shadow: Sampled<'a>,
    pub voxels: &'a TexelBuffer,
    pub table: Sampled<'a>,
    /// Pixels the dispatch covers: the image, or a piece's rectangle of it.
    pub pixels: [u32; 2],
}

/// A march pipeline: the family of `march.comp` its specialisation runs,
/// compiled alone (the variants of march.comp).
enum Family {
    Composite(ComputePipeline<MarchComposite>),
    Reduce(ComputePipeline<MarchReduce>),
    Surface(ComputePipeline<MarchSurface>),
    Exact(ComputePipeline<MarchExact>),
}

impl Family {
    /// Builds the family that `spec` runs.
    fn new(device: &Arc<Device>, spec: &march::Spec) -> Result<Family> {
        if spec.exact == true.into() {
            return Ok(Family::Exact(ComputePipeline::new(device, spec)?));
        }
        Ok(match spec.mode {
            shared::MODE_COMPOSITE => Family::Composite(ComputePipeline::new(device, spec)?),
            shared::MODE_MIP | shared::MODE_MINIP | shared::MODE_AVERAGE => {
                Family::Reduce(ComputePipeline::new(device, spec)?)
            }
            shared::MODE_DISTANCE | shared::MODE_ISO => {
                Family::Surface(ComputePipeline::new(device, spec)?)
            }
            other => {
                return Err(crate::Error::Internal(format!(
                    "march: no family runs mode {other}"
                )))
            }
        })
    }
}

/// The march pipelines, one per specialisation, built as scenes ask.
#[derive(Default)]
pub struct MarchPass {
    pipelines: HashMap<march::Spec, Family>,
}

impl MarchPass {
    /// Builds the pipeline for `spec` unless it exists.
    pub fn ensure(&mut self, device: &Arc<Device>, spec: march::Spec) -> Result<()> {
        if let Entry::Vacant(slot) = self.pipelines.entry(spec) {
            slot.insert(Family::new(device, &spec)?);
        }
        Ok(())
    }

    /// Records the march of every pixel with the pipeline for `spec`.
    pub fn record<'a>(
        &'a self,
        rec: &mut Recorder<'a>,
        pool: &'a DescriptorPool,
        spec: march::Spec,
        i: Inputs<'a>,
    ) -> Result<()> {
        let pipeline = self.pipelines.get(&spec).ok_or_else(|| {
            crate::Error::Internal("march recorded before its pipeline was built".into())
        })?;
        let bindings = march::Bindings {
            value: Sampled::read_only(i.value, i.sampler),
            gradient: i.gradient,
            tf: Sampled::read_only(i.lut, i.sampler),
            out: &i.targets.output,
            counters: (&i.targets.counters).into(),
            params: i.params,
            ranges: i.ranges.into(),
            occupancy: i.occupancy.into(),
            classified: i.classified,
            shadow: i.shadow,
            voxels: i.voxels,
            table: i.table,
            carry: i.targets.carry.as_ref().unwrap_or(&i.targets.output),
        };
        let pixels = [i.pixels[0], i.pixels[1], 1];
        match pipeline {
            Family::Composite(p) => dispatch(rec, pool, p, bindings, pixels),
            Family::Reduce(p) => dispatch(rec, pool, p, bindings, pixels),
            Family::Surface(p) => dispatch(rec, pool, p, bindings, pixels),
            Family::Exact(p) => dispatch(rec, pool, p, bindings, pixels),
        }
    }
}

/// Binds and dispatches one family's pipeline over `pixels`.
fn dispatch<'a, S>(
    rec: &mut Recorder<'a>,
    pool: &'a DescriptorPool,
    pipeline: &'a ComputePipeline<S>,
    bindings: march::Bindings<'a>,
    pixels: [u32; 3],
) -> Result<()>
where
    S: crate::vk::Shader<Push = (), Bindings<'a> = march::Bindings<'a>>,
{
    let set = rec.bind(pool, pipeline, bindings)?;
    rec.dispatch(pipeline, set, &(), pixels)
}
