//! Where methods fail, tested so that they fail the way the docs say:
//! hit refinement against no refinement, a thin shell at a large step
//! (misses refinement cannot recover), rays grazing a face, 8-bit data.

mod common;

use voxray::render::{Mode, TexelFormat, TransferFunction};
use voxray::volume::{DType, Phantom, Volume};

/// Depth error of `distance` mode on the sphere (analytic depth), for rays
/// well inside the silhouette: (largest, mean).
fn sphere_depth_error(step: f64, refine: Option<u32>) -> (f64, f64) {
    let (gpu, log) = common::gpu();
    let n = 48u32;
    let volume = Phantom::Sphere.generate(n).unwrap();
    let (c, r) = (n as f64 / 2.0, 0.375 * n as f64);
    let window = n as f64;
    let mut scene = common::scene(
        Mode::Distance,
        TransferFunction::gray(0.0, window),
        step,
        0.0,
        false,
    );
    scene.refine = refine;
    let frame = common::render(
        &gpu,
        &volume,
        TexelFormat::R32F,
        &scene,
        &common::view_z(),
        (n, n),
    );
    let (mut worst, mut sum, mut count) = (0.0f64, 0.0, 0);
    for py in 0..n {
        for px in 0..n {
            let (x, y) = (px as f64 + 0.5, n as f64 - (py as f64 + 0.5));
            let rxy2 = (x - c).powi(2) + (y - c).powi(2);
            if rxy2 >= 0.75 * r * r {
                continue;
            }
            let exact = n as f64 - c - (r * r - rxy2).sqrt();
            let err = (frame.pixel(px, py)[0] as f64 * window - exact).abs();
            worst = worst.max(err);
            sum += err;
            count += 1;
        }
    }
    drop(frame);
    drop(gpu);
    common::assert_clean(&log);
    (worst, sum / count as f64)
}

/// Without bisection the hit is the first sample inside: the error is up to
/// one step δ (δ/2 on average over phases); bisection brings it under 0.02.
#[test]
fn refinement_turns_step_sized_depth_error_into_hundredths() {
    for step in [0.5, 2.0] {
        let (worst_raw, mean_raw) = sphere_depth_error(step, Some(0));
        let (worst, _) = sphere_depth_error(step, None);
        assert!(
            worst_raw <= step + 1e-3,
            "δ {step}: unrefined error {worst_raw} over a step"
        );
        assert!(
            mean_raw > step / 5.0,
            "δ {step}: unrefined mean error {mean_raw} is suspiciously small"
        );
        // What is left is the trilinear reconstruction of the curved
        // distance field (≈ h²/8R), not the search.
        assert!(worst < 0.02, "δ {step}: refined error {worst}");
        eprintln!("δ {step}: depth error without refinement {worst_raw:.3} max / {mean_raw:.3} mean, refined {worst:.4}");
    }
}

/// A thin spherical shell (a tent 1.5 voxels wide at radius R), its σ = 0.5
/// surface 0.75 voxel thick: at δ = 2 many rays step over it and miss; refinement only refines a hit it
/// was given, so the miss rate is the same with or without it.
#[test]
fn thin_shell_misses_at_large_steps_and_refinement_cannot_help() {
    let (gpu, log) = common::gpu();
    let n = 48u32;
    let (c, radius) = (n as f64 / 2.0, 16.0);
    let mut data = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = [i, j, k].map(|v| v as f64 + 0.5 - c);
                let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                data.push((1.0 - (r - radius).abs() / 0.75).max(0.0) as f32);
            }
        }
    }
    let shell = Volume::new([n; 3], [1.0; 3], DType::F32, data).unwrap();
    let camera = voxray::render::Camera {
        azimuth: 30.0,
        elevation: 20.0,
        zoom: 2.5,
        ..Default::default()
    };
    let hits = |step: f64, refine: Option<u32>| -> Vec<bool> {
        // σ = 0.5: the surface is a band |r − R| < 0.375, 0.75 voxel thick.
        let mut scene = common::scene(
            Mode::Iso,
            TransferFunction::gray(0.0, 1.0),
            step,
            0.5,
            false,
        );
        scene.refine = refine;
        let frame = common::render(&gpu, &shell, TexelFormat::R32F, &scene, &camera, (64, 64));
        frame.pixels.iter().map(|p| p[3] > 0.0).collect()
    };
    // Misses among the rays that a δ = 1/16 march sees hit.
    let truth = hits(1.0 / 16.0, None);
    let seen = truth.iter().filter(|h| **h).count();
    assert!(seen > 1500, "only {seen} rays hit the shell");
    let miss_rate = |step: f64, refine: Option<u32>| {
        let got = hits(step, refine);
        let missed = truth.iter().zip(&got).filter(|(t, g)| **t && !**g).count();
        missed as f64 / seen as f64
    };
    let fine = miss_rate(0.125, None);
    let coarse = miss_rate(2.0, None);
    let coarse_raw = miss_rate(2.0, Some(0));
    eprintln!(
        "thin shell miss rate: δ ⅛ {fine:.3}, δ 2 {coarse:.3} (refined) / {coarse_raw:.3} (not)"
    );
    assert!(fine < 0.01, "δ = ⅛ sees nearly the whole shell: {fine}");
    assert!(
        coarse > 0.1,
        "δ = 2 should step over the shell often: {coarse}"
    );
    assert_eq!(coarse, coarse_raw, "refinement cannot bring back a miss");
    drop(gpu);
    common::assert_clean(&log);
}

/// Rays along a face (the camera's rays lie in the plane x = 0 of the box,
/// and grazing it at one degree): finite output in every mode, no NaN.
#[test]
fn grazing_rays_and_8_bit_banding_stay_finite() {
    let (gpu, log) = common::gpu();
    // 8-bit data: a ramp quantised to 16 levels (banding), as u8.
    let n = 32u32;
    let data: Vec<f32> = (0..n * n * n)
        .map(|i| (((i % n) * 16 / n) * 16) as f32)
        .collect();
    let banded = Volume::new([n; 3], [1.0; 3], DType::U8, data).unwrap();
    for azimuth in [90.0, 89.0, 0.0] {
        let camera = voxray::render::Camera {
            azimuth,
            elevation: 0.0,
            orthographic: true,
            ..Default::default()
        };
        for mode in Mode::ALL {
            let tf = TransferFunction::preset("gray", (0.0, 255.0)).unwrap();
            let scene = common::scene(mode, tf, 0.5, 100.0, true);
            let frame = common::render(&gpu, &banded, TexelFormat::R32F, &scene, &camera, (33, 33));
            for p in &frame.pixels {
                assert!(
                    p.iter().all(|v| v.is_finite() && *v >= 0.0),
                    "{mode:?} θ {azimuth}: {p:?}"
                );
            }
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// The analytic reference (`sweep --reference exact`) and the GPU agree
/// where reconstruction is exact enough: the sphere's shaded iso (a signed
/// distance field, linear along every ray) to 10⁻³ on most pixels, and the
/// blob's composite converges toward it as δ shrinks.
#[test]
fn analytic_reference_agrees_with_the_gpu_on_smooth_phantoms() {
    let (gpu, log) = common::gpu();
    let camera = voxray::render::Camera {
        azimuth: 25.0,
        elevation: 15.0,
        zoom: 1.3,
        ..Default::default()
    };
    let size = (40, 32);
    let sphere = Phantom::Sphere.generate(48).unwrap();
    let white = TransferFunction::preset("white", (0.0, 1.0)).unwrap();
    let scene = common::scene(Mode::Iso, white, 0.5, 0.0, true);
    let gpu_frame = common::render(&gpu, &sphere, TexelFormat::R32F, &scene, &camera, size);
    let exact =
        voxray::render::analytic::render(Phantom::Sphere, 48, &sphere, &scene, &camera, size)
            .unwrap();
    let close = gpu_frame
        .pixels
        .iter()
        .zip(&exact)
        .filter(|(g, e)| (0..4).all(|c| (g[c] as f64 - e[c]).abs() < 1e-3))
        .count();
    assert!(
        close * 100 >= 95 * exact.len(),
        "only {close} of {} pixels within 1e-3",
        exact.len()
    );

    let blob = Phantom::Blob.generate(32).unwrap();
    let tf = TransferFunction::from_json(
        r#"{"points": [{"value": 0, "rgba": [0,0,0,0]}, {"value": 1, "rgba": [1,0.7,0.4,0.4]}]}"#,
    )
    .unwrap();
    let mut errors = Vec::new();
    for step in [2.0, 0.5, 0.125] {
        let mut scene = common::scene(Mode::Composite, tf.clone(), step, 0.0, false);
        scene.early_exit = 1.0;
        let frame = common::render(&gpu, &blob, TexelFormat::R32F, &scene, &camera, size);
        let exact =
            voxray::render::analytic::render(Phantom::Blob, 32, &blob, &scene, &camera, size)
                .unwrap();
        let (err, _) = common::max_abs_diff(&frame, &exact);
        errors.push(err);
    }
    assert!(
        errors[0] > errors[1] && errors[1] > errors[2],
        "not converging: {errors:?}"
    );
    assert!(errors[2] < 5e-3, "δ = ⅛ still {} from exact", errors[2]);
    assert!(
        voxray::render::analytic::render(Phantom::Head, 32, &blob, &scene, &camera, size).is_err()
    );
    drop(gpu);
    common::assert_clean(&log);
}

/// Marschner–Lobb (f_M = 6, α = ¼) sampled at 41³, its 0.5 isosurface
/// against the analytic field ray cast exactly: the standard test of
/// reconstruction. Trilinear reconstruction at 41³ loses the thin ripple
/// crests, so some rays hit where the analytic surface is missed or the
/// reverse; the loss does not shrink with the step, because it is the
/// reconstruction's, not the sampling's.
#[test]
fn marschner_lobb_is_reconstruction_limited() {
    let (gpu, log) = common::gpu();
    let ml = Phantom::MarschnerLobb.generate(41).unwrap();
    let camera = voxray::render::Camera {
        zoom: 1.3,
        ..Default::default()
    };
    let size = (96, 96);
    let white = TransferFunction::preset("white", (0.0, 1.0)).unwrap();
    let mismatch = |step: f64| {
        let scene = common::scene(Mode::Iso, white.clone(), step, 0.5, false);
        let frame = common::render(&gpu, &ml, TexelFormat::R32F, &scene, &camera, size);
        let exact = voxray::render::analytic::render(
            Phantom::MarschnerLobb,
            41,
            &ml,
            &scene,
            &camera,
            size,
        )
        .unwrap();
        let differ = frame
            .pixels
            .iter()
            .zip(&exact)
            .filter(|(g, e)| (g[3] > 0.0) != (e[3] > 0.0))
            .count();
        differ as f64 / exact.len() as f64
    };
    let (coarse, fine) = (mismatch(1.0), mismatch(0.125));
    eprintln!("Marschner–Lobb 41³: hit/miss disagrees with the analytic surface on {:.1}% of rays at δ = 1, {:.1}% at δ = ⅛", 100.0 * coarse, 100.0 * fine);
    assert!(
        fine > 0.002,
        "41³ cannot reproduce the ripples exactly: {fine}"
    );
    assert!(fine < 0.05, "but most rays agree: {fine}");
    assert!(
        fine > 0.5 * coarse,
        "a finer step barely helps: {fine} vs {coarse}"
    );
    drop(gpu);
    common::assert_clean(&log);
}
