//! The CPU reference marcher, in f64: the same rays, sample positions,
//! stored texel values and table as the GPU, so any difference is the GPU's
//! arithmetic (f32, filtering), not the algorithm.

use glam::DVec3;
use half::f16;

use super::cells::{self, VoxelRay};
use crate::render::camera::{jitter_phase, Camera};
use crate::render::march::{sample_lattice, MarchParams};
use crate::render::passes::gradient::{central_difference, relative_spacing};
use crate::render::scene::{Compositing, Gradients, Integration, Mode, Scene};
use crate::render::texels::{Normalization, TexelFormat};
use crate::render::transfer::lookup;
use crate::volume::Volume;

/// The volume as the device stores it: quantised values and, if needed,
/// the RGBA16F (gradient, value) texels.
pub struct ReferenceVolume {
    dims: [usize; 3],
    dims32: [u32; 3],
    spacing: [f64; 3],
    extent: [f64; 3],
    values: Vec<f64>,
    gradient: Option<Vec<[f64; 4]>>,
    pub norm: Normalization,
}

/// f32 → f16 as lavapipe's `imageStore` to RGBA16F does it: toward zero.
/// (Measured: with round-to-nearest the shaded images differ by 1.5e-3, with
/// truncation by < 1e-4.) Sign-magnitude bits: one step down is toward zero.
fn round_f16(v: f64) -> f64 {
    let h = f16::from_f64(v);
    if h.to_f64().abs() > v.abs() {
        f16::from_bits(h.to_bits() - 1).to_f64()
    } else {
        h.to_f64()
    }
}

impl ReferenceVolume {
    /// The values as `format` stores them, without gradients.
    pub fn new(volume: &Volume, format: TexelFormat) -> ReferenceVolume {
        ReferenceVolume::build(volume, format, None)
    }

    /// The values, and the gradient texture `scene` samples (if any) as
    /// its format stores it: RGBA16F rounded toward zero, RGBA32F exact.
    pub fn for_scene(volume: &Volume, format: TexelFormat, scene: &Scene) -> ReferenceVolume {
        let texture = scene.needs_gradient_texture().then_some(scene.gradients);
        ReferenceVolume::build(volume, format, texture)
    }

    fn build(volume: &Volume, format: TexelFormat, texture: Option<Gradients>) -> ReferenceVolume {
        let round = match texture {
            Some(Gradients::Texture) => round_f16,
            _ => |v: f64| v,
        };
        let norm = Normalization::of(volume);
        let values: Vec<f64> = volume
            .data
            .iter()
            .map(|&v| norm.stored(v, format))
            .collect();
        let d = volume.dims.map(|d| d as usize);
        let relative = relative_spacing(volume.spacing);
        let gradient = texture.map(|_| {
            let mut out = Vec::with_capacity(values.len());
            for k in 0..d[2] {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let g = central_difference(&values, volume.dims, relative, [i, j, k]);
                        let s = values[(k * d[1] + j) * d[0] + i];
                        out.push([g[0], g[1], g[2], s].map(round));
                    }
                }
            }
            out
        });
        ReferenceVolume {
            dims: d,
            dims32: volume.dims,
            spacing: volume.spacing,
            extent: volume.extent(),
            values,
            gradient,
            norm,
        }
    }

    /// Trilinear interpolation at normalised texture coordinate `tc`, clamped to the edge.
    fn filter<const C: usize>(&self, tc: DVec3, texel: impl Fn(usize) -> [f64; C]) -> [f64; C] {
        let mut idx = [[0usize; 2]; 3];
        let mut frac = [0.0; 3];
        for a in 0..3 {
            let n = self.dims[a];
            let u = (tc[a] * n as f64 - 0.5).clamp(0.0, (n - 1) as f64);
            let i0 = (u.floor() as usize).min(n - 1);
            idx[a] = [i0, (i0 + 1).min(n - 1)];
            frac[a] = u - i0 as f64;
        }
        let mut out = [0.0; C];
        for (corner, weight) in (0..8).map(|c| {
            let bit = |a: usize| (c >> a) & 1;
            let w: f64 = (0..3)
                .map(|a| if bit(a) == 1 { frac[a] } else { 1.0 - frac[a] })
                .product();
            ((idx[0][bit(0)], idx[1][bit(1)], idx[2][bit(2)]), w)
        }) {
            let (i, j, k) = corner;
            let t = texel((k * self.dims[1] + j) * self.dims[0] + i);
            for c in 0..C {
                out[c] += weight * t[c];
            }
        }
        out
    }

    /// Voxels per axis.
    fn size(&self) -> DVec3 {
        DVec3::from_array(self.dims.map(|d| d as f64))
    }

    pub fn value(&self, tc: DVec3) -> f64 {
        self.filter(tc, |i| [self.values[i]])[0]
    }

    /// The nearest voxel's value at `tc`: the voxel whose box holds it,
    /// clamped to the edge.
    pub fn nearest(&self, tc: DVec3) -> f64 {
        let i = [0, 1, 2].map(|a| {
            let n = self.dims[a];
            ((tc[a] * n as f64).floor().max(0.0) as usize).min(n - 1)
        });
        self.values[(i[2] * self.dims[1] + i[1]) * self.dims[0] + i[0]]
    }

    /// Central differences of the interpolated field one voxel either side
    /// of `tc`, per finest voxel: what march.comp's `gradient_at` computes.
    fn gradient_at(&self, tc: DVec3) -> [f64; 3] {
        let relative = relative_spacing(self.spacing);
        [0, 1, 2].map(|a| {
            let mut step = DVec3::ZERO;
            step[a] = 1.0 / self.dims[a] as f64;
            (self.value(tc + step) - self.value(tc - step)) / (2.0 * relative[a])
        })
    }

    fn gradient_value(&self, tc: DVec3) -> [f64; 4] {
        match &self.gradient {
            Some(g) => self.filter(tc, |i| g[i]),
            None => [0.0, 0.0, 0.0, self.value(tc)],
        }
    }
}

pub(crate) fn shade(
    p: &MarchParams,
    color: [f64; 3],
    gradient: [f64; 3],
    to_eye: DVec3,
) -> [f64; 3] {
    let g = DVec3::from_array(gradient);
    let len = g.length();
    let mut n = if len > 1e-12 { -g / len } else { to_eye };
    if n.dot(to_eye) < 0.0 {
        n = -n;
    }
    let halfway = (p.light + to_eye).normalize();
    let diffuse = n.dot(p.light).max(0.0);
    let specular = n.dot(halfway).max(0.0).powf(p.material[3]);
    color.map(|c| c * (p.material[0] + p.material[1] * diffuse) + p.material[2] * specular)
}

/// Renders `scene` on the CPU. `table` is the scene's baked transfer function
/// (`scene.tf.bake(...)` exactly as the renderer bakes it).
pub fn render(
    rv: &ReferenceVolume,
    scene: &Scene,
    camera: &Camera,
    width: u32,
    height: u32,
) -> Vec<[f64; 4]> {
    let frame = camera.frame(rv.extent, width, height);
    let p = MarchParams::new(
        scene,
        frame,
        (rv.dims32, rv.spacing),
        &rv.norm,
        (width, height),
    );
    let correction = (scene.mode == Mode::Composite).then_some(scene.step);
    let table = scene.tf.bake(correction, scene.tables.tf);
    let tf = |q: f64| lookup(&table, q * p.tf_map[0] + p.tf_map[1]);
    let size = p.extent;
    let shading = scene.shaded();
    let mut out = Vec::with_capacity((width * height) as usize);
    for py in 0..height {
        for px in 0..width {
            let (origin, dir) = frame.ray(px, py, width, height);
            let (o_tc, d_tc) = (origin / size, dir / size);
            let at = |t: f64| o_tc + t * d_tc;
            let Some((t0, t1)) = p.span(origin, dir) else {
                out.push([0.0; 4]);
                continue;
            };
            if scene.integration.closed_form() {
                out.push(exact_ray(rv, scene, &p, &tf, (origin, dir), (t0, t1)));
                continue;
            }
            let phase = scene.jitter.map_or(0.5, |seed| jitter_phase(px, py, seed));
            let (start, dt, phase, n) = sample_lattice(&p, origin, dir, (t0, t1), phase);
            if n == 0 {
                out.push([0.0; 4]);
                continue;
            }
            let t_k = |k: u32| start + (k as f64 + phase) * dt;
            let pixel = match scene.mode {
                Mode::Composite => {
                    let over = scene.compositing == Compositing::Over;
                    let mut acc = [0.0f64; 4];
                    for j in 0..n {
                        let k = if over { n - 1 - j } else { j };
                        let tc = at(t_k(k));
                        let (s, g) = if scene.needs_gradient_texture() {
                            let gv = rv.gradient_value(tc);
                            (gv[3], [gv[0], gv[1], gv[2]])
                        } else if scene.needs_gradients() {
                            (rv.value(tc), rv.gradient_at(tc))
                        } else {
                            (rv.value(tc), [0.0; 3])
                        };
                        let mut c = tf(s);
                        if scene.gradient_opacity.is_some() {
                            let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
                            let [x, y] = p.gradient_opacity;
                            c[3] *= (len * x + y).clamp(0.0, 1.0);
                        }
                        let rgb = if shading {
                            shade(&p, [c[0], c[1], c[2]], g, -dir)
                        } else {
                            [c[0], c[1], c[2]]
                        };
                        if over {
                            for ch in 0..3 {
                                acc[ch] = rgb[ch] * c[3] + (1.0 - c[3]) * acc[ch];
                            }
                            acc[3] = c[3] + (1.0 - c[3]) * acc[3];
                            continue;
                        }
                        let w = (1.0 - acc[3]) * c[3];
                        for ch in 0..3 {
                            acc[ch] += w * rgb[ch];
                        }
                        acc[3] += w;
                        if acc[3] >= p.surface[1] {
                            break;
                        }
                    }
                    acc
                }
                Mode::Mip | Mode::Minip | Mode::Average => {
                    let samples = (0..n).map(|k| rv.value(at(t_k(k))));
                    let r = match scene.mode {
                        Mode::Mip => samples.fold(f64::NEG_INFINITY, f64::max),
                        Mode::Minip => samples.fold(f64::INFINITY, f64::min),
                        _ => samples.sum::<f64>() / n as f64,
                    };
                    let c = tf(r);
                    [c[0], c[1], c[2], 1.0]
                }
                Mode::Distance | Mode::Iso => {
                    let sigma = p.surface[0];
                    match first_hit(
                        |t| rv.value(at(t)),
                        (start, dt, phase),
                        n,
                        sigma,
                        p.refine_iterations,
                    ) {
                        None => [0.0; 4],
                        Some(t) if scene.mode == Mode::Distance => {
                            let c = tf(t - t0);
                            [c[0], c[1], c[2], 1.0]
                        }
                        Some(t) => {
                            let c = tf(sigma);
                            let mut rgb = [c[0], c[1], c[2]];
                            if shading {
                                rgb = shade(&p, rgb, rv.gradient_at(at(t)), -dir);
                            }
                            [rgb[0], rgb[1], rgb[2], 1.0]
                        }
                    }
                }
            };
            out.push(pixel);
        }
    }
    out
}

/// An exactly integrated ray (`--integration exact`) over its span: the
/// closed forms of `oracles::cells`, the hit shaded as a sampled one is.
fn exact_ray(
    rv: &ReferenceVolume,
    scene: &Scene,
    p: &MarchParams,
    tf: &impl Fn(f64) -> [f64; 4],
    (origin, dir): (DVec3, DVec3),
    (t0, t1): (f64, f64),
) -> [f64; 4] {
    let (o_tc, d_tc) = (origin / p.extent, dir / p.extent);
    let at = |t: f64| o_tc + t * d_tc;
    let boxes = scene.integration == Integration::Voxels;
    // Trilinear cells lie between voxel centres, voxel boxes around them.
    let ray = VoxelRay {
        entry: at(t0) * rv.size() - DVec3::splat(if boxes { 0.0 } else { 0.5 }),
        dir: d_tc * rv.size(),
        len: t1 - t0,
    };
    let f = |s: f64| rv.value(at(t0 + s));
    let pieces = || cells::boxes(|s| rv.nearest(at(t0 + s)), &ray);
    let r = match (scene.mode, boxes) {
        (Mode::Mip, false) => cells::extreme(f, &ray, true),
        (Mode::Minip, false) => cells::extreme(f, &ray, false),
        (Mode::Average, false) => cells::mean(f, &ray),
        (Mode::Mip, true) => pieces().iter().map(|b| b.value).fold(f64::MIN, f64::max),
        (Mode::Minip, true) => pieces().iter().map(|b| b.value).fold(f64::MAX, f64::min),
        (Mode::Average, true) => pieces().iter().map(|b| b.value * b.len).sum::<f64>() / ray.len,
        _ => {
            let hit = if boxes {
                pieces()
                    .iter()
                    .find(|b| b.value >= p.surface[0])
                    .map(|b| b.start)
            } else {
                cells::first_hit(f, &ray, p.surface[0])
            };
            let Some(s) = hit else {
                return [0.0; 4];
            };
            let distance = scene.mode == Mode::Distance;
            let c = tf(if distance { s } else { p.surface[0] });
            let mut rgb = [c[0], c[1], c[2]];
            if scene.shaded() {
                rgb = shade(p, rgb, rv.gradient_at(at(t0 + s)), -dir);
            }
            return [rgb[0], rgb[1], rgb[2], 1.0];
        }
    };
    let c = tf(r);
    [c[0], c[1], c[2], 1.0]
}

/// The first t with value ≥ σ on the sample lattice, refined by bisection
/// inside the bracketing step, as march.comp does it.
pub fn first_hit(
    value: impl Fn(f64) -> f64,
    (t0, dt, phase): (f64, f64, f64),
    n: u32,
    sigma: f64,
    iterations: u32,
) -> Option<f64> {
    let mut below = t0;
    for k in 0..n {
        let t = t0 + (k as f64 + phase) * dt;
        if value(t) >= sigma {
            if value(below) >= sigma {
                return Some(below);
            }
            let (mut lo, mut hi) = (below, t);
            for _ in 0..iterations {
                let mid = 0.5 * (lo + hi);
                if value(mid) >= sigma {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(0.5 * (lo + hi));
        }
        below = t;
    }
    None
}
