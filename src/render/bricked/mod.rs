//! Volumes bigger than a device budget (`--device-memory`), rendered in
//! pieces on one device: sort-last, in one process.
//!
//! The volume is cut into pieces of whole brick-map bricks with an apron
//! ([`plan`]). Each piece is uploaded in turn and marched over the whole
//! volume's sample lattice, taking only the samples in its own bricks (the
//! skipping walk with an occupancy that marks every other brick empty, so
//! no sample moves and each belongs to one piece). Pieces go front to back
//! for every ray at once; each pixel's state (composite's colour, the
//! running max, min or sum, the first hit) passes from piece to piece in a
//! carry image, so each ray adds its samples in the single-volume order and
//! stops where it would: the image is the single-volume render's.

mod cut;
mod held;
mod plan;
pub mod sort_last;

pub use cut::Cut;
pub use held::Held;

pub use plan::{brick_at, front_to_back, pieces, pixels_meeting, Fit, Piece, PiecePass};

use glam::DVec3;

use super::camera::Camera;
use super::frame::Frame;
use super::gpu::Gpu;
use super::scene::{Integration, Sampling, Scene, Shadows};
use super::stats::FrameStats;
use super::texels::TexelFormat;
use crate::error::{Error, Result};
use crate::volume::{Volume, Voxels};

/// What a frame in pieces did beside its image: the frame's statistics
/// (summed over the pieces) and the pieces' count.
#[derive(Debug, Clone)]
pub struct InPieces {
    pub stats: FrameStats,
    pub pieces: usize,
}

/// Renders `scene` of `volume` seen by `camera` into a `width` × `height`
/// frame in pieces whose textures each fit `budget` bytes.
pub fn render(
    gpu: &Gpu,
    volume: (&dyn Voxels, Option<TexelFormat>),
    budget: u64,
    view: (&Scene, &Camera),
    size: (u32, u32),
) -> Result<(Frame, InPieces)> {
    let cut = Cut::new(gpu, volume, budget, view, size)?;
    let all: Vec<usize> = (0..cut.pieces.len()).collect();
    let mut slot = None;
    let whole = match cut.needs_ranges() {
        true => Some(cut.ranges(&mut slot, gpu, &all)?),
        false => None,
    };
    let (image, stats) = cut.march(&mut slot, gpu, &cut.order(&all), whole)?;
    let pieces = cut.pieces.len();
    Ok((image, InPieces { stats, pieces }))
}

/// The world coordinates of the brick map's faces.
struct Faces {
    dims: [u32; 3],
    spacing: [f64; 3],
    edges: [u32; 3],
    grid: [u32; 3],
}

impl Faces {
    /// Where brick b starts along axis a (brick b spans voxel coordinates
    /// b·E + ½ …: passes/bricks), the first at the volume's face and the
    /// one past the last at the other.
    fn at(&self, a: usize, b: u32) -> f64 {
        let voxels = match b {
            0 => 0.0,
            b if b == self.grid[a] => f64::from(self.dims[a]),
            b => f64::from(b * self.edges[a]) + 0.5,
        };
        voxels * self.spacing[a]
    }

    /// Where pieces meet along each axis: each piece's first brick's face,
    /// but the volume's own.
    fn between(&self, pieces: &[Piece]) -> [Vec<f64>; 3] {
        [0, 1, 2].map(|a| {
            let mut starts: Vec<u32> = pieces.iter().map(|p| p.bricks[a][0]).collect();
            starts.sort_unstable();
            starts.dedup();
            starts.into_iter().skip(1).map(|b| self.at(a, b)).collect()
        })
    }

    /// The world box around `piece`'s bricks, `margin` voxels wider on every side.
    fn around(&self, piece: &Piece, margin: f64) -> [DVec3; 2] {
        let corner = |k: usize, out: f64| {
            DVec3::from_array(
                [0, 1, 2].map(|a| self.at(a, piece.bricks[a][k]) + out * self.spacing[a]),
            )
        };
        [corner(0, -margin), corner(1, margin)]
    }
}

/// Refuses what a piece cannot render as the whole volume would.
fn check(scene: &Scene) -> Result<()> {
    match refusal(scene.shadows, scene.integration, scene.sampling) {
        Some(what) => Err(Error::Scene(format!(
            "rendering in pieces (a volume past the device, --device-memory, mpirun) does not take {what}"
        ))),
        None => Ok(()),
    }
}

/// What of a scene's options a render in pieces cannot take (None: it
/// takes them all). Shadows need the light's path through other pieces'
/// voxels; closed-form integration walks cells, not the sample lattice that
/// pieces share out by brick; sampling planes step up to δ / cos θ, further
/// than an apron sized for δ reaches.
pub fn refusal(
    shadows: Shadows,
    integration: Integration,
    sampling: Sampling,
) -> Option<&'static str> {
    if shadows != Shadows::Off {
        Some("--shadows")
    } else if integration != Integration::Sampled {
        Some("--integration exact or voxels")
    } else if sampling != Sampling::Ray {
        Some("--sampling planes")
    } else {
        None
    }
}

/// The texels of `piece`: the whole's voxels from its origin, the last one
/// repeated past the whole's end (the sampler's clamp, on a power-of-two side).
fn piece_texels(volume: &dyn Voxels, piece: &Piece) -> Result<Volume> {
    let data = volume.read_box(piece.origin, piece.texels)?;
    Volume::new(piece.texels, volume.spacing(), volume.dtype(), data)
}
