//! A frame of a volume cut into pieces ([`Cut`]): the cut fitted to a
//! budget and the device, the brick ranges of any of its pieces, their ray
//! order, and their march one after another with each pixel's state carried.

use super::plan::{brick_at, front_to_back, pieces, pixels_meeting, Fit, Piece, PiecePass};
use super::{check, piece_texels, sort_last, Faces};
use crate::error::{Error, Result};
use crate::render::camera::{Camera, RayFrame};
use crate::render::frame::Frame;
use crate::render::gpu::Gpu;
use crate::render::renderer::Renderer;
use crate::render::scene::{Classification, Compositing, Scene};
use crate::render::stats::FrameStats;
use crate::render::texels::{gradient_texels, Normalization, TexelFormat};
use crate::volume::Voxels;

/// A frame of a volume cut into pieces: the scene as pieces march it, the
/// pieces, and the rays. Marching any of the pieces in [`Cut::order`], from
/// zeros, gives the state each ray leaves over their samples.
pub struct Cut<'a> {
    volume: &'a dyn Voxels,
    camera: &'a Camera,
    scene: Scene,
    size: (u32, u32),
    texels: (TexelFormat, Normalization),
    faces: Faces,
    pub pieces: Vec<Piece>,
    pub frame: RayFrame,
    /// Whether [`Cut::march`]'s image holds each pixel's state ([`PiecePass`]).
    pub states: bool,
}

impl<'a> Cut<'a> {
    /// `volume` cut into pieces whose textures each fit `budget` bytes and
    /// the device, for `scene` seen by `camera` in a `size` image.
    pub fn new(
        gpu: &Gpu,
        volume: (&'a dyn Voxels, Option<TexelFormat>),
        budget: u64,
        view: (&Scene, &'a Camera),
        size: (u32, u32),
    ) -> Result<Cut<'a>> {
        Cut::within(gpu.limits(), volume, budget, view, size)
    }

    /// [`Cut::new`] for a device of `limits` (ranks agree on the least of theirs).
    pub fn within(
        limits: crate::vk::Limits,
        (volume, format): (&'a dyn Voxels, Option<TexelFormat>),
        budget: u64,
        (scene, camera): (&Scene, &'a Camera),
        size: (u32, u32),
    ) -> Result<Cut<'a>> {
        scene.validate()?;
        check(scene)?;
        // The walk that keeps each piece to its bricks is the skipping walk
        // (back-to-front "over" has none: it asks each sample's brick).
        let scene = Scene {
            skip: true,
            ..scene.clone()
        };
        let format = format.unwrap_or(TexelFormat::R32F);
        let (dims, spacing) = (volume.dims(), volume.spacing());
        let edges = scene.brick.edges(spacing);
        let grid = crate::render::bricks::brick_grid(dims, edges);
        let texels = (volume, format);
        let pieces = fit_pieces(limits, texels, (&scene, size), budget, (edges, grid))?;
        Ok(Cut {
            volume,
            camera,
            frame: camera.frame(volume.extent(), size.0, size.1),
            texels: (format, Normalization::of(volume)),
            faces: Faces {
                dims,
                spacing,
                edges,
                grid,
            },
            scene,
            size,
            pieces,
            states: false,
        })
    }

    /// How partial images of this cut meet across ranks whose slabs lie
    /// along `axis` (sort_last).
    pub fn meet(&self, axis: usize) -> sort_last::Meet {
        sort_last::Meet {
            mode: self.scene.mode,
            axis,
            stop: self.scene.stop_opacity() as f32,
            finish: sort_last::Finish::of(&self.scene, &self.texels.1),
        }
    }

    /// Whether the pieces take the whole volume's brick ranges ([`Cut::ranges`]):
    /// composite's occupancy widens each brick by its neighbours', across pieces too.
    pub fn needs_ranges(&self) -> bool {
        self.scene.mode == crate::render::Mode::Composite && self.scene.skips()
    }

    /// The brick ranges of the bricks the pieces `of` own (the others
    /// [+max, −max]), a brick pass a piece; over every piece, the whole's.
    pub fn ranges(
        &self,
        slot: &mut Option<Renderer>,
        gpu: &Gpu,
        of: &[usize],
    ) -> Result<Vec<[f32; 2]>> {
        let Faces { edges, grid, .. } = self.faces;
        let mut all = vec![[f32::MAX, -f32::MAX]; grid.iter().product::<u32>() as usize];
        for piece in of.iter().map(|&i| &self.pieces[i]) {
            let own = load(slot, gpu, (self.volume, piece), self.texels)?.own_ranges(edges)?;
            for (i, r) in own.into_iter().enumerate() {
                if piece.owns(brick_at(i, grid)) {
                    all[i] = r;
                }
            }
        }
        Ok(all)
    }

    /// The pieces `of` in the order every ray meets them: front to back, or
    /// back to front for "over".
    pub fn order(&self, of: &[usize]) -> Vec<usize> {
        let bounds = self.faces.between(&self.pieces);
        let mut order: Vec<usize> = front_to_back(&self.pieces, &self.frame, bounds)
            .into_iter()
            .filter(|i| of.contains(i))
            .collect();
        if self.scene.mode == crate::render::Mode::Composite
            && self.scene.compositing == Compositing::Over
        {
            order.reverse();
        }
        order
    }

    /// Marches the pieces `order` (from [`Cut::order`]) one after another,
    /// each pixel's state carried between them, with the whole volume's
    /// brick ranges `whole` when [`Cut::needs_ranges`]; the frame and the
    /// statistics summed over the pieces.
    pub fn march(
        &self,
        slot: &mut Option<Renderer>,
        gpu: &Gpu,
        order: &[usize],
        mut whole: Option<Vec<[f32; 2]>>,
    ) -> Result<(Frame, FrameStats)> {
        let (scene, size) = (&self.scene, self.size);
        let mut out: Option<(Frame, FrameStats)> = None;
        for (n, &i) in order.iter().enumerate() {
            let r = load(slot, gpu, (self.volume, &self.pieces[i]), self.texels)?;
            if n == 0 {
                r.set_whole_ranges(whole.take());
            }
            // Where its samples and the reads around them lie: two steps and two voxels out.
            let near = self.faces.around(&self.pieces[i], 2.0 * scene.step + 2.0);
            let pass = Some(PiecePass {
                piece: self.pieces[i],
                carried: n > 0,
                pixels: pixels_meeting(&self.frame, near, size),
                states: self.states,
            });
            let (image, stats) = r.render_carried(scene, self.camera, size, pass)?;
            out = Some(match out {
                Some((_, mut total)) => {
                    total.add_piece(&stats);
                    (image, total)
                }
                None => (image, stats),
            });
        }
        out.ok_or_else(|| Error::Internal("a frame of no pieces".into()))
    }
}

/// `piece` of `volume` in the renderer in `slot` (made for the first one).
fn load<'a>(
    slot: &'a mut Option<Renderer>,
    gpu: &Gpu,
    (volume, piece): (&dyn Voxels, &Piece),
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

/// The pieces of `volume` whose textures fit `budget` and the device, with
/// room left in its heap for what a frame holds beside them (`frame`: the
/// image's pixels).
fn fit_pieces(
    limits: crate::vk::Limits,
    (volume, format): (&dyn Voxels, TexelFormat),
    (scene, frame): (&Scene, (u32, u32)),
    budget: u64,
    (edges, grid): ([u32; 3], [u32; 3]),
) -> Result<Vec<Piece>> {
    let gradient = gradient_texels(scene.gradients)
        .filter(|_| scene.needs_gradient_texture())
        .map_or(0, |(_, bytes)| bytes);
    // A pre-classified piece holds its colours too.
    let classified = match scene.classification {
        Classification::Pre => crate::render::passes::classify::classified_volume([1; 3]).bytes(),
        _ => 0,
    };
    let reserve = beside_textures(scene, frame, grid);
    let fit = fit_within(limits, (format, [gradient, classified]), reserve, budget);
    pieces(volume.dims(), (edges, grid), apron(scene), fit)
}

/// A piece's room: at most `budget` bytes of textures (values as `format`,
/// `beside` bytes a voxel more), each within the device's allocation and
/// side limits, all within its heap less `reserve`.
fn fit_within(
    mut limits: crate::vk::Limits,
    (format, beside): (TexelFormat, [u64; 2]),
    reserve: u64,
    budget: u64,
) -> Fit {
    limits.device_local_heap_bytes = limits.device_local_heap_bytes.saturating_sub(reserve);
    let device = crate::render::texels::size_limit(&limits, Some(format), beside);
    Fit {
        texel_bytes: device.device_bytes_per_voxel,
        bytes: budget.min(
            device
                .device_voxels
                .saturating_mul(device.device_bytes_per_voxel),
        ),
        side: device.device_side,
    }
}

/// Device bytes a frame in pieces holds beside a piece's textures: the
/// output, carry and readback images (RGBA32F), the largest table (the
/// pre-integrated one's two RGBA32F layers), the brick map's buffers over
/// the whole grid (ranges and occupancy), and a MiB to spare.
fn beside_textures(scene: &Scene, (w, h): (u32, u32), grid: [u32; 3]) -> u64 {
    let images = 3 * u64::from(w) * u64::from(h) * 16;
    let table = 2 * u64::from(scene.tables.preint).pow(2) * 16;
    let bricks = grid.iter().map(|&g| u64::from(g)).product::<u64>() * 16;
    images + table + bricks + (1 << 20)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 100 MiB heap less a 10 MiB reserve holds R32F values, RGBA16F
    /// gradients and an RGBA16F pre-classified volume (20 bytes a voxel) of
    /// ⌊90 MiB / 20⌋ voxels; an allocation limit of 32 MiB caps the largest
    /// texture (8 bytes a voxel: 4 Mi voxels); the budget caps them all.
    #[test]
    fn a_piece_fits_the_heap_beside_the_frame() {
        let mib = 1u64 << 20;
        let limits = crate::vk::Limits {
            max_image_dimension_1d: 4096,
            max_image_dimension_2d: 4096,
            max_image_dimension_3d: 2048,
            max_allocation_bytes: 100 * mib,
            max_storage_buffer_range: 128 * mib,
            storage_offset_alignment: 16,
            max_texel_buffer_elements: 128 * mib,
            device_local_heap_bytes: 100 * mib,
            max_push_constants_bytes: 128,
            timestamp_period_ns: 1,
            timestamps: true,
        };
        let beside = (TexelFormat::R32F, [8, 8]);
        let fit = fit_within(limits, beside, 10 * mib, u64::MAX);
        assert_eq!((fit.texel_bytes, fit.side), (20, 2048));
        assert_eq!(fit.bytes, 90 * mib / 20 * 20);
        let small = crate::vk::Limits {
            max_allocation_bytes: 32 * mib,
            ..limits
        };
        assert_eq!(
            fit_within(small, beside, 10 * mib, u64::MAX).bytes,
            4 * mib * 20
        );
        assert_eq!(fit_within(limits, beside, 10 * mib, 1000).bytes, 1000);
    }
}
