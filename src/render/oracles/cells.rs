//! Exact integration in f64, the oracle of `--integration exact`: a ray's
//! span is cut at every voxel-centre plane it crosses, so each piece lies in
//! one trilinear cell, where the field along the ray is a cubic in t. The
//! pieces come from the planes themselves (not a DDA), the values from the
//! reference's own trilinear filter, the integral from two-point
//! Gauss–Legendre (exact for a cubic), the extremes from the ends and the
//! roots of the derivative of the cubic through four values, and the first
//! hit from bisection in f64 on the first monotone stretch reaching σ — none
//! of it the shader's arithmetic. `--integration voxels` cuts the same
//! way at the voxel boxes' faces (the planes between centres) and values
//! each piece by its nearest voxel (`boxes`).

use glam::DVec3;

/// The ray in voxel coordinates (voxel centres on integers) from its span's
/// entry: v(s) = `entry` + s·`dir` for s in [0, `len`].
#[derive(Debug, Clone, Copy)]
pub struct VoxelRay {
    pub entry: DVec3,
    pub dir: DVec3,
    pub len: f64,
}

impl VoxelRay {
    /// The breaks 0 = s₀ < s₁ < … < s_m = len between which the ray stays
    /// inside one cell: every s where a coordinate crosses an integer.
    pub fn breaks(&self) -> Vec<f64> {
        let mut s = vec![0.0, self.len];
        for a in 0..3 {
            let (v0, d) = (self.entry[a], self.dir[a]);
            if d == 0.0 {
                continue;
            }
            let v1 = v0 + d * self.len;
            let (lo, hi) = (v0.min(v1), v0.max(v1));
            let mut plane = lo.ceil();
            while plane <= hi {
                let t = (plane - v0) / d;
                if t > 0.0 && t < self.len {
                    s.push(t);
                }
                plane += 1.0;
            }
        }
        s.sort_by(f64::total_cmp);
        s.dedup();
        s
    }
}

/// One voxel box a ray crosses (`--integration voxels`): where it enters
/// (s), how long it stays, and the value there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxPiece {
    pub start: f64,
    pub len: f64,
    pub value: f64,
}

/// The pieces of a ray whose entry is in box coordinates (box i on
/// [i, i + 1] per axis) between its breaks, each valued by `f` (the nearest
/// voxel) at its middle: a piece lies inside one box, and touching a box
/// at an edge or corner makes no piece.
pub fn boxes(f: impl Fn(f64) -> f64, ray: &VoxelRay) -> Vec<BoxPiece> {
    ray.breaks()
        .windows(2)
        .map(|w| BoxPiece {
            start: w[0],
            len: w[1] - w[0],
            value: f(0.5 * (w[0] + w[1])),
        })
        .collect()
}

/// ∫ f over [0, len] / len: two Gauss points per piece.
pub fn mean(f: impl Fn(f64) -> f64, ray: &VoxelRay) -> f64 {
    let g = 0.5 / 3f64.sqrt();
    let sum: f64 = ray
        .breaks()
        .windows(2)
        .map(|w| {
            let (m, h) = (0.5 * (w[0] + w[1]), w[1] - w[0]);
            0.5 * h * (f(m - g * h) + f(m + g * h))
        })
        .sum();
    sum / ray.len
}

/// Where in [a, b] a cubic through f's values can have its max or min: the
/// ends and the interior roots of its derivative, in order.
fn stationary(f: &impl Fn(f64) -> f64, a: f64, b: f64) -> Vec<f64> {
    let h = b - a;
    let y = [0.0, 1.0, 2.0, 3.0].map(|i| f(a + h * i / 3.0));
    // The cubic in u = (s − a)/h through u = 0, ⅓, ⅔, 1: monomial coefficients.
    let c1 = (-11.0 * y[0] + 18.0 * y[1] - 9.0 * y[2] + 2.0 * y[3]) / 2.0;
    let c2 = (18.0 * y[0] - 45.0 * y[1] + 36.0 * y[2] - 9.0 * y[3]) / 2.0;
    let c3 = (-9.0 * y[0] + 27.0 * y[1] - 27.0 * y[2] + 9.0 * y[3]) / 2.0;
    let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, c1);
    let mut roots = Vec::new();
    let scale = qa.abs().max(qb.abs()).max(qc.abs());
    if qa.abs() > 1e-12 * scale {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let r = disc.sqrt();
            roots.extend([(-qb - r) / (2.0 * qa), (-qb + r) / (2.0 * qa)]);
        }
    } else if qb != 0.0 {
        roots.push(-qc / qb);
    }
    let mut out = vec![a];
    roots.sort_by(f64::total_cmp);
    out.extend(
        roots
            .into_iter()
            .filter(|u| *u > 0.0 && *u < 1.0)
            .map(|u| a + h * u),
    );
    out.push(b);
    out
}

/// The max (`max`) or min of f along the ray.
pub fn extreme(f: impl Fn(f64) -> f64, ray: &VoxelRay, max: bool) -> f64 {
    let pick = if max { f64::max } else { f64::min };
    let start = if max {
        f64::NEG_INFINITY
    } else {
        f64::INFINITY
    };
    ray.breaks().windows(2).fold(start, |r, w| {
        stationary(&f, w[0], w[1]).into_iter().map(&f).fold(r, pick)
    })
}

/// The first s with f(s) ≥ σ, if any.
pub fn first_hit(f: impl Fn(f64) -> f64, ray: &VoxelRay, sigma: f64) -> Option<f64> {
    if f(0.0) >= sigma {
        return Some(0.0);
    }
    for w in ray.breaks().windows(2) {
        let points = stationary(&f, w[0], w[1]);
        // f is monotone between consecutive points: the first stretch whose
        // end reaches σ holds the first crossing, f(lo) < σ ≤ f(hi).
        for p in points.windows(2) {
            if f(p[1]) >= sigma {
                let (mut lo, mut hi) = (p[0], p[1]);
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if f(mid) >= sigma {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                return Some(hi);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(entry: [f64; 3], dir: [f64; 3], len: f64) -> VoxelRay {
        VoxelRay {
            entry: DVec3::from_array(entry),
            dir: DVec3::from_array(dir),
            len,
        }
    }

    #[test]
    fn breaks_fall_on_every_integer_plane() {
        // From (0.5, 0.25, 3) along (1, 0.5, 0) for 2: x crosses 1 and 2 at
        // s = 0.5, 1.5; y crosses 1 at s = 1.5 (a corner, one break); z none.
        let b = ray([0.5, 0.25, 3.0], [1.0, 0.5, 0.0], 2.0).breaks();
        assert_eq!(b, vec![0.0, 0.5, 1.5, 2.0]);
    }

    #[test]
    fn a_cubic_is_integrated_and_bounded_exactly() {
        // f(s) = s³ − 1.5 s² on [0, 2] (one piece): mean (4 − 4)/2 = 0,
        // min at s = 1 (−0.5), max at the end (2).
        let f = |s: f64| s * s * s - 1.5 * s * s;
        let r = ray([0.1, 0.1, 0.1], [0.0, 0.0, 0.0], 2.0);
        assert!(mean(f, &r).abs() < 1e-14);
        assert!((extreme(f, &r, false) + 0.5).abs() < 1e-14);
        assert!((extreme(f, &r, true) - 2.0).abs() < 1e-14);
        // −f rises from 0 to 0.5 on [0, 1]: its first s ≥ 0.25 is the root of
        // 1.5 s² − s³ = 0.25 there, 0.5.
        let hit = first_hit(|s| -f(s), &r, 0.25).unwrap();
        assert!((hit - 0.5).abs() < 1e-12, "{hit}");
        assert_eq!(first_hit(f, &r, 3.0), None);
    }
}
