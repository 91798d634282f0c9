//! What keeps a volume for frame after frame (`voxray render --orbit`,
//! Python's `Renderer`): the whole volume on the device in one renderer,
//! or, past a budget or a device limit, nothing between frames: each frame
//! uploads the volume's pieces in turn, the image of the whole volume.

use crate::error::{Error, Result};
use crate::render::camera::Camera;
use crate::render::frame::Frame;
use crate::render::gpu::Gpu;
use crate::render::renderer::Renderer;
use crate::render::scene::Scene;
use crate::render::stats::FrameStats;
use crate::render::texels::TexelFormat;
use crate::volume::{Source, Volume, Voxels};

pub enum Held {
    Whole(Box<Renderer>),
    Pieces {
        /// Bytes a piece's textures may take (`u64::MAX`: the device's limits).
        budget: u64,
        format: Option<TexelFormat>,
        /// Why, when no budget asked: the device's refusal of the whole volume.
        refused: Option<(String, String)>,
    },
}

impl Held {
    /// The volume `data` on `gpu`: in pieces of `budget` bytes when one is
    /// given, or of what the device takes when it refuses the whole volume.
    pub fn new(
        gpu: &Gpu,
        data: &Volume,
        format: Option<TexelFormat>,
        budget: Option<u64>,
    ) -> Result<Held> {
        if let Some(budget) = budget {
            let refused = None;
            return Ok(Held::Pieces {
                budget,
                format,
                refused,
            });
        }
        match Renderer::new(gpu, data, format) {
            Ok(r) => Ok(Held::Whole(Box::new(r))),
            Err(Error::DeviceLimit { what, detail }) => Ok(Held::Pieces {
                budget: u64::MAX,
                format,
                refused: Some((what, detail)),
            }),
            Err(e) => Err(e),
        }
    }

    /// `source` on `gpu`: [`Held::new`] of a volume in memory; a volume
    /// left in its file is read in pieces of `budget` bytes (or of what the
    /// device takes), piece by piece for every frame.
    pub fn of(
        gpu: &Gpu,
        source: &Source,
        format: Option<TexelFormat>,
        budget: Option<u64>,
    ) -> Result<Held> {
        match source {
            Source::Memory(volume) => Held::new(gpu, volume, format, budget),
            Source::Disk(_) => Ok(Held::Pieces {
                budget: budget.unwrap_or(u64::MAX),
                format,
                refused: None,
            }),
        }
    }

    /// The texel format of the volume (or its pieces) on the device.
    pub fn format(&self) -> TexelFormat {
        match self {
            Held::Whole(r) => r.format(),
            Held::Pieces { format, .. } => format.unwrap_or(TexelFormat::R32F),
        }
    }

    /// The renderer holding the whole volume, when it is held whole.
    pub fn whole(&mut self) -> Option<&mut Renderer> {
        match self {
            Held::Whole(r) => Some(r),
            Held::Pieces { .. } => None,
        }
    }

    /// A frame of `scene` seen by `camera`, its statistics, and how many
    /// pieces made it (1: the volume whole).
    pub fn render(
        &mut self,
        gpu: &Gpu,
        data: &dyn Voxels,
        (scene, camera): (&Scene, &Camera),
        (w, h): (u32, u32),
    ) -> Result<(Frame, FrameStats, usize)> {
        match self {
            Held::Whole(r) => {
                let (frame, stats) = r.render(scene, camera, w, h)?;
                Ok((frame, stats, 1))
            }
            Held::Pieces {
                budget,
                format,
                refused,
            } => {
                // A scene pieces cannot take meets the device's refusal.
                let cannot = super::refusal(scene.shadows, scene.integration, scene.sampling);
                if let (Some((what, detail)), Some(option)) = (refused, cannot) {
                    return Err(Error::DeviceLimit {
                        what: what.clone(),
                        detail: format!("{detail}; rendering in pieces does not take {option}"),
                    });
                }
                let volume: (&dyn Voxels, _) = (data, *format);
                let (frame, done) = super::render(gpu, volume, *budget, (scene, camera), (w, h))?;
                Ok((frame, done.stats, done.pieces))
            }
        }
    }
}
