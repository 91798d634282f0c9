//! Rendering: scene description, camera, transfer function, and the passes.

pub mod analytic;
pub mod brick_distance;
pub mod bricks;
pub mod camera;
pub mod classification;
mod frame;
mod gpu;
pub mod gradient;
pub mod march;
pub mod metrics;
pub mod presets;
pub mod reference;
mod renderer;
pub mod scene;
mod scene_textures;
pub mod shadows;
mod stats;
pub mod texels;
pub mod tf2d;
pub mod transfer;
mod transfer_import;
mod upload;

pub use bricks::Brick;
pub use camera::{Camera, RayFrame, ViewAxis};
pub use frame::{Frame, OutputKind};
pub use gpu::Gpu;
pub use renderer::{Renderer, MAX_IMAGE_SIDE};
pub use scene::{Classification, Compositing, Gradients, Lighting, Mode, Sampling, Scene, Shadows};
pub use stats::{FrameStats, MemoryUse, PassTimes};
pub use texels::{Normalization, TexelFormat};
pub use transfer::{ControlPoint, TransferFunction};
