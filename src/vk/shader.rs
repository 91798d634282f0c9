//! What a compute shader declares, as `build.rs` reflects it from the
//! SPIR-V: its bindings, push block, specialisation constants and local
//! size. The generated code (`render::passes::shaders`) implements
//! [`Shader`] once per `shaders/*.comp`, so a pipeline, its descriptor set,
//! its push constants and its dispatch are typed by the shader they serve.

use std::hash::Hash;

use ash::vk;
use bytemuck::{Pod, Zeroable};

use super::buffer::{Buffer, BufferRange, TexelBuffer};
use super::image::{Image, Sampler};

/// One descriptor binding of set 0; binding `i` is `SLOTS[i]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slot {
    /// The GLSL name (a block's type name, or the variable's).
    pub name: &'static str,
    pub kind: vk::DescriptorType,
    /// An image's dimensionality (1, 2 or 3); 0 for buffers.
    pub dimensions: u8,
    /// Whether the image is an array of 2D layers (`sampler2DArray`, `image2DArray`).
    pub arrayed: bool,
    /// A storage image's format (the GLSL layout qualifier).
    pub format: Option<vk::Format>,
}

/// A compute shader's interface, reflected from its SPIR-V by `build.rs`.
pub trait Shader: 'static {
    /// The file stem under `shaders/`.
    const NAME: &'static str;
    const SPIRV: &'static [u8];
    /// `local_size_x/y/z`: the invocations of one workgroup.
    const LOCAL_SIZE: [u32; 3];
    /// Set 0's bindings, numbered from 0 without gaps.
    const SLOTS: &'static [Slot];
    /// The push-constant block (`()` without one); its size is the range.
    type Push: Pod;
    /// The specialisation constants (`()` without any).
    type Spec: Specialization;
    /// What each binding points at, by name.
    type Bindings<'a>: BindingList<'a>;
}

/// A block of specialisation constants: 4-byte fields, the n-th at offset
/// 4·n with `constant_id = IDS[n]`.
pub trait Specialization: Pod + Eq + Hash {
    const IDS: &'static [u32];
}

impl Specialization for () {
    const IDS: &'static [u32] = &[];
}

/// A boolean specialisation constant as Vulkan reads it (VkBool32).
#[repr(transparent)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Pod, Zeroable)]
pub struct Bool32(u32);

impl From<bool> for Bool32 {
    fn from(b: bool) -> Self {
        Bool32(b as u32)
    }
}

/// A combined image sampler, read in `layout`.
#[derive(Clone, Copy)]
pub struct Sampled<'a> {
    pub image: &'a Image,
    pub sampler: &'a Sampler,
    pub layout: vk::ImageLayout,
}

impl<'a> Sampled<'a> {
    /// An image uploaded for shader reads (SHADER_READ_ONLY_OPTIMAL).
    pub fn read_only(image: &'a Image, sampler: &'a Sampler) -> Sampled<'a> {
        Sampled {
            image,
            sampler,
            layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        }
    }

    /// An image a pass wrote as storage and left in GENERAL.
    pub fn general(image: &'a Image, sampler: &'a Sampler) -> Sampled<'a> {
        Sampled {
            image,
            sampler,
            layout: vk::ImageLayout::GENERAL,
        }
    }
}

/// What one binding points at.
#[derive(Clone, Copy)]
pub enum Binding<'a> {
    Sampled(Sampled<'a>),
    /// A storage image, always in GENERAL layout.
    Storage(&'a Image),
    Uniform(&'a Buffer),
    StorageBuffer(BufferRange<'a>),
    /// A uniform texel buffer (`samplerBuffer`).
    TexelBuffer(&'a TexelBuffer),
}

impl Binding<'_> {
    /// The descriptor type this binding writes.
    pub fn kind(&self) -> vk::DescriptorType {
        match self {
            Binding::Sampled(_) => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            Binding::Storage(_) => vk::DescriptorType::STORAGE_IMAGE,
            Binding::Uniform(_) => vk::DescriptorType::UNIFORM_BUFFER,
            Binding::StorageBuffer(_) => vk::DescriptorType::STORAGE_BUFFER,
            Binding::TexelBuffer(_) => vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
        }
    }
}

/// A shader's bindings by name (generated), in binding order.
pub trait BindingList<'a> {
    fn list(&self) -> Vec<Binding<'a>>;
}

/// Workgroups that cover `threads` invocations with groups of `local`.
pub fn group_count(threads: [u32; 3], local: [u32; 3]) -> [u32; 3] {
    [0, 1, 2].map(|a| threads[a].div_ceil(local[a].max(1)))
}
