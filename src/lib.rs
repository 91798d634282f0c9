//! voxray: headless direct volume rendering by ray casting in Vulkan compute.
//!
//! A [`volume::Volume`] is uploaded once into a [`render::Renderer`]; each
//! [`render::Scene`] (ray function, transfer function, step) seen by a
//! [`render::Camera`] renders to a [`render::Frame`]. [`render::reference`]
//! is the f64 CPU marcher the tests hold the GPU to.

#![deny(clippy::undocumented_unsafe_blocks)]

#[macro_use]
mod named_enum;

#[cfg(feature = "cli")]
pub mod cli;
pub mod error;
pub mod input;
pub mod output;
pub mod render;
pub mod vk;
pub mod volume;

pub use error::{Error, Result};
