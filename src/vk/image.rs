//! Images (1D lookup tables, 2D output and tables, 2D arrays of tables, 3D
//! volumes), their views and samplers.

use std::sync::Arc;

use ash::vk;

use super::device::Device;
use super::memory::Memory;
use crate::error::{Error, Result};

/// What an image is; `extent` uses 1 for unused dimensions. An `arrayed`
/// image is 2D with `extent[2]` layers (a `sampler2DArray`: bilinear within
/// a layer, four taps where a 3D image's trilinear filter takes eight).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageDesc {
    pub extent: [u32; 3],
    pub format: vk::Format,
    pub usage: vk::ImageUsageFlags,
    pub dimensions: u8,
    pub arrayed: bool,
}

impl ImageDesc {
    pub fn volume(extent: [u32; 3], format: vk::Format, usage: vk::ImageUsageFlags) -> Self {
        ImageDesc {
            extent,
            format,
            usage,
            dimensions: 3,
            arrayed: false,
        }
    }

    /// `layers` 2D images of `width` × `height`, one arrayed image.
    pub fn layers(
        [width, height, layers]: [u32; 3],
        format: vk::Format,
        usage: vk::ImageUsageFlags,
    ) -> Self {
        ImageDesc {
            extent: [width, height, layers],
            format,
            usage,
            dimensions: 2,
            arrayed: true,
        }
    }

    /// The Vulkan extent and array layers.
    fn extent_and_layers(&self) -> (vk::Extent3D, u32) {
        let [width, height, depth] = self.extent;
        if self.arrayed {
            (
                vk::Extent3D {
                    width,
                    height,
                    depth: 1,
                },
                depth,
            )
        } else {
            (
                vk::Extent3D {
                    width,
                    height,
                    depth,
                },
                1,
            )
        }
    }

    pub fn plane(width: u32, height: u32, format: vk::Format, usage: vk::ImageUsageFlags) -> Self {
        ImageDesc {
            extent: [width, height, 1],
            format,
            usage,
            dimensions: 2,
            arrayed: false,
        }
    }

    pub fn table(len: u32, format: vk::Format, usage: vk::ImageUsageFlags) -> Self {
        ImageDesc {
            extent: [len, 1, 1],
            format,
            usage,
            dimensions: 1,
            arrayed: false,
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
            2 if self.arrayed => (vk::ImageType::TYPE_2D, vk::ImageViewType::TYPE_2D_ARRAY),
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
    /// Linear and mapped (`new_host_written`): the only image whose rows
    /// `write_rows` / `read_rows` hand out.
    host_written: bool,
}

impl Image {
    /// A device-local, optimally tiled image with a view over all of it.
    pub fn new(device: &Arc<Device>, desc: ImageDesc, what: &str) -> Result<Image> {
        Image::create(
            device,
            desc,
            what,
            vk::ImageTiling::OPTIMAL,
            vk::MemoryPropertyFlags::DEVICE_LOCAL,
        )
    }

    /// A linearly tiled image in memory that is both device-local and
    /// host-visible (lavapipe, integrated GPUs), in PREINITIALIZED layout,
    /// for the host to write in place with `write_rows`: no staging copy.
    /// `None` where the device offers no such image.
    pub fn new_host_written(
        device: &Arc<Device>,
        desc: ImageDesc,
        what: &str,
    ) -> Result<Option<Image>> {
        if desc.arrayed {
            // Written row by row through one subresource layout: not layers.
            return Ok(None);
        }
        let (image_type, _) = desc.kinds();
        // SAFETY: property query on a live physical device.
        let props = unsafe {
            device
                .instance
                .raw
                .get_physical_device_image_format_properties(
                    device.physical,
                    desc.format,
                    image_type,
                    vk::ImageTiling::LINEAR,
                    desc.usage,
                    vk::ImageCreateFlags::empty(),
                )
        };
        let fits = props.is_ok_and(|p| {
            p.max_extent.width >= desc.extent[0]
                && p.max_extent.height >= desc.extent[1]
                && p.max_extent.depth >= desc.extent[2]
        });
        let mapped = vk::MemoryPropertyFlags::DEVICE_LOCAL
            | vk::MemoryPropertyFlags::HOST_VISIBLE
            | vk::MemoryPropertyFlags::HOST_COHERENT;
        let has_memory = (0..device.memory_properties.memory_type_count).any(|i| {
            device.memory_properties.memory_types[i as usize]
                .property_flags
                .contains(mapped)
        });
        if !fits || !has_memory {
            return Ok(None);
        }
        match Image::create(device, desc, what, vk::ImageTiling::LINEAR, mapped) {
            Ok(mut image) => {
                image.host_written = true;
                Ok(Some(image))
            }
            Err(Error::Unsupported(_)) => Ok(None),
            Err(e) => Err(e),
        }
    }

    fn create(
        device: &Arc<Device>,
        desc: ImageDesc,
        what: &str,
        tiling: vk::ImageTiling,
        memory_flags: vk::MemoryPropertyFlags,
    ) -> Result<Image> {
        let limits = device.limits;
        let max_dim = match desc.dimensions {
            1 => limits.max_image_dimension_1d,
            2 => limits.max_image_dimension_2d,
            _ => limits.max_image_dimension_3d,
        };
        // An arrayed image's layers are within every device's minimum, 256.
        let sides = if desc.arrayed { 2 } else { 3 };
        if let Some(&too_big) = desc.extent[..sides].iter().find(|&&e| e > max_dim) {
            return Err(Error::DeviceLimit {
                what: what.to_string(),
                detail: format!(
                    "extent {too_big} in {:?}, maxImageDimension{}D is {max_dim}",
                    desc.extent, desc.dimensions
                ),
            });
        }
        let (image_type, view_type) = desc.kinds();
        let (extent, layers) = desc.extent_and_layers();
        let initial_layout = if tiling == vk::ImageTiling::LINEAR {
            vk::ImageLayout::PREINITIALIZED
        } else {
            vk::ImageLayout::UNDEFINED
        };
        let info = vk::ImageCreateInfo::default()
            .image_type(image_type)
            .format(desc.format)
            .extent(extent)
            .mip_levels(1)
            .array_layers(layers)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(tiling)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(initial_layout);
        // SAFETY: valid create info on a live device.
        let raw =
            unsafe { device.raw.create_image(&info, None) }.map_err(Error::vk("vkCreateImage"))?;
        device.name_object(raw, what);
        // SAFETY: `raw` was just created from this device.
        let requirements = unsafe { device.raw.get_image_memory_requirements(raw) };
        let memory = match Memory::allocate(
            device,
            requirements,
            memory_flags,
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
            host_written: false,
        })
    }

    /// Fills a host-written image row by row: `fill(row, bytes)` gets row
    /// `row = z · height + y` as `width · texel_bytes` bytes. Returns false
    /// (writing nothing) for an image whose memory the host cannot see.
    pub fn write_rows(&mut self, mut fill: impl FnMut(usize, &mut [u8])) -> bool {
        self.rows(|row, start, len| {
            // SAFETY: the row lies inside the mapped allocation (`rows`
            // checked), and `&mut self` makes this its only view.
            fill(row, unsafe { std::slice::from_raw_parts_mut(start, len) })
        })
    }

    /// Reads a host-written image's rows as `write_rows` hands them out;
    /// false for any other image. Vulkan promises a linear image's bytes
    /// to the host in GENERAL and PREINITIALIZED only: past the move to
    /// SHADER_READ_ONLY this relies on a CPU device (lavapipe's layouts
    /// change nothing), the one kind that reads them (bricks/host.rs).
    pub(crate) fn read_rows(&self, mut each: impl FnMut(usize, &[u8])) -> bool {
        self.rows(|row, start, len| {
            // SAFETY: as in `write_rows`; the shared borrow of `self` keeps
            // `write_rows` out while these views live.
            each(row, unsafe { std::slice::from_raw_parts(start, len) })
        })
    }

    /// Each row's start in the mapping and its length, every row checked
    /// inside the allocation before the first is handed out.
    fn rows(&self, mut each: impl FnMut(usize, *mut u8, usize)) -> bool {
        let Some(base) = self.memory.mapped.filter(|_| self.host_written) else {
            return false;
        };
        let sub = vk::ImageSubresource::default().aspect_mask(vk::ImageAspectFlags::COLOR);
        // SAFETY: a linear image created by `new_host_written` (host_written).
        let layout = unsafe { self.device.raw.get_image_subresource_layout(self.raw, sub) };
        let [w, h, d] = self.desc.extent.map(|e| e as u64);
        let row_bytes = w * self.desc.texel_bytes();
        let at = |z: u64, y: u64| layout.offset + z * layout.depth_pitch + y * layout.row_pitch;
        if d * h == 0 || at(d - 1, h - 1) + row_bytes > self.memory.size {
            return false;
        }
        for z in 0..d {
            for y in 0..h {
                // SAFETY: inside the mapping (the last row's end checked above;
                // pitches are non-negative, so every earlier row ends before it).
                let start = unsafe { base.add(at(z, y) as usize) };
                each((z * h + y) as usize, start, row_bytes as usize);
            }
        }
        true
    }
}

/// Every layer of the one mip level of a colour image.
pub(crate) fn color_range() -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: vk::REMAINING_ARRAY_LAYERS,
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
