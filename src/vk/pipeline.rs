//! Compute pipelines: a SPIR-V module, its descriptor-set layout, push
//! constants and specialization constants (workgroup size, mode switches).

use std::io::Cursor;
use std::sync::Arc;

use ash::vk;

use super::device::Device;
use crate::error::{Error, Result};

/// How a pipeline is built: bindings are numbered by their position.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PipelineDesc<'a> {
    pub spirv: &'a [u8],
    pub bindings: &'a [vk::DescriptorType],
    pub push_constant_bytes: u32,
    /// Specialization constants, `constant_id` = index, 32 bits each.
    pub specialization: &'a [u32],
}

pub struct ComputePipeline {
    device: Arc<Device>,
    pub(crate) raw: vk::Pipeline,
    pub(crate) layout: vk::PipelineLayout,
    pub(crate) set_layout: vk::DescriptorSetLayout,
    pub(crate) bindings: Vec<vk::DescriptorType>,
}

impl ComputePipeline {
    pub fn new(device: &Arc<Device>, desc: &PipelineDesc) -> Result<ComputePipeline> {
        let words = ash::util::read_spv(&mut Cursor::new(desc.spirv))
            .map_err(|e| Error::Unsupported(format!("embedded SPIR-V is malformed: {e}")))?;
        let layout_bindings: Vec<_> = desc
            .bindings
            .iter()
            .enumerate()
            .map(|(i, &ty)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_type(ty)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        let mut pipeline = ComputePipeline {
            device: Arc::clone(device),
            raw: vk::Pipeline::null(),
            layout: vk::PipelineLayout::null(),
            set_layout: vk::DescriptorSetLayout::null(),
            bindings: desc.bindings.to_vec(),
        };
        let set_info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings);
        // SAFETY: valid create info; partially built objects are destroyed by Drop.
        pipeline.set_layout = unsafe { device.raw.create_descriptor_set_layout(&set_info, None) }
            .map_err(Error::vk("vkCreateDescriptorSetLayout"))?;

        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::COMPUTE)
            .size(desc.push_constant_bytes)];
        let set_layouts = [pipeline.set_layout];
        let mut layout_info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
        if desc.push_constant_bytes > 0 {
            layout_info = layout_info.push_constant_ranges(&ranges);
        }
        // SAFETY: as above.
        pipeline.layout = unsafe { device.raw.create_pipeline_layout(&layout_info, None) }
            .map_err(Error::vk("vkCreatePipelineLayout"))?;

        let module_info = vk::ShaderModuleCreateInfo::default().code(&words);
        // SAFETY: `words` is SPIR-V compiled by build.rs.
        let module = unsafe { device.raw.create_shader_module(&module_info, None) }
            .map_err(Error::vk("vkCreateShaderModule"))?;
        let entries: Vec<_> = (0..desc.specialization.len() as u32)
            .map(|i| vk::SpecializationMapEntry {
                constant_id: i,
                offset: i * 4,
                size: 4,
            })
            .collect();
        let data: Vec<u8> = desc
            .specialization
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let spec = vk::SpecializationInfo::default()
            .map_entries(&entries)
            .data(&data);
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main")
            .specialization_info(&spec);
        let info = [vk::ComputePipelineCreateInfo::default()
            .stage(stage)
            .layout(pipeline.layout)];
        // SAFETY: module, layout and specialization data live across the call.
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
        Ok(pipeline)
    }
}

impl Drop for ComputePipeline {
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
