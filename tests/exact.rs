//! Exact truths that need no reference renderer: column maxima and means on
//! an axis view, the transmittance of a homogeneous slab, the depth of a sphere.

mod common;

use voxray::render::{Mode, Renderer, TexelFormat, TransferFunction};
use voxray::volume::{Phantom, Volume};

/// Per-column (x, y) reduction of the voxels along z.
fn columns(volume: &Volume, f: impl Fn(&mut dyn Iterator<Item = f64>) -> f64) -> Vec<f64> {
    let [nx, ny, nz] = volume.dims.map(|d| d as usize);
    let mut out = Vec::with_capacity(nx * ny);
    // Image row 0 is the top: +y.
    for y in (0..ny).rev() {
        for x in 0..nx {
            out.push(f(&mut (0..nz).map(|z| volume.at(x, y, z) as f64)));
        }
    }
    out
}

/// `--view z` MIP of the blob equals the column maximum of the voxels. At
/// δ = 1 and δ = 0.5 every voxel centre is a sample and midpoints never
/// exceed their neighbours, so the bound is float rounding (1e-5). At
/// δ = 0.3 a centre is at most 0.15 voxel from a sample, so the MIP may fall
/// short of the maximum by 0.15 × the largest step between z-neighbours.
#[test]
fn mip_on_axis_view_is_column_maximum() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::Blob.generate(24).unwrap();
    let (lo, hi) = volume.value_range();
    let max = columns(&volume, |it: &mut dyn Iterator<Item = f64>| {
        it.fold(f64::MIN, f64::max)
    });
    let [nx, ny, nz] = volume.dims;
    let mut steepest = 0.0f64;
    for z in 1..nz as usize {
        for y in 0..ny as usize {
            for x in 0..nx as usize {
                steepest = steepest.max((volume.at(x, y, z) - volume.at(x, y, z - 1)).abs() as f64);
            }
        }
    }
    for (step, slack) in [(1.0, 0.0), (0.5, 0.0), (0.3, 0.15 * steepest)] {
        let scene = common::scene(Mode::Mip, TransferFunction::gray(lo, hi), step, 0.0, false);
        let frame = common::render(
            &gpu,
            &volume,
            TexelFormat::R32F,
            &scene,
            &common::view_z(),
            (nx, ny),
        );
        for (i, p) in frame.pixels.iter().enumerate() {
            let expected = (max[i] - lo) / (hi - lo);
            let got = p[0] as f64;
            assert!(
                got <= expected + 1e-5 && got >= expected - slack / (hi - lo) - 1e-5,
                "step {step} pixel {i}: {got} vs column max {expected}"
            );
            assert_eq!(p[3], 1.0, "every ray of an axis view hits");
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// At δ = 1 the samples of a `--view z` ray sit on the voxel centres of its
/// column, so the average is the column mean (float rounding only).
#[test]
fn average_on_axis_view_is_column_mean() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::MarschnerLobb.generate(41).unwrap();
    let (lo, hi) = volume.value_range();
    let nz = volume.dims[2] as f64;
    let mean = columns(&volume, |it: &mut dyn Iterator<Item = f64>| {
        it.sum::<f64>() / nz
    });
    let scene = common::scene(
        Mode::Average,
        TransferFunction::gray(lo, hi),
        1.0,
        0.0,
        false,
    );
    let frame = common::render(
        &gpu,
        &volume,
        TexelFormat::R32F,
        &scene,
        &common::view_z(),
        (41, 41),
    );
    let worst = frame
        .pixels
        .iter()
        .zip(&mean)
        .map(|(p, m)| (p[0] as f64 - (m - lo) / (hi - lo)).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-5,
        "average differs from the column mean by {worst}"
    );
    drop(gpu);
    common::assert_clean(&log);
}

/// Through L voxels of constant opacity α per voxel, emission–absorption
/// gives A = 1 − exp(−τ), τ = −L ln(1 − α), for every step: the table's
/// α' = 1 − (1 − α)^δ makes n = L/δ samples compose to the same value.
/// Steps that do not divide L add at most δ/2 of extra path (δ = 0.3, 0.7).
#[test]
fn composite_slab_transmittance_is_independent_of_step() {
    let (gpu, log) = common::gpu();
    let n = 64;
    let volume = Phantom::Slab.generate(n).unwrap();
    let alpha = 0.05;
    let color = [0.8, 0.6, 0.4];
    let tf = TransferFunction::from_json(&format!(
        r#"{{"points": [{{"value": 0, "rgba": [0, 0, 0, 0]}}, {{"value": 1, "rgba": [{}, {}, {}, {alpha}]}}]}}"#,
        color[0], color[1], color[2]
    ))
    .unwrap();
    let tau = -(n as f64) * (1.0f64 - alpha).ln();
    let expected = 1.0 - (-tau).exp();
    for step in [0.125, 0.25, 0.3, 0.5, 0.7, 1.0, 2.0] {
        let mut scene = common::scene(Mode::Composite, tf.clone(), step, 0.0, false);
        scene.early_exit = 1.0;
        let frame = common::render(
            &gpu,
            &volume,
            TexelFormat::R32F,
            &scene,
            &common::view_z(),
            (n, n),
        );
        // Columns inside the slab: x in [N/4, 3N/4).
        for x in (n / 4)..(3 * n / 4) {
            let p = frame.pixel(x, n / 2);
            assert!(
                (p[3] as f64 - expected).abs() < 2e-3,
                "step {step} x {x}: opacity {} vs 1 - exp(-tau) = {expected}",
                p[3]
            );
            for c in 0..3 {
                assert!(
                    (p[c] as f64 - color[c] * p[3] as f64).abs() < 1e-5,
                    "premultiplied colour"
                );
            }
        }
        // Outside the slab the TF is transparent.
        assert_eq!(frame.pixel(2, n / 2)[3], 0.0);
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// Early termination stops once A ≥ 0.99: the image differs from the full
/// march by at most the 1% of opacity left. On the slab with α = 0.5 per
/// voxel at δ = 0.5, α' = 1 − 0.5^0.5 and A_k = 1 − 0.5^(k/2) reaches 0.99 at
/// k = ⌈2 log₂ 100⌉ = 14 samples; rays outside the slab see α = 0 and take all 64.
#[test]
fn early_exit_bounds_the_change_and_saves_samples() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::Slab.generate(32).unwrap();
    let tf = TransferFunction::from_json(
        r#"{"points": [{"value": 0, "rgba": [0, 0, 0, 0]}, {"value": 1, "rgba": [1, 1, 1, 0.5]}]}"#,
    )
    .unwrap();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    let mut scene = common::scene(Mode::Composite, tf, 0.5, 0.0, false);
    // Every sample counted, none skipped: this is early termination alone.
    scene.skip = false;
    scene.early_exit = 1.0;
    let (full, full_stats) = renderer.render(&scene, &common::view_z(), 32, 32).unwrap();
    scene.early_exit = 0.99;
    let (early, early_stats) = renderer.render(&scene, &common::view_z(), 32, 32).unwrap();
    for (a, b) in full.pixels.iter().zip(&early.pixels) {
        for c in 0..4 {
            assert!((a[c] - b[c]).abs() <= 0.01 + 1e-6, "{a:?} vs {b:?}");
        }
    }
    let (rays_in, rays_out) = (32 * 16, 32 * 16);
    assert_eq!(full_stats.samples, (rays_in + rays_out) * 64);
    assert_eq!(early_stats.samples, rays_out * 64 + rays_in * 14);
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// `--view z` distance to the sphere's surface (σ = 0 of its signed distance)
/// against the analytic depth N − c − √(R² − r²). Rays pass through voxel
/// centres, so only interpolation along z errs: at most sin²θ/(8R) in value,
/// divided by cos θ in depth, < 0.008 voxel for the rays with cos θ ≥ 0.5.
#[test]
fn distance_to_sphere_matches_analytic_depth() {
    let (gpu, log) = common::gpu();
    let n = 64u32;
    let volume = Phantom::Sphere.generate(n).unwrap();
    let (c, r) = (n as f64 / 2.0, 0.375 * n as f64);
    let window = n as f64;
    let scene = common::scene(
        Mode::Distance,
        TransferFunction::gray(0.0, window),
        0.5,
        0.0,
        false,
    );
    let frame = common::render(
        &gpu,
        &volume,
        TexelFormat::R32F,
        &scene,
        &common::view_z(),
        (n, n),
    );
    let mut checked = 0;
    for py in 0..n {
        for px in 0..n {
            let (x, y) = (px as f64 + 0.5, n as f64 - (py as f64 + 0.5));
            let rxy2 = (x - c).powi(2) + (y - c).powi(2);
            let p = frame.pixel(px, py);
            if rxy2 >= r * r {
                continue;
            }
            let cos = (1.0 - rxy2 / (r * r)).sqrt();
            assert_eq!(
                p[3], 1.0,
                "ray at ({x}, {y}) inside the silhouette must hit"
            );
            if cos < 0.5 {
                continue;
            }
            let exact = n as f64 - c - (r * r - rxy2).sqrt();
            let got = p[0] as f64 * window;
            assert!(
                (got - exact).abs() < 0.01,
                "({x}, {y}): depth {got} vs {exact}"
            );
            checked += 1;
        }
    }
    assert!(checked > 1000, "only {checked} rays checked");
    drop(gpu);
    common::assert_clean(&log);
}

/// Sub-voxel filtering precision: a linear ramp v_i = i sampled between voxel
/// centres must come back as x − ½ exactly (to f32), not in 1/256 steps as
/// 8-bit filter weights would give. `--view -y` of a 64×1×1 volume at 10
/// pixels per voxel puts samples at every tenth of a voxel: pixels are
/// square, so the 640 × 1 image fits the 64 × 1 face at a pixel of 1 and
/// zoom 10 narrows it to 0.1 (the image then spans the face's width).
#[test]
fn trilinear_weights_are_full_precision() {
    let (gpu, log) = common::gpu();
    let n = 64u32;
    let data: Vec<f32> = (0..n).map(|i| i as f32).collect();
    let volume = Volume::new([n, 1, 1], [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    let camera = voxray::render::Camera {
        view: Some(voxray::render::ViewAxis::NegY),
        zoom: 10.0,
        ..Default::default()
    };
    let scene = common::scene(
        Mode::Mip,
        TransferFunction::gray(0.0, 63.0),
        1.0,
        0.0,
        false,
    );
    let frame = common::render(
        &gpu,
        &volume,
        TexelFormat::R32F,
        &scene,
        &camera,
        (10 * n, 1),
    );
    let mut worst = 0.0f64;
    for px in 0..10 * n {
        let x = (px as f64 + 0.5) / 10.0;
        let expected = (x - 0.5).clamp(0.0, 63.0) / 63.0;
        worst = worst.max((frame.pixel(px, 0)[0] as f64 - expected).abs());
    }
    assert!(
        worst < 1e-5,
        "filtering error {worst} (8-bit weights would give ~2e-3/63)"
    );
    drop(gpu);
    common::assert_clean(&log);
}

/// Gradient opacity on a linear ramp v = x (|∇v| = 1 everywhere, borders
/// included, as one-sided differences of a line are exact): a ramp from 0
/// at LO = 0 to 1 at HI = 2 halves every opacity, so `--view z` through 16
/// samples of α = 0.2 gives 1 − 0.9¹⁶ instead of 1 − 0.8¹⁶.
#[test]
fn gradient_opacity_scales_by_gradient_magnitude() {
    let (gpu, log) = common::gpu();
    let n = 16u32;
    let data: Vec<f32> = (0..n * n * n).map(|i| (i % n) as f32).collect();
    let volume = Volume::new([n; 3], [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    let tf = TransferFunction::from_json(r#"{"points": [{"value": 0, "rgba": [1, 1, 1, 0.2]}]}"#)
        .unwrap();
    let mut scene = common::scene(Mode::Composite, tf, 1.0, 0.0, false);
    scene.early_exit = 1.0;
    for (ramp, alpha) in [(None, 0.8f64), (Some([0.0, 2.0]), 0.9)] {
        scene.gradient_opacity = ramp;
        let frame = common::render(
            &gpu,
            &volume,
            TexelFormat::R32F,
            &scene,
            &common::view_z(),
            (n, n),
        );
        let expected = 1.0 - alpha.powi(n as i32);
        for p in &frame.pixels {
            assert!(
                (p[3] as f64 - expected).abs() < 1e-3,
                "{ramp:?}: {} vs {expected}",
                p[3]
            );
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// erf by Abramowitz & Stegun 7.1.26 (|error| < 1.5·10⁻⁷).
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let poly = t
        * (0.254829592
            + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
    (1.0 - poly * (-x * x).exp()).copysign(x)
}

/// The analytic reference (`sweep --reference exact`) against a closed form:
/// the Gaussian blob v = exp(−r²/2s²) under α(v) = 1 − e^(−k·v), i.e. an
/// extinction σ = k·v linear in the value. Down a z column at distance d
/// from the centre, τ = k·e^(−d²/2s²)·s·√(π/2)·[erf((N − c)/(s√2)) − erf(−c/(s√2))],
/// and the (white) pixel is 1 − e^(−τ).
#[test]
fn analytic_reference_matches_the_erf_closed_form() {
    let n = 32u32;
    let blob = Phantom::Blob.generate(n).unwrap();
    let k: f64 = 0.3;
    // α(v) = 1 − e^(−k v) in 257 linear pieces (error ~ k²h²/8 ≈ 2·10⁻⁷).
    let points: Vec<String> = (0..=256)
        .map(|i| {
            let v = i as f64 / 256.0;
            format!(
                r#"{{"value": {v}, "rgba": [1, 1, 1, {}]}}"#,
                1.0 - (-k * v).exp()
            )
        })
        .collect();
    let tf =
        TransferFunction::from_json(&format!(r#"{{"points": [{}]}}"#, points.join(","))).unwrap();
    let scene = common::scene(Mode::Composite, tf, 0.5, 0.0, false);
    let image = voxray::render::analytic::render(
        Phantom::Blob,
        n,
        &blob,
        &scene,
        &common::view_z(),
        (n, n),
    )
    .unwrap();
    let (c, s) = (n as f64 / 2.0, n as f64 / 6.0);
    let span = s
        * (std::f64::consts::PI / 2.0).sqrt()
        * (erf((n as f64 - c) / (s * 2f64.sqrt())) - erf(-c / (s * 2f64.sqrt())));
    let mut worst: f64 = 0.0;
    for py in 0..n {
        for px in 0..n {
            let (x, y) = (px as f64 + 0.5, n as f64 - (py as f64 + 0.5));
            let d2 = (x - c).powi(2) + (y - c).powi(2);
            let tau = k * (-d2 / (2.0 * s * s)).exp() * span;
            let exact = 1.0 - (-tau).exp();
            let got = image[(py * n + px) as usize];
            worst = worst
                .max((got[3] - exact).abs())
                .max((got[0] - exact).abs());
        }
    }
    assert!(
        worst < 1e-4,
        "analytic reference vs erf closed form: {worst}"
    );
}
