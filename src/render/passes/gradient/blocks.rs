//! Which 4³ blocks of voxels the gradient pass computes: those a scene's
//! samples can read (with skipping, the useful bricks' voxels), on the host.

use crate::render::passes::shared::GRADIENT_BLOCK;

/// The voxels a scene reads gradients at.
#[derive(Clone, Copy)]
pub enum Cover<'a> {
    /// Every voxel (no skipping: every sample may be taken).
    All,
    /// The voxels of the useful bricks: brick b spans voxels b·E … (b + 1)·E
    /// per axis, as the brick map's ranges do. A piece of a bricked volume
    /// (render::bricked) holds voxel v of a `whole`-voxel volume at texel
    /// v − `origin` (the whole volume itself: 0, its own dims), and its
    /// texels past the whole's last voxel repeat it, so a brick at the end
    /// covers them too.
    Bricks {
        useful: &'a [bool],
        grid: [u32; 3],
        edges: [u32; 3],
        origin: [u32; 3],
        whole: [u32; 3],
    },
}

impl<'a> Cover<'a> {
    /// The voxels whose gradients `scene` samples: skipping, only those of
    /// its useful bricks (its samples fall in no others); else every one.
    pub fn of(
        bricks: &'a crate::render::passes::bricks::BrickPass,
        scene: &crate::render::Scene,
    ) -> Cover<'a> {
        match bricks.map().filter(|_| scene.skips()) {
            Some(map) => map.useful().map_or(Cover::All, |useful| Cover::Bricks {
                useful,
                grid: map.grid,
                edges: map.edges,
                origin: map.piece().map_or([0; 3], |p| p.origin),
                whole: map.dims,
            }),
            None => Cover::All,
        }
    }
}

/// Blocks per axis over `dims` voxels.
pub(super) fn block_grid(dims: [u32; 3]) -> [u32; 3] {
    dims.map(|d| d.div_ceil(GRADIENT_BLOCK))
}

/// Cell `i` (x fastest) of a grid of `grid` cells per axis, and back.
pub(super) fn cell(i: usize, grid: [u32; 3]) -> [usize; 3] {
    let [gx, gy, _] = grid.map(|g| g as usize);
    [i % gx, (i / gx) % gy, i / (gx * gy)]
}

fn cell_index(c: [usize; 3], grid: [u32; 3]) -> usize {
    (c[2] * grid[1] as usize + c[1]) * grid[0] as usize + c[0]
}

/// Per block, whether `cover` reads a voxel of it.
pub fn blocks_wanted(cover: Cover, dims: [u32; 3]) -> Vec<bool> {
    let blocks = block_grid(dims);
    let count = blocks.iter().map(|&b| b as usize).product();
    let Cover::Bricks {
        useful,
        grid,
        edges,
        origin,
        whole,
    } = cover
    else {
        return vec![true; count];
    };
    let mut wanted = vec![false; count];
    for (i, _) in useful.iter().enumerate().filter(|(_, &u)| u) {
        let b = cell(i, grid);
        // The brick's voxels in texels, if the texture holds any.
        let texels = |a: usize| {
            let (lo, hi) = (b[a] as u32 * edges[a], (b[a] as u32 + 1) * edges[a]);
            let hi = if hi >= whole[a] - 1 {
                dims[a] - 1
            } else {
                hi.checked_sub(origin[a])?
            };
            let lo = lo.saturating_sub(origin[a]);
            (lo < dims[a]).then(|| lo / GRADIENT_BLOCK..=hi.min(dims[a] - 1) / GRADIENT_BLOCK)
        };
        let (Some(x), Some(y), Some(z)) = (texels(0), texels(1), texels(2)) else {
            continue;
        };
        let span = [x, y, z].map(|r| *r.start() as usize..=*r.end() as usize);
        for z in span[2].clone() {
            for y in span[1].clone() {
                for x in span[0].clone() {
                    wanted[cell_index([x, y, z], blocks)] = true;
                }
            }
        }
    }
    wanted
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::passes::bricks::brick_grid;

    /// Against a voxel-by-voxel oracle: every voxel of every useful brick
    /// (b·E … (b + 1)·E, clamped to the last voxel) marks its block, for
    /// edges of 1, of 4 and uneven ones, on sides that no edge divides.
    #[test]
    fn wanted_blocks_are_those_of_the_useful_bricks_voxels() {
        let dims = [13u32, 9, 6];
        for edges in [[1, 1, 1], [4, 4, 4], [5, 3, 2], [16, 16, 16]] {
            let grid = brick_grid(dims, edges);
            let count = grid.iter().product::<u32>() as usize;
            let useful: Vec<bool> = (0..count).map(|i| (i * 7 + 3) % 5 < 2).collect();
            let blocks = block_grid(dims);
            let mut expected = vec![false; blocks.iter().product::<u32>() as usize];
            for (i, _) in useful.iter().enumerate().filter(|(_, &u)| u) {
                let i = i as u32;
                let b = [
                    i % grid[0],
                    (i / grid[0]) % grid[1],
                    i / (grid[0] * grid[1]),
                ];
                for z in b[2] * edges[2]..=((b[2] + 1) * edges[2]).min(dims[2] - 1) {
                    for y in b[1] * edges[1]..=((b[1] + 1) * edges[1]).min(dims[1] - 1) {
                        for x in b[0] * edges[0]..=((b[0] + 1) * edges[0]).min(dims[0] - 1) {
                            let [bx, by, bz] = [x, y, z].map(|v| v / GRADIENT_BLOCK);
                            expected[((bz * blocks[1] + by) * blocks[0] + bx) as usize] = true;
                        }
                    }
                }
            }
            let cover = Cover::Bricks {
                useful: &useful,
                grid,
                edges,
                origin: [0; 3],
                whole: dims,
            };
            assert_eq!(blocks_wanted(cover, dims), expected, "edges {edges:?}");
        }
        assert!(blocks_wanted(Cover::All, dims).iter().all(|&w| w));
    }
}
