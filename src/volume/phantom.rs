//! Procedural volumes: the built-in head and the analytic test fields.

use std::f64::consts::PI;

use super::{DType, Volume};
use crate::error::{Error, Result};

named_enum! {
    /// The procedural volumes `--phantom` names.
    pub enum Phantom {
        /// CT-like head: 3D Shepp–Logan ellipsoids inside a skull shell, in HU.
        Head = 0 => "head": "CT-like head in HU (Shepp-Logan ellipsoids, skull), 256³",
        /// Marschner–Lobb (fM = 6, α = 0.25) on [−1, 1]³; 0.5 is the classic isovalue.
        MarschnerLobb = 1 => "marschner-lobb": "Marschner-Lobb test field, 41³",
        /// Gaussian blob, σ = N/6, peak 1 at the centre.
        Blob = 2 => "blob": "Gaussian blob, peak 1, 64³",
        /// Signed distance to a sphere of radius 0.375·N voxels (positive inside).
        Sphere = 3 => "sphere": "signed distance to a sphere (positive inside), 64³",
        /// Homogeneous slab: 1 for x in [N/4, 3N/4), 0 elsewhere.
        Slab = 4 => "slab": "homogeneous slab of 1 across the middle half of x, 64³",
    }
}

impl Phantom {
    /// The size used when none is given.
    pub fn default_size(self) -> u32 {
        match self {
            Phantom::Head => 256,
            Phantom::MarschnerLobb => 41,
            _ => 64,
        }
    }

    /// The surface value of the field, the default `--iso`.
    pub fn natural_iso(self) -> f64 {
        match self {
            Phantom::Head => 500.0,
            Phantom::MarschnerLobb | Phantom::Blob | Phantom::Slab => 0.5,
            Phantom::Sphere => 0.0,
        }
    }

    /// Generates an n³ volume with unit spacing.
    pub fn generate(self, n: u32) -> Result<Volume> {
        if !(2..=1024).contains(&n) {
            return Err(Error::InvalidVolume(format!(
                "phantom size {n} must be in 2..=1024"
            )));
        }
        let data = match self {
            Phantom::Head => head(n),
            _ => fill(n, |p| self.value(n, p)),
        };
        let mut v = Volume::new([n; 3], [1.0; 3], DType::F32, data)?;
        v.natural_iso = Some(self.natural_iso());
        Ok(v)
    }

    /// The analytic field at voxel coordinates `p` (voxel centres at i + ½).
    pub fn value(self, n: u32, p: [f64; 3]) -> f64 {
        let n = n as f64;
        let c = n / 2.0;
        match self {
            Phantom::MarschnerLobb => {
                // Voxel centres map onto the 41-point lattice −1, …, 1 inclusive.
                let q = p.map(|x| (x - 0.5) * 2.0 / (n - 1.0) - 1.0);
                marschner_lobb(q)
            }
            Phantom::Blob => {
                let s = n / 6.0;
                let r2: f64 = p.iter().map(|x| (x - c) * (x - c)).sum();
                (-r2 / (2.0 * s * s)).exp()
            }
            Phantom::Sphere => {
                let r: f64 = p.iter().map(|x| (x - c) * (x - c)).sum::<f64>().sqrt();
                0.375 * n - r
            }
            Phantom::Slab => {
                if p[0] >= n / 4.0 && p[0] < 3.0 * n / 4.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Phantom::Head => {
                let q = p.map(|x| x / n * 2.0 - 1.0);
                let sigma = head_sigma(n as u32);
                HEAD.iter().fold(-1000.0, |v, el| {
                    v + el.hu * el.coverage(el.phi_deg.to_radians().sin_cos(), q, sigma)
                })
            }
        }
    }
}

/// The Marschner–Lobb test signal (1994), fM = 6, α = 0.25, on [−1, 1]³.
pub fn marschner_lobb(q: [f64; 3]) -> f64 {
    const FM: f64 = 6.0;
    const ALPHA: f64 = 0.25;
    let r = (q[0] * q[0] + q[1] * q[1]).sqrt();
    let rho_r = (2.0 * PI * FM * (PI * r / 2.0).cos()).cos();
    (1.0 - (PI * q[2] / 2.0).sin() + ALPHA * (1.0 + rho_r)) / (2.0 * (1.0 + ALPHA))
}

/// Evaluates `f` at every voxel centre, slices split over the available cores.
fn fill(n: u32, f: impl Fn([f64; 3]) -> f64 + Sync) -> Vec<f32> {
    let n = n as usize;
    let mut data = vec![0f32; n * n * n];
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let slices_per = n.div_ceil(threads);
    std::thread::scope(|s| {
        for (chunk_index, chunk) in data.chunks_mut(slices_per * n * n).enumerate() {
            let f = &f;
            s.spawn(move || {
                for (i, v) in chunk.iter_mut().enumerate() {
                    let x = i % n;
                    let y = (i / n) % n;
                    let z = chunk_index * slices_per + i / (n * n);
                    *v = f([x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5]) as f32;
                }
            });
        }
    });
    data
}

/// One ellipsoid of the head: centre and semi-axes in [−1, 1] units, a
/// rotation about z in degrees, and the HU it adds.
struct Ellipsoid {
    centre: [f64; 3],
    axes: [f64; 3],
    phi_deg: f64,
    hu: f64,
}

const fn e(centre: [f64; 3], axes: [f64; 3], phi_deg: f64, hu: f64) -> Ellipsoid {
    Ellipsoid {
        centre,
        axes,
        phi_deg,
        hu,
    }
}

/// The 3D Shepp–Logan ellipsoids (Kak & Slaney's table, Toft's contrasts)
/// with x = left–right, y = front–back, z = up, turned into HU: air −1000,
/// scalp −80 (fatty soft tissue), skull 1000 (the shell between the first
/// two), brain 30 with ventricles (5) and lesions (50, 90) as offsets.
const HEAD: [Ellipsoid; 11] = [
    e([0.0, 0.0, 0.0], [0.72, 0.95, 0.84], 0.0, 920.0), // scalp: air → soft tissue
    e([0.0, 0.0, 0.0], [0.69, 0.92, 0.81], 0.0, 1080.0), // skull: → bone
    e([0.0, -0.0184, 0.0], [0.6624, 0.874, 0.78], 0.0, -970.0), // brain
    e([0.22, 0.0, 0.0], [0.11, 0.31, 0.22], -18.0, -25.0), // ventricles
    e([-0.22, 0.0, 0.0], [0.16, 0.41, 0.28], 18.0, -25.0),
    e([0.0, 0.35, -0.15], [0.21, 0.25, 0.41], 0.0, 20.0),
    e([0.0, 0.1, 0.25], [0.046, 0.046, 0.05], 0.0, 60.0),
    e([0.0, -0.1, 0.25], [0.046, 0.046, 0.05], 0.0, 60.0),
    e([-0.08, -0.605, 0.0], [0.046, 0.023, 0.05], 0.0, 60.0),
    e([0.0, -0.606, 0.0], [0.023, 0.023, 0.02], 0.0, 60.0),
    e([0.06, -0.605, 0.0], [0.023, 0.046, 0.02], 0.0, 60.0),
];

fn head(n: u32) -> Vec<f32> {
    let to_unit = |i: usize| (i as f64 + 0.5) / n as f64 * 2.0 - 1.0;
    let nn = n as usize;
    let mut data = vec![-1000f32; nn * nn * nn];
    // Every edge is blurred by a Gaussian point-spread function (a
    // scanner's, roughly) of σ = 1.5/256 of the box's width: 1.5 voxels at the
    // default 256³, the same head at every size from 128³ up (0.75 voxel
    // there), never less than 0.75 voxel below. Trilinear interpolation errs
    // by about h²·f''/8 across an edge, f'' ∝ 1/σ² (25 HU through the scalp
    // and skull at 1.5 voxels: the tests below), which the head TF's 50 HU
    // bands turn into voxel terraces, bull's-eyes where a shell faces a
    // lattice axis: visible at σ = 1 voxel even at δ = 1/16, gone at 1.5.
    // Each ellipsoid only visits its bounding box, out to 5σ; z slabs in parallel.
    let sigma = head_sigma(n);
    let reach = 5.0 * sigma;
    let bounds = |c: f64, r: f64| {
        let lo = ((c - r + 1.0) / 2.0 * n as f64).floor().max(0.0) as usize;
        (
            lo,
            (((c + r + 1.0) / 2.0 * n as f64).ceil() as usize).min(nn),
        )
    };
    let slab = nn * nn;
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let per = nn.div_ceil(threads);
    std::thread::scope(|scope| {
        for (chunk, slices) in data.chunks_mut(per * slab).enumerate() {
            scope.spawn(move || {
                let first = chunk * per;
                let last = first + slices.len() / slab;
                for el in &HEAD {
                    let turn = el.phi_deg.to_radians().sin_cos();
                    let xy = el.axes[0].max(el.axes[1]) + reach;
                    let (x0, x1) = bounds(el.centre[0], xy);
                    let (y0, y1) = bounds(el.centre[1], xy);
                    let (z0, z1) = bounds(el.centre[2], el.axes[2] + reach);
                    for k in z0.max(first)..z1.min(last) {
                        for j in y0..y1 {
                            let row = ((k - first) * nn + j) * nn;
                            for i in x0..x1 {
                                let q = [to_unit(i), to_unit(j), to_unit(k)];
                                slices[row + i] += (el.hu * el.coverage(turn, q, sigma)) as f32;
                            }
                        }
                    }
                }
            });
        }
    });
    data
}

/// The head's blur σ in its [−1, 1] units at `n`³ (see [`head`]).
fn head_sigma(n: u32) -> f64 {
    (2.0 * 1.5 / 256.0f64).max(2.0 * 0.75 / n as f64)
}

impl Ellipsoid {
    /// About the fraction of a Gaussian (σ) blur of the solid ellipsoid at
    /// `q`: Φ(d / σ) of the signed distance d to the surface (positive
    /// inside), d to first order, (1 − r) / |∇r| for r the ellipsoid's
    /// radial coordinate (1 on the surface); `turn` is the rotation's (sin,
    /// cos). That is the blur of a plane: close for semi-axes ≳ 3σ; the
    /// smallest lesions (semi-axes ~2σ) keep more contrast than a blur would.
    fn coverage(&self, (s, c): (f64, f64), q: [f64; 3], sigma: f64) -> f64 {
        let (dx, dy) = (q[0] - self.centre[0], q[1] - self.centre[1]);
        let u = [
            (c * dx + s * dy) / self.axes[0],
            (-s * dx + c * dy) / self.axes[1],
            (q[2] - self.centre[2]) / self.axes[2],
        ];
        let r = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        let d = if r > 0.0 {
            // |∂r/∂q|: in the ellipsoid's rotated frame, u_i / (r·a_i).
            let w = [
                u[0] / self.axes[0],
                u[1] / self.axes[1],
                u[2] / self.axes[2],
            ];
            (1.0 - r) * r / (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt()
        } else {
            self.axes.into_iter().fold(f64::INFINITY, f64::min)
        };
        // Beyond 5σ the blur differs from the solid by < 3·10⁻⁷ (0.3 mHU of
        // the largest step): no erfc, which is most of the cost.
        match d / sigma {
            x if x > 5.0 => 1.0,
            x if x < -5.0 => 0.0,
            x => 0.5 * erfc(-x / std::f64::consts::SQRT_2),
        }
    }
}

/// The complementary error function, Abramowitz & Stegun 7.1.26 (absolute
/// error ≤ 1.5e-7: 1.6e-4 HU of the largest step).
fn erfc(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let e = poly * (-x * x).exp();
    if x >= 0.0 {
        e
    } else {
        2.0 - e
    }
}

#[cfg(test)]
mod tests;
