//! The exact reference of `voxray sweep --reference exact`: the phantoms'
//! analytic fields ray cast in f64, with no voxels and no trilinear
//! reconstruction. The continuous emission–absorption model takes the TF's
//! opacity as per unit length of one voxel (σ = −ln(1 − α)), integrated at
//! 1/128 voxel; iso/distance hits are bisected on the analytic field.
//! Reconstruction error is thus part of what the sweep measures against it.

use glam::DVec3;

use crate::error::{Error, Result};
use crate::render::camera::{clip_to_box, Camera};
use crate::render::march::MarchParams;
use crate::render::reference::shade;
use crate::render::scene::{Mode, Scene};
use crate::render::texels::Normalization;
use crate::volume::{Phantom, Volume};

/// Integration step in voxels.
const SUBSTEP: f64 = 1.0 / 128.0;

/// Renders `phantom` (generated at `n`³) as `scene` through `camera`, exactly.
/// The built-in head is refused: its field (eleven blurred ellipsoids) is
/// too costly to ray cast at 1/128 voxel.
pub fn render(
    phantom: Phantom,
    n: u32,
    volume: &Volume,
    scene: &Scene,
    camera: &Camera,
    (width, height): (u32, u32),
) -> Result<Vec<[f64; 4]>> {
    if phantom == Phantom::Head {
        return Err(Error::Scene(
            "the head phantom is too costly to ray cast analytically: use --reference fine".into(),
        ));
    }
    // What it does not model is refused, not ignored: an image of another
    // scene would be measured against (sweep, --tolerance).
    let unmodelled = [
        (scene.crop.is_some(), "--crop"),
        (scene.slab.is_some(), "--slab"),
        (scene.tf2d.is_some(), "--tf2d"),
        (scene.gradient_opacity.is_some(), "--gradient-opacity"),
        (scene.shadows != crate::render::Shadows::Off, "--shadows"),
    ];
    if let Some((_, what)) = unmodelled.iter().find(|(given, _)| *given) {
        return Err(Error::Scene(format!(
            "the analytic reference does not model {what}: use --reference fine"
        )));
    }
    let extent = volume.extent();
    let frame = camera.frame(extent, width, height);
    let p = MarchParams::new(
        scene,
        frame,
        (volume.dims, volume.spacing),
        &Normalization::of(volume),
        (width, height),
    );
    let voxel = volume.min_spacing();
    // Phantoms are generated at unit spacing: world position = voxel coordinate
    // (also after --downsample, which keeps the extent).
    let field = |x: DVec3| phantom.value(n, x.to_array());
    let gradient = |x: DVec3| {
        let h = 1e-4 * voxel;
        [DVec3::X, DVec3::Y, DVec3::Z].map(|e| (field(x + e * h) - field(x - e * h)) / (2.0 * h))
    };
    let size = DVec3::from_array(extent);
    let mut out = Vec::with_capacity((width * height) as usize);
    for py in 0..height {
        for px in 0..width {
            let (origin, dir) = frame.ray(px, py, width, height);
            let Some((t0, t1)) = clip_to_box(origin, dir, size) else {
                out.push([0.0; 4]);
                continue;
            };
            let h = SUBSTEP * voxel;
            let steps = ((t1 - t0) / h).ceil().max(1.0) as usize;
            let h = (t1 - t0) / steps as f64;
            let at = |i: usize| origin + (t0 + (i as f64 + 0.5) * h) * dir;
            let pixel = match scene.mode {
                Mode::Composite => {
                    let mut acc = [0.0; 4];
                    let mut transmit = 1.0;
                    for i in 0..steps {
                        let x = at(i);
                        let c = scene.tf.eval(field(x));
                        let sigma = -(1.0 - c[3].min(1.0 - 1e-12)).ln() * h / voxel;
                        let a = 1.0 - (-sigma).exp();
                        let rgb = if scene.shaded() {
                            shade(&p, [c[0], c[1], c[2]], gradient(x), -dir)
                        } else {
                            [c[0], c[1], c[2]]
                        };
                        for k in 0..3 {
                            acc[k] += transmit * a * rgb[k];
                        }
                        transmit *= 1.0 - a;
                        if transmit < 1e-9 {
                            break;
                        }
                    }
                    acc[3] = 1.0 - transmit;
                    acc
                }
                Mode::Mip | Mode::Minip | Mode::Average => {
                    let values = (0..steps).map(|i| field(at(i)));
                    let r = match scene.mode {
                        Mode::Mip => values.fold(f64::NEG_INFINITY, f64::max),
                        Mode::Minip => values.fold(f64::INFINITY, f64::min),
                        _ => values.sum::<f64>() / steps as f64,
                    };
                    let c = scene.tf.eval(r);
                    [c[0], c[1], c[2], 1.0]
                }
                Mode::Distance | Mode::Iso => {
                    let sigma = scene.iso;
                    match (0..steps).find(|&i| field(at(i)) >= sigma) {
                        None => [0.0; 4],
                        Some(i) => {
                            let (mut lo, mut hi) = (
                                t0 + (i as f64 - 0.5).max(0.0) * h,
                                t0 + (i as f64 + 0.5) * h,
                            );
                            for _ in 0..60 {
                                let mid = 0.5 * (lo + hi);
                                if field(origin + mid * dir) >= sigma {
                                    hi = mid;
                                } else {
                                    lo = mid;
                                }
                            }
                            let t = if i == 0 && field(origin + t0 * dir) >= sigma {
                                t0
                            } else {
                                hi
                            };
                            if scene.mode == Mode::Distance {
                                let c = scene.tf.eval(t - t0);
                                [c[0], c[1], c[2], 1.0]
                            } else {
                                let c = scene.tf.eval(sigma);
                                let mut rgb = [c[0], c[1], c[2]];
                                if scene.shaded() {
                                    rgb = shade(&p, rgb, gradient(origin + t * dir), -dir);
                                }
                                [rgb[0], rgb[1], rgb[2], 1.0]
                            }
                        }
                    }
                }
            };
            out.push(pixel);
        }
    }
    Ok(out)
}
