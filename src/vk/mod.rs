//! Thin owning wrappers over ash. Every `unsafe` block of the crate lives here.
//!
//! Ownership mirrors Vulkan's: resources hold an `Arc<Device>`, the device
//! holds an `Arc<Instance>`, and `Drop` destroys children before parents.
//! Lifetimes carry the rest: a [`DescriptorSet`] borrows its pool and the
//! resources it points at, a [`Recorder`] borrows everything its commands
//! use until `submit` has waited for them, and pipelines, sets, push
//! constants and dispatches are typed by the [`Shader`] they serve.

mod buffer;
mod commands;
mod descriptors;
mod device;
mod image;
mod instance;
mod memory;
mod pipeline;
mod queries;
mod shader;

pub use ash::vk::{
    AccessFlags, BufferUsageFlags, DescriptorType, Format, FormatFeatureFlags, ImageLayout,
    ImageUsageFlags, PipelineStageFlags,
};
pub use buffer::{Buffer, BufferRange, TexelBuffer};
pub use commands::{Recorder, SetId, Transition};
pub use descriptors::{DescriptorPool, DescriptorSet};
pub use device::{list_devices, Device, DeviceInfo, Limits, PipelineBuild};
pub use image::{Image, ImageDesc, Sampler};
pub use instance::{Instance, MessageLog};
pub use pipeline::ComputePipeline;
pub use queries::QueryPool;
pub use shader::{
    group_count, Binding, BindingList, Bool32, Sampled, Shader, Slot, Specialization,
};
