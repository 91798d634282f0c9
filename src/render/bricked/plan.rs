//! How a volume too big for a device budget is cut into pieces: whole
//! brick-map bricks each, with an apron, in textures whose split sides are
//! powers of two (so that march.comp's `in_piece` lands every sample on the
//! same texels with the same weights as the whole volume's texture), and in
//! which order a frame takes them.

use glam::DVec3;

use crate::error::{Error, Result};
use crate::render::camera::RayFrame;

/// One piece of a volume rendered in pieces: where its textures sit in the whole.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Piece {
    /// The whole volume's voxels per axis.
    pub whole: [u32; 3],
    /// The voxel of the whole at the piece's texel 0.
    pub origin: [u32; 3],
    /// The piece's texels per axis: the whole's along an axis it spans,
    /// else a power of two below it.
    pub texels: [u32; 3],
    /// The brick-map bricks it owns per axis, [lo, hi).
    pub bricks: [[u32; 2]; 3],
    /// Its place in the grid of pieces.
    pub index: [u32; 3],
}

impl Piece {
    /// Whether the piece spans axis `a` whole (its coordinates pass through).
    pub fn spans(&self, a: usize) -> bool {
        self.texels[a] == self.whole[a]
    }

    /// Texels holding voxels of the whole; past them a piece repeats the last.
    pub fn data(&self) -> [u32; 3] {
        [0, 1, 2].map(|a| self.texels[a].min(self.whole[a] - self.origin[a]))
    }

    /// Texels in all.
    pub fn voxels(&self) -> u64 {
        self.texels.iter().map(|&t| t as u64).product()
    }

    /// Whether brick `b` (x, y, z on the map's grid) is this piece's.
    pub fn owns(&self, b: [u32; 3]) -> bool {
        (0..3).all(|a| (self.bricks[a][0]..self.bricks[a][1]).contains(&b[a]))
    }
}

/// Brick `i` of a brick map of `grid` bricks per axis (x fastest), as (x, y, z).
pub fn brick_at(i: usize, grid: [u32; 3]) -> [u32; 3] {
    let i = i as u32;
    [i % grid[0], i / grid[0] % grid[1], i / (grid[0] * grid[1])]
}

/// A piece as one frame marches it: whether the pieces before it left
/// each pixel's state in the carry image, the pixels whose rays can meet
/// it (x, y, width, height), and whether the image holds each pixel's
/// state rather than its colour (MIP, MinIP, average: the running value, 1,
/// the ray's sample count; for ranks to meet: sort_last).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PiecePass {
    pub piece: Piece,
    pub carried: bool,
    pub pixels: [u32; 4],
    pub states: bool,
}

/// The pixels of a `width` × `height` image whose rays (`frame`) can meet
/// the world box [lo, hi], as (x, y, width, height) with a pixel to
/// spare: its corners projected (a perspective eye inside it, or behind
/// the image plane of one, sees it everywhere).
pub fn pixels_meeting(
    frame: &RayFrame,
    [lo, hi]: [DVec3; 2],
    (width, height): (u32, u32),
) -> [u32; 4] {
    let all = [0, 0, width, height];
    let perspective = frame.is_perspective();
    // A corner p = eye + a·X + b·Y + s·dir: perspective rays through ndc
    // (a/s, b/s) with X, Y the direction's change per ndc unit; orthographic
    // ones start at (a, b) with X, Y the origin's.
    let (x, y) = match perspective {
        true => (frame.dir_dx, frame.dir_dy),
        false => (frame.origin_dx, frame.origin_dy),
    };
    let to_frame = glam::DMat3::from_cols(x, y, frame.dir);
    if to_frame.determinant().abs() < 1e-300 {
        return all;
    }
    let inverse = to_frame.inverse();
    let (mut min, mut max) = (glam::DVec2::splat(f64::MAX), glam::DVec2::splat(f64::MIN));
    for c in 0..8 {
        let corner = DVec3::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
        );
        let q = inverse * (corner - frame.eye);
        let ndc = match perspective {
            true if q.z <= 1e-9 => return all,
            true => glam::DVec2::new(q.x / q.z, q.y / q.z),
            false => glam::DVec2::new(q.x, q.y),
        };
        // ndc x = 2(px + ½)/W − 1, y = 1 − 2(py + ½)/H.
        let px = glam::DVec2::new(
            (ndc.x + 1.0) * f64::from(width) / 2.0 - 0.5,
            (1.0 - ndc.y) * f64::from(height) / 2.0 - 0.5,
        );
        min = min.min(px);
        max = max.max(px);
    }
    let span = |lo: f64, hi: f64, n: u32| {
        let first = (lo.floor() - 1.0).clamp(0.0, f64::from(n)) as u32;
        let last = (hi.ceil() + 2.0).clamp(0.0, f64::from(n)) as u32;
        (first, last.saturating_sub(first))
    };
    let (x0, w) = span(min.x, max.x, width);
    let (y0, h) = span(min.y, max.y, height);
    [x0, y0, w, h]
}

/// How big a piece may be: `texel_bytes` a texel in at most `bytes`, and
/// no side over `side` (the device's maxImageDimension3D).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fit {
    pub texel_bytes: u64,
    pub bytes: u64,
    pub side: u32,
}

/// The pieces of a `whole`-voxel volume on a brick map of `edges` and
/// `grid` that each `fit`, with `apron` voxels of the whole around each
/// piece's bricks. Axes are split longest texture side first (one past the
/// device's side before any), halving its side.
pub fn pieces(
    whole: [u32; 3],
    (edges, grid): ([u32; 3], [u32; 3]),
    apron: u32,
    fit: Fit,
) -> Result<Vec<Piece>> {
    let mut sides = whole;
    let bytes = |s: &[u32; 3]| s.iter().map(|&v| v as u64).product::<u64>() * fit.texel_bytes;
    let fits = |s: &[u32; 3]| bytes(s) <= fit.bytes && s.iter().all(|&v| v <= fit.side);
    // Bricks a piece of side t owns: its apron both sides and the far centre.
    let owned = |a: usize, t: u32| t.saturating_sub(2 * apron + 1) / edges[a];
    while !fits(&sides) {
        let next = |a: usize| {
            let t = if sides[a] == whole[a] {
                prev_power_of_two(whole[a])
            } else {
                sides[a] / 2
            };
            (owned(a, t) >= 1).then_some(t)
        };
        let axis = (0..3)
            .filter(|&a| next(a).is_some())
            .max_by_key(|&a| (sides[a] > fit.side, sides[a], std::cmp::Reverse(a)));
        let Some(a) = axis else {
            return Err(Error::DeviceLimit {
                what: format!("volume {whole:?} in pieces"),
                detail: format!(
                    "it does not fit {} bytes of device memory even in pieces of one \
                     brick and a {apron}-voxel apron",
                    fit.bytes
                ),
            });
        };
        sides[a] = next(a).unwrap_or(sides[a]);
    }
    let per_axis: [Vec<(u32, [u32; 2])>; 3] = [0, 1, 2].map(|a| {
        if sides[a] == whole[a] {
            return vec![(0, [0, grid[a]])];
        }
        let q = owned(a, sides[a]);
        (0..grid[a].div_ceil(q))
            .map(|j| {
                let lo = j * q;
                (
                    (lo * edges[a]).saturating_sub(apron),
                    [lo, (lo + q).min(grid[a])],
                )
            })
            .collect()
    });
    let mut out = Vec::new();
    for (z, &(oz, bz)) in per_axis[2].iter().enumerate() {
        for (y, &(oy, by)) in per_axis[1].iter().enumerate() {
            for (x, &(ox, bx)) in per_axis[0].iter().enumerate() {
                out.push(Piece {
                    whole,
                    origin: [ox, oy, oz],
                    texels: sides,
                    bricks: [bx, by, bz],
                    index: [x, y, z].map(|i| i as u32),
                });
            }
        }
    }
    Ok(out)
}

/// The largest power of two below `n` (1 for n ≤ 2).
fn prev_power_of_two(n: u32) -> u32 {
    if n <= 2 {
        1
    } else {
        1 << (31 - (n - 1).leading_zeros())
    }
}

/// The order a frame takes `pieces` in, front to back for every ray of
/// `frame`: along any ray, a piece's distance in pieces from where rays
/// start (the eye; orthographic rays, the side they come from) never falls
/// and grows at every crossing, so sorting by it orders every ray at once.
/// `bounds[a]`: the world coordinates where pieces meet along axis a.
pub fn front_to_back(pieces: &[Piece], frame: &RayFrame, bounds: [Vec<f64>; 3]) -> Vec<usize> {
    let perspective = frame.is_perspective();
    let eye = frame.eye.to_array();
    let dir = frame.dir.to_array();
    let count = |a: usize| bounds[a].len() as i64 + 1;
    let key = |p: &Piece| -> i64 {
        (0..3)
            .map(|a| {
                let i = p.index[a] as i64;
                if perspective {
                    let slab = bounds[a].iter().filter(|&&b| b <= eye[a]).count() as i64;
                    (i - slab).abs()
                } else if dir[a] >= 0.0 {
                    i
                } else {
                    count(a) - 1 - i
                }
            })
            .sum()
    };
    let mut order: Vec<usize> = (0..pieces.len()).collect();
    order.sort_by_key(|&i| key(&pieces[i]));
    order
}

#[cfg(test)]
mod tests;
