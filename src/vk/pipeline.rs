//! Compute pipelines, typed by the shader they run: the layout comes from
//! the shader's reflected bindings and push block, the specialisation data
//! from its generated `Spec` struct.

use std::io::Cursor;
use std::marker::PhantomData;
use std::sync::Arc;

use ash::vk;

use super::device::{Device, PipelineBuild};
use super::shader::{Shader, Specialization};
use crate::error::{Error, Result};

pub struct ComputePipeline<S: Shader> {
    device: Arc<Device>,
    pub(crate) raw: vk::Pipeline,
    pub(crate) layout: vk::PipelineLayout,
    pub(crate) set_layout: vk::DescriptorSetLayout,
    shader: PhantomData<S>,
}

/// Bytes of `S`'s push-constant range.
pub(crate) fn push_bytes<S: Shader>() -> u32 {
    std::mem::size_of::<S::Push>() as u32
}

impl<S: Shader> ComputePipeline<S> {
    /// Builds `S` with its specialisation constants set to `spec`.
    pub fn new(device: &Arc<Device>, spec: &S::Spec) -> Result<ComputePipeline<S>> {
        let started = std::time::Instant::now();
        let words = ash::util::read_spv(&mut Cursor::new(S::SPIRV))
            .map_err(|e| Error::Internal(format!("{}.spv is malformed: {e}", S::NAME)))?;
        check_interface::<S>()?;
        let max_push = device.limits.max_push_constants_bytes;
        if push_bytes::<S>() > max_push {
            return Err(Error::DeviceLimit {
                what: format!("{}'s push constants", S::NAME),
                detail: format!(
                    "{} bytes, maxPushConstantsSize is {max_push}",
                    push_bytes::<S>()
                ),
            });
        }
        let mut pipeline = ComputePipeline {
            device: Arc::clone(device),
            raw: vk::Pipeline::null(),
            layout: vk::PipelineLayout::null(),
            set_layout: vk::DescriptorSetLayout::null(),
            shader: PhantomData,
        };
        pipeline.set_layout = create_set_layout::<S>(device)?;
        pipeline.layout = create_layout::<S>(device, pipeline.set_layout)?;
        let module_info = vk::ShaderModuleCreateInfo::default().code(&words);
        // SAFETY: `words` is SPIR-V compiled and reflected by build.rs.
        let module = unsafe { device.raw.create_shader_module(&module_info, None) }
            .map_err(Error::vk("vkCreateShaderModule"))?;
        let entries: Vec<_> = (0u32..)
            .zip(S::Spec::IDS)
            .map(|(i, &constant_id)| vk::SpecializationMapEntry {
                constant_id,
                offset: 4 * i,
                size: 4,
            })
            .collect();
        let data = bytemuck::bytes_of(spec);
        let spec_info = vk::SpecializationInfo::default()
            .map_entries(&entries)
            .data(data);
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main")
            .specialization_info(&spec_info);
        let info = [vk::ComputePipelineCreateInfo::default()
            .stage(stage)
            .layout(pipeline.layout)];
        // SAFETY: module, layout and specialisation data live across the call.
        let created = unsafe {
            device
                .raw
                .create_compute_pipelines(vk::PipelineCache::null(), &info, None)
        };
        // SAFETY: the module is no longer needed once the pipeline exists (or failed).
        unsafe { device.raw.destroy_shader_module(module, None) };
        pipeline.raw = created
            .map_err(|(_, e)| Error::vk("vkCreateComputePipelines")(e))?
            .first()
            .copied()
            .unwrap_or_default();
        device.name_object(pipeline.raw, S::NAME);
        device.record_build(PipelineBuild {
            shader: S::NAME,
            ms: started.elapsed().as_secs_f64() * 1e3,
        });
        Ok(pipeline)
    }

    /// The workgroups that cover `threads` invocations.
    pub fn groups(&self, threads: [u32; 3]) -> [u32; 3] {
        super::shader::group_count(threads, S::LOCAL_SIZE)
    }
}

/// The specialisation data must hold one 4-byte field per constant id, and
/// the push block whole 4-byte words: the unsafe calls below rely on both.
fn check_interface<S: Shader>() -> Result<()> {
    let spec_bytes = std::mem::size_of::<S::Spec>();
    if spec_bytes != 4 * S::Spec::IDS.len() || !push_bytes::<S>().is_multiple_of(4) {
        return Err(Error::Internal(format!(
            "{}: {} specialisation bytes for {} constants, {} push bytes",
            S::NAME,
            spec_bytes,
            S::Spec::IDS.len(),
            push_bytes::<S>()
        )));
    }
    Ok(())
}

/// Set 0's layout: binding i is `S::SLOTS[i]`, one descriptor each.
fn create_set_layout<S: Shader>(device: &Device) -> Result<vk::DescriptorSetLayout> {
    let bindings: Vec<_> = (0u32..)
        .zip(S::SLOTS)
        .map(|(i, slot)| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(i)
                .descriptor_type(slot.kind)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
        })
        .collect();
    let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
    // SAFETY: valid create info; the caller's Drop destroys it.
    unsafe { device.raw.create_descriptor_set_layout(&info, None) }
        .map_err(Error::vk("vkCreateDescriptorSetLayout"))
}

/// The pipeline layout: set 0 and, when the shader has one, the push block.
fn create_layout<S: Shader>(
    device: &Device,
    set_layout: vk::DescriptorSetLayout,
) -> Result<vk::PipelineLayout> {
    let ranges = [vk::PushConstantRange::default()
        .stage_flags(vk::ShaderStageFlags::COMPUTE)
        .size(push_bytes::<S>())];
    let set_layouts = [set_layout];
    let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
    if push_bytes::<S>() > 0 {
        info = info.push_constant_ranges(&ranges);
    }
    // SAFETY: valid create info; the caller's Drop destroys it.
    unsafe { device.raw.create_pipeline_layout(&info, None) }
        .map_err(Error::vk("vkCreatePipelineLayout"))
}

impl<S: Shader> Drop for ComputePipeline<S> {
    fn drop(&mut self) {
        // SAFETY: no pending work uses the pipeline; null handles are ignored by Vulkan.
        unsafe {
            self.device.raw.destroy_pipeline(self.raw, None);
            self.device.raw.destroy_pipeline_layout(self.layout, None);
            self.device
                .raw
                .destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}
