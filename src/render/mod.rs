//! Rendering: what to draw (`scene`), the GPU passes that draw it
//! (`passes`), the renderer that runs them frame by frame, and the oracles
//! the tests hold the GPU to (`oracles`).
#![forbid(unsafe_code)]

pub mod bricked;
mod frame;
mod gpu;
pub mod oracles;
pub mod passes;
mod renderer;
pub mod scene;
mod stats;
pub mod texels;

// The paths the library has always offered.
pub use oracles::{analytic, metrics, reference};
pub use passes::{bricks, march};
pub use scene::{camera, presets, tf2d, transfer};

pub use bricks::Brick;
pub use camera::{Camera, RayFrame, ViewAxis};
pub use frame::{encode_rgb_png, Frame, OutputKind};
pub use gpu::Gpu;
pub use renderer::{Renderer, MAX_IMAGE_SIDE};
pub use scene::{
    Classification, Compositing, Gradients, Integration, Lighting, Mode, Sampling, Scene, Shadows,
    TableSizes, DEFAULT_EARLY_EXIT,
};
pub use stats::{FrameStats, MemoryUse, PassTimes};
pub use texels::{Normalization, TexelFormat};
pub use transfer::{ControlPoint, TransferFunction};
