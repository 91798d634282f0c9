//! A scene's occupancy on the brick map: which bricks can change its image,
//! as each brick's L∞ distance to the nearest one that can.

use std::sync::Arc;

use super::BrickMap;
use crate::error::Result;
use crate::render::passes::brick_distance::empty_distance;
use crate::render::passes::march::MarchParams;
use crate::render::passes::shared::OCCUPANCY_USEFUL;
use crate::render::scene::{Classification, Mode, Scene};
use crate::vk::{Buffer, BufferUsageFlags, Device};

impl BrickMap {
    /// Makes this scene's occupancy buffer, each brick's distance to the
    /// nearest useful one (0: useful; see [`empty_distance`]; a 2D TF counts
    /// each value at its most opaque gradient), unless the last scene's key
    /// (mode, classification, step, tables, their sizes and maps) was the same.
    pub fn prepare_occupancy(
        &mut self,
        device: &Arc<Device>,
        scene: &Scene,
        params: &MarchParams,
        table: &[[f64; 4]],
        tf2d: Option<&(Vec<[f64; 4]>, usize)>,
    ) -> Result<()> {
        let key = occupancy_key(scene, params, table, tf2d);
        if self.occupancy.as_ref().is_some_and(|(k, _, _)| *k == key) {
            return Ok(());
        }
        let useful = match tf2d {
            Some((baked, columns)) => self.occupancy(
                scene,
                params,
                &crate::render::scene::tf2d::TransferFunction2D::alpha_over_gradients(
                    baked, *columns,
                ),
            ),
            None => self.occupancy(scene, params, table),
        };
        let distance = match self.piece {
            None => empty_distance(&useful, self.grid),
            Some(piece) => {
                // The piece walks its own useful bricks; the flag tells it
                // which of the others the whole volume's walk takes.
                let own: Vec<bool> = (0..useful.len())
                    .map(|i| piece.owns(crate::render::bricked::brick_at(i, self.grid)))
                    .zip(&useful)
                    .map(|(o, &u)| o && u)
                    .collect();
                let flag = |u: bool| if u { OCCUPANCY_USEFUL } else { 0 };
                let distance = empty_distance(&own, self.grid);
                distance
                    .iter()
                    .zip(&useful)
                    .map(|(d, &u)| d | flag(u))
                    .collect()
            }
        };
        let bytes: Vec<u8> = distance.iter().flat_map(|d| d.to_le_bytes()).collect();
        let mut buffer = Buffer::host(
            device,
            bytes.len() as u64,
            BufferUsageFlags::STORAGE_BUFFER,
            "brick occupancy",
        )?;
        buffer.write(&bytes);
        self.occupancy = Some((key, buffer, useful));
        Ok(())
    }

    /// Which bricks can change `scene`'s image. MIP and MinIP have no static
    /// emptiness: all useful, the shader skips by comparing each brick's
    /// range with the ray's running result.
    fn occupancy(&self, scene: &Scene, params: &MarchParams, table: &[[f64; 4]]) -> Vec<bool> {
        let ranges = self.ranges();
        match scene.mode {
            Mode::Mip | Mode::Minip => vec![true; ranges.len()],
            Mode::Average => ranges
                .iter()
                .map(|r| !(r[0] == 0.0 && r[1] == 0.0))
                .collect(),
            Mode::Distance | Mode::Iso => {
                let sigma = params.surface[0] as f32;
                ranges.iter().map(|r| r[1] >= sigma).collect()
            }
            Mode::Composite => {
                let alpha = RangeMax::new(table.iter().map(|c| c[3]).collect());
                let last = (table.len() - 1) as f64;
                // Table index of stored value q, as the shader computes it.
                let index = |q: f32| {
                    (q as f64 * params.tf_map[0] + params.tf_map[1]).clamp(0.0, 1.0) * last
                };
                // Three entries of margin each side: f32 rounding, and the
                // RGBA16F value (rounded toward zero) of shaded scenes.
                let mut margin = 3;
                let mut ranges = std::borrow::Cow::Borrowed(ranges);
                if scene.classification == Classification::Preint {
                    // A segment runs from the sample before a brick's, and
                    // its curvature shift reads the one before that: a
                    // brick is empty only if the TF is clear over the range
                    // of its neighbourhood two steps wide (a step is at most
                    // `scene.step` voxels along any axis), widened by the
                    // shift's bound, a sixth of that range (segment.glsl
                    // `shifted_ends`). The table's bilinear filter reaches
                    // one of its entries further.
                    let reach = self
                        .edges
                        .map(|e| (2.0 * scene.step / e as f64).ceil().max(1.0) as usize);
                    ranges = dilate(&ranges, params.grid, reach)
                        .into_iter()
                        .map(|[lo, hi]| [lo - (hi - lo) / 6.0, hi + (hi - lo) / 6.0])
                        .collect::<Vec<_>>()
                        .into();
                    margin += table.len().div_ceil(scene.tables.preint as usize - 1);
                }
                // A brick of stored zeros whose neighbours hold only zeros
                // too, under a table whose first entry is clear, needs no
                // margin: its samples are exactly 0 (rounding at a face may
                // reach a voxel of the next brick, zero as well), their table
                // coordinate at or below entry 0's centre (tf_map.y ≤ 0),
                // their colour exactly that entry's: transparent. (The
                // background of most volumes; post-classified 1D TFs only.)
                let clear_floor = scene.classification == Classification::Post
                    && scene.tf2d.is_none()
                    && params.tf_map[1] <= 0.0
                    && table[0][3] == 0.0;
                let zeros = clear_floor.then(|| dilate(&ranges, params.grid, [1, 1, 1]));
                ranges
                    .iter()
                    .enumerate()
                    .map(|(i, r)| {
                        if zeros.as_ref().is_some_and(|z| z[i] == [0.0, 0.0]) {
                            return false;
                        }
                        let lo = (index(r[0]).floor() as usize).saturating_sub(margin);
                        let hi = ((index(r[1]).ceil() as usize) + margin).min(table.len() - 1);
                        alpha.max(lo, hi) > 0.0
                    })
                    .collect()
            }
        }
    }
}

/// What a scene's occupancy depends on beside the brick map.
fn occupancy_key(
    scene: &Scene,
    params: &MarchParams,
    table: &[[f64; 4]],
    tf2d: Option<&(Vec<[f64; 4]>, usize)>,
) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    // The classification pass' key covers the method and the table with its map.
    let tf_map = [params.tf_map[0], params.tf_map[1]];
    let tables = match tf2d {
        Some((baked, columns)) => (
            crate::render::passes::classify::key(scene.classification, baked, tf_map),
            Some(*columns),
        ),
        None => (
            crate::render::passes::classify::key(scene.classification, table, tf_map),
            None,
        ),
    };
    tables.hash(&mut h);
    // The pre-integration table's size sets preint's margin.
    scene.tables.hash(&mut h);
    scene.mode.hash(&mut h);
    [scene.step, params.surface[0]]
        .map(f64::to_bits)
        .hash(&mut h);
    h.finish()
}

/// Each brick's range widened to the hull of the ranges within `reach`
/// bricks along each axis (a separable min/max filter over the grid).
fn dilate(ranges: &[[f32; 2]], grid: [u32; 3], reach: [usize; 3]) -> Vec<[f32; 2]> {
    let [nx, ny, nz] = grid.map(|g| g as usize);
    let mut out = ranges.to_vec();
    for (axis, stride, len) in [(0, 1, nx), (1, nx, ny), (2, nx * ny, nz)] {
        let src = out.clone();
        for (i, r) in out.iter_mut().enumerate() {
            let at = [i % nx, (i / nx) % ny, i / (nx * ny)][axis];
            let first = at.saturating_sub(reach[axis]);
            let last = (at + reach[axis]).min(len - 1);
            for other in first..=last {
                let o = &src[i - at * stride + other * stride];
                r[0] = r[0].min(o[0]);
                r[1] = r[1].max(o[1]);
            }
        }
    }
    out
}

/// Range-maximum queries over a table in O(1) (a sparse table): the exact
/// largest opacity the TF takes between two table entries.
pub struct RangeMax {
    levels: Vec<Vec<f64>>,
}

impl RangeMax {
    pub fn new(values: Vec<f64>) -> RangeMax {
        let mut levels = vec![values];
        let mut width = 1;
        while width * 2 <= levels[0].len() {
            let prev = &levels[levels.len() - 1];
            let next: Vec<f64> = (0..prev.len() - width)
                .map(|i| prev[i].max(prev[i + width]))
                .collect();
            levels.push(next);
            width *= 2;
        }
        RangeMax { levels }
    }

    /// The maximum over entries lo..=hi.
    pub fn max(&self, lo: usize, hi: usize) -> f64 {
        let (lo, hi) = (lo.min(hi), hi.max(lo));
        let span = hi - lo + 1;
        let level = (usize::BITS - 1 - span.leading_zeros()) as usize;
        let row = &self.levels[level];
        row[lo].max(row[hi + 1 - (1 << level)])
    }
}
