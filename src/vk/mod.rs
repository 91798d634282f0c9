//! Thin owning wrappers over ash. Every `unsafe` block of the crate lives here.
//!
//! Ownership mirrors Vulkan's: resources hold an `Arc<Device>`, the device
//! holds an `Arc<Instance>`, and `Drop` destroys children before parents.

mod buffer;
mod commands;
mod descriptors;
mod device;
mod image;
mod instance;
mod memory;
mod pipeline;

pub use ash::vk::{
    AccessFlags, BufferUsageFlags, DescriptorType, Format, FormatFeatureFlags, ImageLayout,
    ImageUsageFlags, PipelineStageFlags,
};
pub use buffer::Buffer;
pub use commands::{QueryPool, Recorder, Transition};
pub use descriptors::{Binding, DescriptorSet};
pub use device::{list_devices, Device, DeviceInfo, Limits};
pub use image::{Image, ImageDesc, Sampler};
pub use instance::{Instance, MessageLog};
pub use pipeline::{ComputePipeline, PipelineDesc};
