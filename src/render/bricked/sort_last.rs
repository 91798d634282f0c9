//! Sort-last rendering across ranks (`mpirun … voxray render`): the pieces
//! of a [`Cut`](super::Cut) shared out as slabs along one axis, each rank
//! marching its own into a partial image, and the partials composited per
//! pixel in the order that pixel's ray crosses the slabs.
//!
//! A slab of pieces is a box: a ray's samples in it are one run of the
//! whole ray's, and the slabs lie along the ray in the order of its
//! direction along the slab axis. So composite's premultiplied colours
//! meet by "under" (front to back: associative, the same image to float
//! rounding; back-to-front "over" makes the same premultiplied colour of
//! a slab), a first hit (distance, iso) is the nearest slab's, and MIP,
//! MinIP and average meet by their running max, min or sum.

use crate::error::{Error, Result};
use crate::render::camera::RayFrame;
use crate::render::passes::march::tf_map;
use crate::render::passes::Tables;
use crate::render::scene::{Mode, Scene};
use crate::render::texels::Normalization;

use super::Piece;

/// The pieces of each of `ranks` ranks: slabs of whole layers of pieces
/// along the axis holding the most layers, as even as layers allow; the
/// axis too. None when no axis has a layer for every rank.
pub fn shares(pieces: &[Piece], ranks: usize) -> Option<(usize, Vec<Vec<usize>>)> {
    let layers = layers(pieces).map(|n| n as usize);
    let axis = (0..3).max_by_key(|&a| (layers[a], std::cmp::Reverse(a)))?;
    let n = layers[axis];
    if ranks == 0 || n < ranks {
        return None;
    }
    // Layer l goes to rank ⌊l·R/n⌋: contiguous, every rank one at least.
    let slab = |p: &Piece| (p.index[axis] as usize * ranks) / n;
    let mut out = vec![Vec::new(); ranks];
    for (i, p) in pieces.iter().enumerate() {
        out[slab(p)].push(i);
    }
    Some((axis, out))
}

/// The layers of pieces along each axis.
pub fn layers(pieces: &[Piece]) -> [u32; 3] {
    [0, 1, 2].map(|a| pieces.iter().map(|p| p.index[a] + 1).max().unwrap_or(0))
}

/// How partial images meet: the mode, the slab axis, composite's early exit
/// (`stop`), and for MIP, MinIP and average the step from a ray's state to
/// its pixel.
pub struct Meet {
    pub mode: Mode,
    pub axis: usize,
    pub stop: f32,
    pub finish: Finish,
}

/// A reduce mode's pixel from its value q (the max, the min, the mean):
/// march.comp's `tf_exact`, the baked table's colour at q, opaque, in f32
/// as the shader computes it.
pub struct Finish {
    table: Vec<[f32; 4]>,
    map: [f32; 2],
}

impl Finish {
    pub fn of(scene: &Scene, norm: &Normalization) -> Finish {
        let table = Tables::bake(scene).table;
        let map = tf_map(scene, norm);
        Finish {
            table: table.iter().map(|c| c.map(|v| v as f32)).collect(),
            map: [map[0] as f32, map[1] as f32],
        }
    }

    fn colour(&self, q: f32) -> [f32; 4] {
        let last = self.table.len().max(2) - 1;
        let x = (q * self.map[0] + self.map[1]).clamp(0.0, 1.0) * last as f32;
        let i = (x as usize).min(last - 1);
        let (a, b, f) = (self.table[i], self.table[i + 1], x - i as f32);
        let c = |j: usize| a[j] * (1.0 - f) + b[j] * f;
        [c(0), c(1), c(2), 1.0]
    }
}

/// Rows `rows` of the image composited from `partials` (rank r's rows
/// `rows` of its partial image, slab r along the axis, `width` pixels a
/// row): per pixel in the order its ray (`frame`, of a `width` × `height`
/// image) crosses the slabs. Composite stops adding where the colour is
/// opaque to the early exit, as a single ray would; MIP, MinIP and average
/// meet by their states (value, 1, samples: march.comp) and then finish.
pub fn composite(
    meet: &Meet,
    partials: &[&[[f32; 4]]],
    (frame, width, height): (&RayFrame, u32, u32),
    rows: std::ops::Range<u32>,
) -> Result<Vec<[f32; 4]>> {
    let pixels = (rows.end - rows.start) as usize * width as usize;
    if partials.iter().any(|p| p.len() != pixels) {
        return Err(Error::Internal("a partial image of another size".into()));
    }
    let mut out = Vec::with_capacity(pixels);
    for y in rows {
        for x in 0..width {
            let i = out.len();
            let (_, dir) = frame.ray(x, y, width, height);
            let forward = dir[meet.axis] >= 0.0;
            let n = partials.len();
            let slab = |k: usize| partials[if forward { k } else { n - 1 - k }][i];
            out.push(meet.pixel((0..n).map(slab)));
        }
    }
    Ok(out)
}

impl Meet {
    /// One pixel from its partials in ray order.
    fn pixel(&self, slabs: impl Iterator<Item = [f32; 4]>) -> [f32; 4] {
        let mut acc = [0.0f32; 4];
        for c in slabs {
            acc = match self.mode {
                Mode::Composite if acc[3] < self.stop => {
                    let t = 1.0 - acc[3];
                    [0, 1, 2, 3].map(|j| acc[j] + t * c[j])
                }
                Mode::Distance | Mode::Iso if acc[3] == 0.0 => c,
                // A state without a running value (y = 0) took no step.
                Mode::Mip | Mode::Minip | Mode::Average if c[1] != 0.0 && acc[1] == 0.0 => c,
                Mode::Mip if c[1] != 0.0 => [acc[0].max(c[0]), 1.0, c[2], 0.0],
                Mode::Minip if c[1] != 0.0 => [acc[0].min(c[0]), 1.0, c[2], 0.0],
                Mode::Average if c[1] != 0.0 => [acc[0] + c[0], 1.0, c[2], 0.0],
                _ => acc,
            };
        }
        match self.mode {
            Mode::Mip | Mode::Minip | Mode::Average if acc[1] == 0.0 => [0.0; 4],
            Mode::Mip | Mode::Minip => self.finish.colour(acc[0]),
            Mode::Average => self.finish.colour(acc[0] / acc[2]),
            _ => acc,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piece(index: [u32; 3]) -> Piece {
        Piece {
            whole: [64; 3],
            origin: [0; 3],
            texels: [32; 3],
            bricks: [[0, 1]; 3],
            index,
        }
    }

    /// 2 × 4 × 1 pieces: y has the most layers; 3 ranks take 2, 1 and 1
    /// of its 4 layers (layer l to rank ⌊l·3/4⌋: 0, 0, 1, 2), 5 ranks none.
    #[test]
    fn ranks_share_slabs_of_whole_layers() {
        let pieces: Vec<Piece> = (0..4)
            .flat_map(|y| (0..2).map(move |x| piece([x, y, 0])))
            .collect();
        let (axis, shares3) = shares(&pieces, 3).unwrap();
        assert_eq!(axis, 1);
        let layers: Vec<Vec<u32>> = shares3
            .iter()
            .map(|s| s.iter().map(|&i| pieces[i].index[1]).collect())
            .collect();
        assert_eq!(layers, [vec![0, 0, 1, 1], vec![2, 2], vec![3, 3]]);
        assert!(shares(&pieces, 5).is_none());
    }

    /// Front to back by "under", in the order the ray crosses the slabs:
    /// a half-opaque red slab in front of a blue one gives red + ½ blue,
    /// and the other way round for a ray going the other way; a first hit
    /// is the nearer slab's; MIP the larger running value, the mean the
    /// sum over the ray's samples, a slab that took no step (y = 0) nothing.
    #[test]
    fn partials_meet_in_each_rays_order() {
        let frame = crate::render::Camera {
            orthographic: true,
            ..crate::render::Camera::default()
        }
        .frame([1.0; 3], 1, 1);
        let (_, dir) = frame.ray(0, 0, 1, 1);
        let axis = (0..3)
            .max_by(|&a, &b| dir[a].abs().total_cmp(&dir[b].abs()))
            .unwrap();
        let in_order = |a: [f32; 4], b: [f32; 4]| if dir[axis] >= 0.0 { [a, b] } else { [b, a] };
        // A grey ramp: the colour is the value.
        let finish = Finish {
            table: vec![[0.0, 0.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0]],
            map: [1.0, 0.0],
        };
        let meet = |mode: Mode, stop: f32, [a, b]: [[f32; 4]; 2]| {
            let (table, map) = (finish.table.clone(), finish.map);
            let finish = Finish { table, map };
            let how = Meet {
                mode,
                axis,
                stop,
                finish,
            };
            let parts: [&[[f32; 4]]; 2] = [&[a], &[b]];
            composite(&how, &parts, (&frame, 1, 1), 0..1).unwrap()[0]
        };
        let red = [0.5, 0.0, 0.0, 0.5];
        let blue = [0.0, 0.0, 1.0, 1.0];
        let both = in_order(red, blue);
        assert_eq!(meet(Mode::Composite, 1.0, both), [0.5, 0.0, 0.5, 1.0]);
        assert_eq!(meet(Mode::Iso, 1.0, both), red);
        // Opaque to the early exit after the red slab: nothing more is added.
        assert_eq!(meet(Mode::Composite, 0.5, both), red);
        // States (value, 1, samples): 0.25 and 0.5 over 4 samples.
        let states = in_order([0.25, 1.0, 4.0, 0.0], [0.5, 1.0, 4.0, 0.0]);
        assert_eq!(meet(Mode::Mip, 1.0, states), [0.5, 0.5, 0.5, 1.0]);
        assert_eq!(meet(Mode::Minip, 1.0, states), [0.25, 0.25, 0.25, 1.0]);
        assert_eq!(
            meet(Mode::Average, 1.0, states),
            [0.1875, 0.1875, 0.1875, 1.0]
        );
        let none = in_order([0.0; 4], [0.0; 4]);
        assert_eq!(meet(Mode::Mip, 1.0, none), [0.0; 4]);
    }
}
