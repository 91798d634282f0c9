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

mod plan;

pub use plan::{brick_at, front_to_back, pieces, pixels_meeting, Fit, Piece, PiecePass};

use glam::DVec3;

use super::camera::Camera;
use super::frame::Frame;
use super::gpu::Gpu;
use super::renderer::Renderer;
use super::scene::{Classification, Compositing, Integration, Sampling, Scene, Shadows};
use super::stats::FrameStats;
use super::texels::{gradient_texels, Normalization, TexelFormat};
use crate::error::{Error, Result};
use crate::volume::Volume;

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
    (volume, format): (&Volume, Option<TexelFormat>),
    budget: u64,
    (scene, camera): (&Scene, &Camera),
    (width, height): (u32, u32),
) -> Result<(Frame, InPieces)> {
    scene.validate()?;
    check(scene)?;
    // The walk that keeps each piece to its bricks is the skipping walk.
    let scene = Scene {
        skip: true,
        ..scene.clone()
    };
    let format = format.unwrap_or(TexelFormat::R32F);
    let gradient = gradient_texels(scene.gradients)
        .filter(|_| scene.needs_gradient_texture())
        .map_or(0, |(_, bytes)| bytes);
    let edges = scene.brick.edges(volume.spacing);
    let grid = super::bricks::brick_grid(volume.dims, edges);
    // At most the budget, and what the device holds of one texture.
    let device = super::texels::size_limit(&gpu.limits(), Some(format), gradient);
    let texel_bytes = format.bytes() + gradient;
    let fit = Fit {
        texel_bytes,
        bytes: budget.min(device.device_voxels.saturating_mul(texel_bytes)),
        side: device.device_side,
    };
    let pieces = pieces(volume.dims, (edges, grid), apron(&scene), fit)?;
    let extent = [0, 1, 2].map(|a| volume.dims[a] as f64 * volume.spacing[a]);
    let frame = camera.frame(extent, width, height);
    let bounds = [0, 1, 2].map(|a| {
        let mut starts: Vec<u32> = pieces.iter().map(|p| p.bricks[a][0]).collect();
        starts.sort_unstable();
        starts.dedup();
        // Brick b starts at voxel coordinate b·E + ½ (passes/bricks).
        let world = |b: u32| (f64::from(b * edges[a]) + 0.5) * volume.spacing[a];
        starts.into_iter().skip(1).map(world).collect::<Vec<f64>>()
    });
    let norm = Normalization::of(volume);
    let mut slot: Option<Renderer> = None;
    let texels = (format, norm);
    // Composite's occupancy widens each brick by its neighbours' ranges,
    // across pieces too: the whole volume's ranges first, a brick pass a piece.
    let mut whole = None;
    if scene.mode == super::scene::Mode::Composite {
        let mut all = vec![[f32::MAX, -f32::MAX]; grid.iter().product::<u32>() as usize];
        for piece in &pieces {
            let own = load(&mut slot, gpu, (volume, piece), texels)?.own_ranges(edges)?;
            for (i, r) in own.into_iter().enumerate() {
                if piece.owns(brick_at(i, grid)) {
                    all[i] = r;
                }
            }
        }
        whole = Some(all);
    }
    let mut out: Option<(Frame, FrameStats)> = None;
    for (n, &i) in front_to_back(&pieces, &frame, bounds).iter().enumerate() {
        let r = load(&mut slot, gpu, (volume, &pieces[i]), texels)?;
        if n == 0 {
            r.set_whole_ranges(whole.take());
        }
        let near = world_box(volume, &scene, (edges, grid), &pieces[i]);
        let pixels = pixels_meeting(&frame, near, (width, height));
        let pass = Some((n > 0, pixels));
        let (image, stats) = r.render_carried(&scene, camera, (width, height), pass)?;
        out = Some(match out {
            Some((_, mut total)) => {
                total.add_piece(&stats);
                (image, total)
            }
            None => (image, stats),
        });
    }
    let (image, stats) =
        out.ok_or_else(|| Error::Internal("a volume cut into no pieces".into()))?;
    Ok((
        image,
        InPieces {
            stats,
            pieces: pieces.len(),
        },
    ))
}

/// `piece` of `volume` in the renderer in `slot` (made for the first one).
fn load<'a>(
    slot: &'a mut Option<Renderer>,
    gpu: &Gpu,
    (volume, piece): (&Volume, &Piece),
    (format, norm): (TexelFormat, Normalization),
) -> Result<&'a mut Renderer> {
    let texels = piece_texels(volume, piece)?;
    match slot {
        Some(r) => {
            r.load_piece((*piece, &texels))?;
            Ok(r)
        }
        None => Ok(slot.insert(Renderer::for_piece(gpu, (*piece, &texels), format, norm)?)),
    }
}

/// Voxels of the whole around a piece's bricks that its samples may read:
/// two steps back (the segment into a piece's first sample and its
/// curvature shift; a first hit's bisection needs one), the trilinear
/// footprint, and one voxel either side for central differences, with one
/// to spare.
fn apron(scene: &Scene) -> u32 {
    (2.0 * scene.step).ceil() as u32 + 3
}

/// The world box around a piece's bricks where its samples and the reads
/// around them lie: its bricks' voxel coordinates (the first and last
/// reaching the volume's faces), two steps and two voxels wider.
fn world_box(
    volume: &Volume,
    scene: &Scene,
    (edges, grid): ([u32; 3], [u32; 3]),
    piece: &Piece,
) -> [DVec3; 2] {
    let margin = 2.0 * scene.step + 2.0;
    let side = |a: usize, b: u32, end: f64| match b {
        0 => 0.0,
        b if b == grid[a] => end,
        b => f64::from(b * edges[a]) + 0.5,
    };
    let corner = |k: usize, out: f64| {
        DVec3::from_array([0, 1, 2].map(|a| {
            let d = f64::from(volume.dims[a]);
            (side(a, piece.bricks[a][k], d) + out) * volume.spacing[a]
        }))
    };
    [corner(0, -margin), corner(1, margin)]
}

/// Refuses what a piece cannot render as the whole volume would.
fn check(scene: &Scene) -> Result<()> {
    let refused =
        if scene.mode == super::scene::Mode::Composite && scene.compositing == Compositing::Over {
            Some("--compositing over (back to front)")
        } else if scene.classification == Classification::Pre {
            Some("--classification pre")
        } else if scene.shadows != Shadows::Off {
            Some("--shadows")
        } else if scene.integration != Integration::Sampled {
            Some("--integration exact or voxels")
        } else if scene.sampling != Sampling::Ray {
            Some("--sampling planes")
        } else {
            None
        };
    match refused {
        Some(what) => Err(Error::Scene(format!(
            "rendering in pieces (--device-memory) does not take {what} yet"
        ))),
        None => Ok(()),
    }
}

/// The texels of `piece`: the whole's voxels from its origin, the last one
/// repeated past the whole's end (the sampler's clamp, on a power-of-two side).
fn piece_texels(volume: &Volume, piece: &Piece) -> Result<Volume> {
    let [tx, ty, tz] = piece.texels.map(|t| t as usize);
    let at = |a: usize, i: usize| (piece.origin[a] as usize + i).min(volume.dims[a] as usize - 1);
    let (wx, wy) = (volume.dims[0] as usize, volume.dims[1] as usize);
    let mut data = Vec::with_capacity(tx * ty * tz);
    for z in 0..tz {
        for y in 0..ty {
            let row = (at(2, z) * wy + at(1, y)) * wx;
            data.extend((0..tx).map(|x| volume.data[row + at(0, x)]));
        }
    }
    Volume::new(piece.texels, volume.spacing, volume.dtype, data)
}
