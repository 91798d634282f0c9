//! Sort-last rendering across ranks (`mpirun … voxray render`): the pieces
//! of a [`Cut`](super::Cut) shared out as slabs along one axis, each rank
//! marching its own into a partial image, and the partials composited per
//! pixel in the order that pixel's ray crosses the slabs.
//!
//! A slab of pieces is a box: a ray's samples in it are one run of the
//! whole ray's, and the slabs lie along the ray in the order of its
//! direction along the slab axis. So composite's premultiplied colours
//! meet by "under" (front to back: associative, the same image to float
//! rounding), and a first hit (distance, iso) is the nearest slab's.

use crate::error::{Error, Result};
use crate::render::camera::RayFrame;
use crate::render::scene::{Compositing, Mode, Scene};

use super::Piece;

/// The pieces of each of `ranks` ranks: slabs of whole layers of pieces
/// along the axis holding the most layers, as even as layers allow; the
/// axis too. None when no axis has a layer for every rank.
pub fn shares(pieces: &[Piece], ranks: usize) -> Option<(usize, Vec<Vec<usize>>)> {
    let layers = |a: usize| pieces.iter().map(|p| p.index[a] + 1).max().unwrap_or(0) as usize;
    let axis = (0..3).max_by_key(|&a| (layers(a), std::cmp::Reverse(a)))?;
    let n = layers(axis);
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

/// Whether ranks can share out `scene`'s frames, with the reason when not.
pub fn refusal(scene: &Scene) -> Option<&'static str> {
    match scene.mode {
        Mode::Mip | Mode::Minip | Mode::Average => {
            Some("MIP, MinIP and average (their partial maxima, minima and sums are not yet sent)")
        }
        Mode::Composite if scene.compositing == Compositing::Over => Some("--compositing over"),
        _ => None,
    }
}

/// Rows `rows` of the image composited from `partials` (rank r's rows
/// `rows` of its partial image, slab r along `axis`, `width` pixels a
/// row): per pixel in the order its ray (`frame`, of a `width` × `height`
/// image) crosses the slabs. Composite stops adding where the colour is
/// opaque to `stop` (the scene's early exit), as a single ray would.
pub fn composite(
    mode: Mode,
    partials: &[&[[f32; 4]]],
    (frame, width, height): (&RayFrame, u32, u32),
    (rows, axis, stop): (std::ops::Range<u32>, usize, f32),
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
            let forward = dir[axis] >= 0.0;
            let slab = |k: usize| partials[if forward { k } else { partials.len() - 1 - k }][i];
            let mut acc = [0.0f32; 4];
            for k in 0..partials.len() {
                let c = slab(k);
                match mode {
                    Mode::Composite if acc[3] < stop => {
                        let t = 1.0 - acc[3];
                        acc = [0, 1, 2, 3].map(|j| acc[j] + t * c[j]);
                    }
                    Mode::Distance | Mode::Iso if acc[3] == 0.0 => acc = c,
                    _ => {}
                }
            }
            out.push(acc);
        }
    }
    Ok(out)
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
    /// is the nearer slab's.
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
        let red = [0.5, 0.0, 0.0, 0.5];
        let blue = [0.0, 0.0, 1.0, 1.0];
        let (first, second) = if dir[axis] >= 0.0 {
            (red, blue)
        } else {
            (blue, red)
        };
        let parts: [&[[f32; 4]]; 2] = [&[first], &[second]];
        let geometry = (&frame, 1, 1);
        let out = composite(Mode::Composite, &parts, geometry, (0..1, axis, 1.0)).unwrap();
        assert_eq!(out, vec![[0.5, 0.0, 0.5, 1.0]]);
        let hit = composite(Mode::Iso, &parts, geometry, (0..1, axis, 1.0)).unwrap();
        assert_eq!(hit, vec![red]);
        // Opaque to the early exit after the red slab: nothing more is added.
        let stopped = composite(Mode::Composite, &parts, geometry, (0..1, axis, 0.5)).unwrap();
        assert_eq!(stopped, vec![red]);
    }
}
