//! Images (1D lookup tables, 2D output, 3D volumes), their views and samplers.

use std::sync::Arc;

use ash::vk;

use super::device::Device;
use super::memory::Memory;
use crate::error::{Error, Result};

/// What an image is; `extent` uses 1 for unused dimensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageDesc {
    pub extent: [u32; 3],
    pub format: vk::Format,
    pub usage: vk::ImageUsageFlags,
    pub dimensions: u8,
}

impl ImageDesc {
    pub fn volume(extent: [u32; 3], format: vk::Format, usage: vk::ImageUsageFlags) -> Self {
        ImageDesc {
            extent,
            format,
            usage,
            dimensions: 3,
        }
    }

    pub fn plane(width: u32, height: u32, format: vk::Format, usage: vk::ImageUsageFlags) -> Self {
        ImageDesc {
            extent: [width, height, 1],
            format,
            usage,
            dimensions: 2,
        }
    }

    pub fn table(len: u32, format: vk::Format, usage: vk::ImageUsageFlags) -> Self {
        ImageDesc {
            extent: [len, 1, 1],
            format,
            usage,
            dimensions: 1,
        }
    }

    /// Bytes per texel for the formats voxray uses.
    pub fn texel_bytes(&self) -> u64 {
        match self.format {
            vk::Format::R16_UNORM | vk::Format::R16_SFLOAT => 2,
            vk::Format::R32_SFLOAT | vk::Format::R32_UINT => 4,
            vk::Format::R16G16B16A16_SFLOAT => 8,
            vk::Format::R32G32B32A32_SFLOAT => 16,
            _ => 4,
        }
    }

    /// Bytes of tightly packed texels.
    pub fn bytes(&self) -> u64 {
        self.extent.iter().map(|&e| e as u64).product::<u64>() * self.texel_bytes()
    }

    fn kinds(&self) -> (vk::ImageType, vk::ImageViewType) {
        match self.dimensions {
            1 => (vk::ImageType::TYPE_1D, vk::ImageViewType::TYPE_1D),
            2 => (vk::ImageType::TYPE_2D, vk::ImageViewType::TYPE_2D),
            _ => (vk::ImageType::TYPE_3D, vk::ImageViewType::TYPE_3D),
        }
    }
}

pub struct Image {
    device: Arc<Device>,
    pub(crate) raw: vk::Image,
    pub(crate) view: vk::ImageView,
    pub desc: ImageDesc,
    /// Bytes the driver allocated for it (requirements, not texels).
    pub allocated_bytes: u64,
    memory: Memory,
}

impl Image {
    /// A device-local, optimally tiled image with a view over all of it.
    pub fn new(device: &Arc<Device>, desc: ImageDesc, what: &str) -> Result<Image> {
        let limits = device.limits;
        let max_dim = match desc.dimensions {
            1 => limits.max_image_dimension_1d,
            2 => limits.max_image_dimension_2d,
            _ => limits.max_image_dimension_3d,
        };
        if let Some(&too_big) = desc.extent.iter().find(|&&e| e > max_dim) {
            return Err(Error::DeviceLimit {
                what: what.to_string(),
                detail: format!(
                    "extent {too_big} in {:?}, maxImageDimension{}D is {max_dim}",
                    desc.extent, desc.dimensions
                ),
            });
        }
        let (image_type, view_type) = desc.kinds();
        let info = vk::ImageCreateInfo::default()
            .image_type(image_type)
            .format(desc.format)
            .extent(vk::Extent3D {
                width: desc.extent[0],
                height: desc.extent[1],
                depth: desc.extent[2],
            })
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: valid create info on a live device.
        let raw =
            unsafe { device.raw.create_image(&info, None) }.map_err(Error::vk("vkCreateImage"))?;
        // SAFETY: `raw` was just created from this device.
        let requirements = unsafe { device.raw.get_image_memory_requirements(raw) };
        let memory = match Memory::allocate(
            device,
            requirements,
            vk::MemoryPropertyFlags::DEVICE_LOCAL,
            vk::MemoryPropertyFlags::empty(),
            what,
        ) {
            Ok(m) => m,
            Err(e) => {
                // SAFETY: the image is unbound and unused.
                unsafe { device.raw.destroy_image(raw, None) };
                return Err(e);
            }
        };
        // SAFETY: fresh image, memory sized from its requirements.
        if let Err(e) = unsafe { device.raw.bind_image_memory(raw, memory.raw, 0) } {
            // SAFETY: the image is unused.
            unsafe { device.raw.destroy_image(raw, None) };
            return Err(Error::vk("vkBindImageMemory")(e));
        }
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(view_type)
            .format(desc.format)
            .subresource_range(color_range());
        // SAFETY: the view covers the image's only subresource.
        let view = match unsafe { device.raw.create_image_view(&view_info, None) } {
            Ok(v) => v,
            Err(e) => {
                // SAFETY: the image is unused.
                unsafe { device.raw.destroy_image(raw, None) };
                return Err(Error::vk("vkCreateImageView")(e));
            }
        };
        Ok(Image {
            device: Arc::clone(device),
            raw,
            view,
            desc,
            allocated_bytes: memory.size,
            memory,
        })
    }

    /// Whether the image's memory is visible to the host (lavapipe, integrated GPUs).
    pub fn host_visible(&self) -> bool {
        self.memory.host_visible()
    }
}

pub(crate) fn color_range() -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: 1,
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        // SAFETY: submissions using the image have completed; view before image.
        unsafe {
            self.device.raw.destroy_image_view(self.view, None);
            self.device.raw.destroy_image(self.raw, None);
        }
    }
}

/// A sampler: linear or nearest filtering, clamped to the edge, normalised coordinates.
pub struct Sampler {
    device: Arc<Device>,
    pub(crate) raw: vk::Sampler,
}

impl Sampler {
    pub fn new(device: &Arc<Device>, linear: bool) -> Result<Sampler> {
        let filter = if linear {
            vk::Filter::LINEAR
        } else {
            vk::Filter::NEAREST
        };
        let edge = vk::SamplerAddressMode::CLAMP_TO_EDGE;
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(filter)
            .min_filter(filter)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(edge)
            .address_mode_v(edge)
            .address_mode_w(edge)
            .max_lod(0.0);
        // SAFETY: valid create info on a live device.
        let raw = unsafe { device.raw.create_sampler(&info, None) }
            .map_err(Error::vk("vkCreateSampler"))?;
        Ok(Sampler {
            device: Arc::clone(device),
            raw,
        })
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        // SAFETY: no pending work uses the sampler.
        unsafe { self.device.raw.destroy_sampler(self.raw, None) };
    }
}
