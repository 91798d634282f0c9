//! Empty-space skipping: the min/max brick map (built once per volume and
//! brick size) and the occupancy a scene derives from it (rebuilt whenever
//! the transfer function, window, isovalue or mode changes).

use std::sync::Arc;

mod host;
mod occupancy;

pub use occupancy::RangeMax;

use super::march::MarchParams;
use super::shaders::{bricks, Bricks};
use super::OneOff;
use crate::error::Result;
use crate::render::bricked::Piece;
use crate::render::scene::Scene;
use crate::vk::{Buffer, BufferUsageFlags, ComputePipeline, Device, Image, Sampled, Sampler};

/// Brick edges `--brick` accepts along the finest axis.
pub const BRICK_SIZES: [u32; 3] = [4, 8, 16];

/// The longest explicit brick edge, in voxels.
pub const MAX_BRICK_EDGE: u32 = 64;

/// How big a brick is, in voxels per axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Brick {
    /// B voxels along the finest axis and, along coarser ones, as many as keep
    /// the brick nearest a cube in world units (at least one): B³ on an
    /// isotropic grid, 8×8×1 for 8 on a CT of 0.57 mm pixels and 5 mm slices,
    /// where 8³ bricks would be 4.6 × 4.6 × 40 mm and hold the march to slabs
    /// eight slices deep around every rib.
    Cubic(u32),
    /// Explicit edges per axis.
    Voxels([u32; 3]),
}

impl Brick {
    /// The edges in voxels per axis on a grid of this spacing.
    pub fn edges(self, spacing: [f64; 3]) -> [u32; 3] {
        match self {
            Brick::Cubic(b) => {
                let finest = crate::volume::finest_spacing(spacing);
                spacing.map(|s| ((b as f64 * finest / s).round() as u32).clamp(1, b))
            }
            Brick::Voxels(e) => e,
        }
    }

    /// Whether the shape is one this renderer takes: 4, 8 or 16 along the
    /// finest axis, or explicit edges of 1 to 64 voxels.
    pub fn is_valid(self) -> bool {
        match self {
            Brick::Cubic(b) => BRICK_SIZES.contains(&b),
            Brick::Voxels(e) => e.iter().all(|&v| (1..=MAX_BRICK_EDGE).contains(&v)),
        }
    }
}

/// Per brick, the [min, max] of the stored values over every voxel a
/// trilinear footprint inside the brick can touch.
///
/// Bricks sit on the grid of voxel *centres*: brick b spans voxel
/// coordinates [b·E + ½, (b + 1)·E + ½) along each axis (centre i at i + ½),
/// so a sample inside interpolates voxels b·E … (b + 1)·E only — E + 1 per
/// axis, the one-voxel apron on the far side alone. Bricks aligned to voxel
/// faces would need an apron on both sides (E + 2): on a 5 mm CT with
/// one-slice bricks that is three slices against two.
pub struct BrickMap {
    /// The whole volume's voxels.
    pub dims: [u32; 3],
    pub edges: [u32; 3],
    pub grid: [u32; 3],
    pub ranges: Buffer,
    pub build_ms: f64,
    /// The ranges as the host read them back once, for occupancy (of a
    /// piece: the whole volume's once known, see [`PieceMap`]).
    host_ranges: Vec<[f32; 2]>,
    /// The piece of a volume rendered in pieces whose bricks alone the
    /// march samples (see [`PieceMap`]); None: every brick.
    piece: Option<Piece>,
    /// The last scene's occupancy: the key it was built for, the buffer,
    /// and which bricks are useful.
    occupancy: Option<(u64, Buffer, Vec<bool>)>,
}

/// A brick map of one piece of a volume rendered in pieces
/// (render::bricked). The march reads the ranges of the piece's own bricks
/// alone (the others: [+big, −big], below any MIP's and above any MinIP's
/// running value); the occupancy, which widens a brick by its neighbours'
/// ranges for pre-integration, reads the whole volume's (`whole`, gathered
/// from every piece's own first; None: while they are gathered).
#[derive(Debug, Clone, Copy)]
pub struct PieceMap<'a> {
    pub piece: Piece,
    pub whole: Option<&'a [[f32; 2]]>,
}

/// The brick pass (`bricks.comp`) and the map it made last.
#[derive(Default)]
pub struct BrickPass {
    pipeline: Option<ComputePipeline<Bricks>>,
    map: Option<BrickMap>,
}

impl BrickPass {
    /// The map, when one was built.
    pub fn map(&self) -> Option<&BrickMap> {
        self.map.as_ref()
    }

    /// Builds the map for `edges` unless the last one has them; returns
    /// whether it ran now. `piece`: the part of a volume rendered in pieces
    /// that `value` holds (see [`PieceMap`]).
    pub fn ensure(
        &mut self,
        device: &Arc<Device>,
        value: (&Image, &Sampler),
        edges: [u32; 3],
        piece: Option<PieceMap>,
    ) -> Result<bool> {
        if self.map.as_ref().is_some_and(|m| m.edges == edges) {
            return Ok(false);
        }
        let pipeline = super::built(&mut self.pipeline, || ComputePipeline::new(device, &()))?;
        self.map = None;
        self.map = Some(BrickMap::build(device, pipeline, value, edges, piece)?);
        Ok(true)
    }

    /// Drops the map (another volume's piece comes); the pipeline stays.
    pub fn forget_map(&mut self) {
        self.map = None;
    }

    /// Drops the map, handing back its host ranges (none if there was none).
    pub fn forget_ranges(&mut self) -> Result<Vec<[f32; 2]>> {
        self.map
            .take()
            .map(|m| m.host_ranges)
            .ok_or_else(|| crate::Error::Internal("brick ranges asked before a map".into()))
    }

    /// This scene's occupancy on the map (see [`BrickMap::prepare_occupancy`]).
    pub fn prepare_occupancy(
        &mut self,
        device: &Arc<Device>,
        scene: &Scene,
        params: &MarchParams,
        tables: &super::Tables,
    ) -> Result<()> {
        match &mut self.map {
            Some(map) => {
                map.prepare_occupancy(device, scene, params, &tables.table, tables.tf2d.as_ref())
            }
            None => Ok(()),
        }
    }
}

/// Bricks per axis for `edges` over `dims` voxels: brick b holds the samples
/// between centres b·E and (b + 1)·E, and the last one reaches the last centre.
pub fn brick_grid(dims: [u32; 3], edges: [u32; 3]) -> [u32; 3] {
    [0, 1, 2].map(|a| (dims[a].saturating_sub(1) / edges[a] + 1).max(1))
}

/// One dispatch of `bricks.comp`: the bricks `first` … `last` (one past)
/// of a grid over `dims`, whose voxel `origin` is the texture's texel 0.
struct Pass {
    dims: [u32; 3],
    edges: [u32; 3],
    grid: [u32; 3],
    first: [u32; 3],
    last: [u32; 3],
    origin: [u32; 3],
}

impl Pass {
    /// Writes the bricks' ranges into `ranges`; the GPU milliseconds.
    fn run(
        &self,
        device: &Arc<Device>,
        pipeline: &ComputePipeline<Bricks>,
        (value, sampler): (&Image, &Sampler),
        ranges: &Buffer,
    ) -> Result<f64> {
        let one = OneOff::new(device)?;
        let mut rec = one.begin()?;
        let set = rec.bind(
            &one.pool,
            pipeline,
            bricks::Bindings {
                value: Sampled::read_only(value, sampler),
                ranges: ranges.into(),
            },
        )?;
        let push = bricks::Push {
            dims: super::ivec4(self.dims, 0),
            edges: super::ivec4(self.edges, 0),
            grid: super::ivec4(self.grid, 0),
            first: super::ivec4(self.first, 0),
            last: super::ivec4(self.last, 0),
            origin: super::ivec4(self.origin, 0),
        };
        let owned = [0, 1, 2].map(|a| self.last[a] - self.first[a]);
        one.dispatch(&mut rec, (pipeline, set), &push, owned)?;
        super::after_compute_writes(&mut rec, true);
        one.finish(rec)
    }
}

impl BrickMap {
    pub fn count(&self) -> usize {
        self.grid.iter().map(|&g| g as usize).product()
    }

    /// Runs the brick pass over `value`: the whole volume, or a piece of it
    /// (none when the whole volume's ranges are known).
    fn build(
        device: &Arc<Device>,
        pipeline: &ComputePipeline<Bricks>,
        (value, sampler): (&Image, &Sampler),
        edges: [u32; 3],
        piece_map: Option<PieceMap>,
    ) -> Result<BrickMap> {
        let piece = piece_map.map(|m| m.piece);
        let dims = piece.map_or(value.desc.extent, |p| p.whole);
        let grid = brick_grid(dims, edges);
        let count: u64 = grid.iter().map(|&g| g as u64).product();
        let mut ranges = Buffer::host(
            device,
            count * 8,
            BufferUsageFlags::STORAGE_BUFFER,
            "brick map",
        )?;
        let (first, last, origin) = match piece {
            Some(p) => (p.bricks.map(|b| b[0]), p.bricks.map(|b| b[1]), p.origin),
            None => ([0; 3], grid, [0; 3]),
        };
        if let Some(p) = piece {
            let whole = piece_map.and_then(|m| m.whole);
            let others = [f32::MAX, -f32::MAX];
            let own: Vec<[f32; 2]> = (0..count as usize)
                .map(|i| match whole {
                    Some(w) if p.owns(super::super::bricked::brick_at(i, grid)) => w[i],
                    _ => others,
                })
                .collect();
            ranges.write(bytemuck::cast_slice(&own));
            if let Some(w) = whole {
                return Ok(BrickMap {
                    dims,
                    edges,
                    grid,
                    ranges,
                    build_ms: 0.0,
                    host_ranges: w.to_vec(),
                    piece,
                    occupancy: None,
                });
            }
        }
        let on_host = match piece {
            None if device.is_cpu() => {
                let started = std::time::Instant::now();
                host::ranges(value, edges, grid).map(|r| (r, started.elapsed()))
            }
            _ => None,
        };
        let (host_ranges, build_ms) = match on_host {
            Some((r, took)) => {
                ranges.write(bytemuck::cast_slice(&r));
                (r, took.as_secs_f64() * 1e3)
            }
            None => {
                let pass = Pass {
                    dims,
                    edges,
                    grid,
                    first,
                    last,
                    origin,
                };
                let ms = pass.run(device, pipeline, (value, sampler), &ranges)?;
                (bytemuck::pod_collect_to_vec(ranges.read()), ms)
            }
        };
        Ok(BrickMap {
            dims,
            edges,
            grid,
            ranges,
            build_ms,
            host_ranges,
            piece,
            occupancy: None,
        })
    }

    /// The piece of a bricked volume this map ranges, if any.
    pub fn piece(&self) -> Option<Piece> {
        self.piece
    }

    /// The brick ranges, as the host reads them back.
    pub fn ranges(&self) -> &[[f32; 2]] {
        &self.host_ranges
    }

    /// The occupancy buffer `prepare_occupancy` made last.
    pub fn occupancy_buffer(&self) -> Option<&Buffer> {
        self.occupancy.as_ref().map(|(_, b, _)| b)
    }

    /// Which bricks the last scene's occupancy found useful.
    pub fn useful(&self) -> Option<&[bool]> {
        self.occupancy.as_ref().map(|(_, _, u)| u.as_slice())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_bricks_follow_the_spacing() {
        assert_eq!(Brick::Cubic(8).edges([1.0; 3]), [8, 8, 8]);
        // The chest CT: 0.5703 mm pixels, 5 mm slices → 8 · 0.5703 / 5 = 0.91 → 1.
        assert_eq!(
            Brick::Cubic(8).edges([0.5703125, 0.5703125, 5.0]),
            [8, 8, 1]
        );
        // 16 · 1 / 2.5 = 6.4 → 6; the finest axis need not be x.
        assert_eq!(Brick::Cubic(16).edges([2.5, 1.0, 1.0]), [6, 16, 16]);
        assert_eq!(Brick::Voxels([3, 5, 7]).edges([1.0, 9.0, 1.0]), [3, 5, 7]);
        assert!(!Brick::Cubic(5).is_valid() && !Brick::Voxels([0, 8, 8]).is_valid());
        assert!(Brick::Voxels([1, 64, 2]).is_valid() && !Brick::Voxels([1, 65, 2]).is_valid());
    }

    /// Brick b holds samples between centres b·E and (b + 1)·E (voxel
    /// coordinates b·E + ½ …): the last brick must reach the last centre,
    /// dims − ½, and no brick may start past it.
    #[test]
    fn the_grid_covers_every_centre_and_no_more() {
        for dims in 1..40u32 {
            for edge in 1..12u32 {
                let g = brick_grid([dims, 1, 1], [edge, 1, 1])[0];
                let last_centre = dims as f64 - 0.5;
                assert!(
                    (g * edge) as f64 + 0.5 > last_centre,
                    "{dims} voxels, edge {edge}"
                );
                assert!(
                    ((g - 1) * edge) as f64 + 0.5 <= last_centre.max(0.5),
                    "{dims}, {edge}"
                );
            }
        }
    }
}
