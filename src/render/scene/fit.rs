//! Framing the content: the world box of the voxels a scene can show, so
//! that the camera looks at the object rather than at the volume's box
//! (a CT's table and air, an MR's empty margins).

use super::{Mode, Scene};
use crate::error::Result;
use crate::volume::{Share, Voxels};

/// Whether `scene` can show a voxel of value `v` at all: composite where
/// the TF (the 1D one; a 2D TF shows the whole box) has any opacity,
/// iso and distance on the inside of the surface (v ≥ iso), MIP above the
/// table's first entry, MinIP below its last, average everywhere.
fn shows(scene: &Scene) -> Box<dyn Fn(f32) -> bool + '_> {
    let (lo, hi) = scene.tf.domain();
    match scene.mode {
        Mode::Composite if scene.tf2d.is_none() => {
            let table = scene.tf.bake(None, scene.tables.tf);
            let last = table.len() - 1;
            let opaque = |i: usize| table[i][3] > 0.0;
            let Some(first) = (0..=last).find(|&i| opaque(i)) else {
                return Box::new(|_| false);
            };
            let end = (0..=last).rfind(|&i| opaque(i)).unwrap_or(first);
            // Between entries the opacity is interpolated: none lies below
            // entry first − 1 or above end + 1. Values two entries beyond
            // are refused without the lookup (a margin for rounding).
            let at = |i: f64| lo + (hi - lo) * i / last as f64;
            let below = if first >= 2 {
                at(first as f64 - 2.0)
            } else {
                f64::NEG_INFINITY
            };
            let above = if end + 2 <= last {
                at(end as f64 + 2.0)
            } else {
                f64::INFINITY
            };
            Box::new(move |v| {
                let v = v as f64;
                if v <= below || v >= above {
                    return false;
                }
                let x = ((v - lo) / (hi - lo)).clamp(0.0, 1.0) * last as f64;
                let i = (x.floor() as usize).min(last);
                let f = x - i as f64;
                table[i][3] * (1.0 - f) + table[(i + 1).min(last)][3] * f > 0.0
            })
        }
        Mode::Iso | Mode::Distance => {
            let iso = scene.iso as f32;
            Box::new(move |v| v >= iso)
        }
        Mode::Mip => Box::new(move |v| v as f64 > lo),
        Mode::Minip => Box::new(move |v| (v as f64) < hi),
        _ => Box::new(|_| true),
    }
}

/// The world box `[lo, hi]` of the voxels `scene` can show, grown by one
/// voxel each way (their trilinear footprint) and kept inside the volume;
/// None when it shows none (the whole box is then framed).
pub fn content_box(
    volume: &dyn Voxels,
    scene: &Scene,
    share: &dyn Share,
) -> Result<Option<[[f64; 3]; 2]>> {
    let shows = shows(scene);
    let [nx, ny, _] = volume.dims().map(|d| d as usize);
    let (mut lo, mut hi) = ([usize::MAX; 3], [0usize; 3]);
    volume.shared_layers(share, &mut |z, values| {
        for (r, row) in values.chunks_exact(nx).enumerate() {
            let (j, k) = (r % ny, z as usize + r / ny);
            let Some(first) = row.iter().position(|&v| shows(v)) else {
                continue;
            };
            let last = row.iter().rposition(|&v| shows(v)).unwrap_or(first);
            for (a, (l, h)) in [(first, last), (j, j), (k, k)].into_iter().enumerate() {
                lo[a] = lo[a].min(l);
                hi[a] = hi[a].max(h);
            }
        }
    })?;
    // Each process' box, then the box of them all.
    let (mut low, mut high) = (lo.map(|l| l as f64), hi.map(|h| h as f64));
    share.min(&mut low);
    share.max(&mut high);
    if low[0] == usize::MAX as f64 {
        return Ok(None);
    }
    let (lo, hi) = (low.map(|l| l as usize), high.map(|h| h as usize));
    let s = volume.spacing();
    let extent = volume.extent();
    let lo = [0, 1, 2].map(|a| (lo[a] as f64 - 1.0).max(0.0) * s[a]);
    let hi = [0, 1, 2].map(|a| ((hi[a] + 2) as f64 * s[a]).min(extent[a]));
    Ok(Some([lo, hi]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::TransferFunction;
    use crate::volume::{Alone, DType, Volume};

    /// A 10³ volume, zero but for a 2×3×4 block of ones at (5..7, 2..5, 1..5):
    /// its box, grown by a voxel, is [4, 8) × [1, 6) × [0, 6) voxels.
    #[test]
    fn the_box_of_what_the_tf_shows() {
        let mut data = vec![0f32; 1000];
        for k in 1..5 {
            for j in 2..5 {
                for i in 5..7 {
                    data[(k * 10 + j) * 10 + i] = 1.0;
                }
            }
        }
        let volume = Volume::new([10; 3], [1.0, 2.0, 0.5], DType::F32, data)
            .unwrap_or_else(|e| panic!("{e}"));
        let ramp = TransferFunction::gray(0.5, 1.0);
        let scene = Scene::new(Mode::Composite, ramp.clone());
        let b = content_box(&volume, &scene, &Alone).ok().flatten();
        assert_eq!(b, Some([[4.0, 2.0, 0.0], [8.0, 12.0, 3.0]]));
        // A TF that shows nothing: no box.
        let none = Scene::new(Mode::Composite, TransferFunction::gray(2.0, 3.0));
        assert_eq!(content_box(&volume, &none, &Alone).ok(), Some(None));
        // Average shows everything.
        let avg = Scene::new(Mode::Average, ramp);
        assert_eq!(
            content_box(&volume, &avg, &Alone).ok().flatten(),
            Some([[0.0; 3], [10.0, 20.0, 5.0]])
        );
    }
}
