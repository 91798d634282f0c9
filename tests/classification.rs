//! Pre-classification and pre-integration: their exact results on a slab,
//! skipping leaving them unchanged, and pre-integration catching a TF peak
//! narrower than the step, which post-classification misses.

mod common;

use voxray::render::metrics::ImageError;
use voxray::render::{Camera, Classification, Frame, Mode, Renderer, TransferFunction};
use voxray::volume::{Phantom, Volume};

fn tf(json: &str) -> TransferFunction {
    TransferFunction::from_json(json).unwrap()
}

/// RMSE of premultiplied RGB (the sweep's measure).
fn rmse(a: &Frame, b: &Frame) -> f64 {
    ImageError::between(a, b).unwrap().rmse
}

/// On a homogeneous slab, viewed down z through N voxels at step δ (N/δ
/// samples): post and pre composite every sample, 1 − (1 − α)^N; preint
/// composites the N/δ − 1 segments between them and the two half steps
/// from the box's faces to the first and last samples: 1 − (1 − α)^N too
/// (without those pieces it was 1 − (1 − α)^(N − δ)).
#[test]
fn slab_opacity_is_exact_for_each_classification() {
    let (gpu, log) = common::gpu();
    let n = 32;
    let volume = Phantom::Slab.generate(n).unwrap();
    let alpha: f64 = 0.05;
    let tf = tf(&format!(
        r#"{{"points": [{{"value": 0, "rgba": [0, 0, 0, 0]}}, {{"value": 1, "rgba": [0.8, 0.6, 0.4, {alpha}]}}]}}"#
    ));
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    for step in [0.25, 0.5, 1.0, 2.0] {
        for classification in Classification::ALL {
            let mut scene = common::scene(Mode::Composite, tf.clone(), step, 0.0, false);
            scene.early_exit = 1.0;
            scene.classification = classification;
            let (frame, _) = renderer.render(&scene, &common::view_z(), n, n).unwrap();
            let expected = 1.0 - (1.0 - alpha).powf(n as f64);
            for x in (n / 4 + 1)..(3 * n / 4 - 1) {
                let p = frame.pixel(x, n / 2);
                assert!(
                    (p[3] as f64 - expected).abs() < 1e-3,
                    "{classification:?} step {step} x {x}: opacity {} vs {expected}",
                    p[3]
                );
                assert!(
                    (p[0] as f64 - 0.8 * p[3] as f64).abs() < 1e-3,
                    "premultiplied red"
                );
            }
            assert_eq!(
                frame.pixel(1, n / 2)[3],
                0.0,
                "{classification:?}: clear outside"
            );
        }
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// Skipping never moves a sample, whatever the classification: a segment
/// that touches a skipped brick is exactly transparent.
#[test]
fn skipping_leaves_pre_and_preint_unchanged() {
    let (gpu, log) = common::gpu();
    let head = Phantom::Head.generate(64).unwrap();
    let blob = Phantom::Blob.generate(48).unwrap();
    let camera = Camera {
        azimuth: 35.0,
        elevation: 25.0,
        zoom: 1.4,
        ..Camera::default()
    };
    let cases: [(&Volume, TransferFunction); 2] = [
        (
            &head,
            TransferFunction::preset("ct-bone", head.value_range()).unwrap(),
        ),
        (
            &blob,
            tf(
                r#"{"points": [{"value": 0, "rgba": [0,0,0,0]}, {"value": 0.55, "rgba": [0,0,0,0]}, {"value": 0.6, "rgba": [1,0.5,0.2,0.6]}, {"value": 0.65, "rgba": [0,0,0,0]}, {"value": 1, "rgba": [0,0,0,0]}]}"#,
            ),
        ),
    ];
    // Samples skipping saved, per classification: it must save some.
    let mut saved = [0u64; 3];
    for (volume, tf) in cases {
        let mut renderer = Renderer::new(&gpu, volume, None).unwrap();
        for classification in [Classification::Pre, Classification::Preint] {
            for (brick, step, shading) in [(4, 0.5, true), (8, 2.0, false), (16, 1.0, true)] {
                let mut scene = common::scene(Mode::Composite, tf.clone(), step, 0.0, shading);
                scene.classification = classification;
                scene.brick = voxray::render::Brick::Cubic(brick);
                scene.skip = false;
                let (off, off_stats) = renderer.render(&scene, &camera, 48, 48).unwrap();
                scene.skip = true;
                let (on, on_stats) = renderer.render(&scene, &camera, 48, 48).unwrap();
                let worst = common::max_frame_diff(&off, &on);
                let what = format!("{classification:?} brick {brick} step {step}");
                assert!(
                    worst <= 1e-6,
                    "{what}: skipping changes the image by {worst}"
                );
                assert!(
                    on_stats.samples <= off_stats.samples,
                    "{what}: more samples"
                );
                saved[classification as usize] += off_stats.samples - on_stats.samples;
                assert!(on.pixels.iter().any(|p| p[3] > 0.05), "{what}: empty image");
            }
        }
    }
    assert!(
        saved[1] > 0 && saved[2] > 0,
        "skipping saved {saved:?} samples"
    );
    drop(gpu);
    common::assert_clean(&log);
}

/// Pre-integration's curvature shift can take a segment's ends outside
/// its samples' range: a ray crossing a one-voxel plane of 1 at 42° from
/// its normal sees a tent 1.35 steps wide at δ = 1, so a sample near the
/// top (p ≳ 0.9) has neighbours about 0.74 lower and both ends of its
/// segments rise by about 2 · 0.74 / 12 ≈ 0.12, above 1. A TF clear up to
/// 1.01 and opaque above it then shows the plane, which every brick's range
/// (at most 1) calls empty: skipping must keep it (the brick map widens
/// preint's ranges by the shift's bound) and still skip the empty bricks.
#[test]
fn skipping_keeps_what_the_curvature_shift_reveals() {
    let (gpu, log) = common::gpu();
    let n = 24;
    let mut data = vec![0.0f32; n * n * n];
    for i in (0..n * n * n).filter(|i| i % n == n / 2) {
        data[i] = 1.0;
    }
    let dims = [n as u32; 3];
    let volume = Volume::new(dims, [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    let tf = tf(
        r#"{"points": [{"value": 0, "rgba": [0,0,0,0]}, {"value": 1.01, "rgba": [0,0,0,0]}, {"value": 1.03, "rgba": [1,1,1,0.9]}, {"value": 1.1, "rgba": [1,1,1,0.9]}]}"#,
    );
    let camera = Camera {
        azimuth: 35.0,
        elevation: 25.0,
        ..Camera::default()
    };
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    for shading in [false, true] {
        let mut scene = common::scene(Mode::Composite, tf.clone(), 1.0, 0.0, shading);
        scene.classification = Classification::Preint;
        scene.brick = voxray::render::Brick::Cubic(4);
        scene.skip = false;
        let (off, off_stats) = renderer.render(&scene, &camera, 48, 48).unwrap();
        scene.skip = true;
        let (on, on_stats) = renderer.render(&scene, &camera, 48, 48).unwrap();
        let shown = off.pixels.iter().map(|p| p[3]).fold(0.0f32, f32::max);
        assert!(
            shown > 0.05,
            "shading {shading}: the shift shows nothing ({shown})"
        );
        let worst = common::max_frame_diff(&off, &on);
        assert!(
            worst <= 1e-6,
            "shading {shading}: skipping changes the image by {worst}"
        );
        assert!(
            on_stats.samples < off_stats.samples,
            "shading {shading}: nothing skipped"
        );
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// Skipping's occupancy depends on the pre-integration table's size (how
/// far its bilinear filter reaches past a brick's values): a renderer that
/// drew 1024 entries and then 16 matches a fresh one at 16. The field steps
/// from 0.45 to 0.5 across one voxel (0.75 of 16 entries' 1/15 a step: the
/// 2D table), the TF is clear up to 0.52. At 16 entries the table's filter
/// reaches the peak's rise (measured: opacity 4.9e-3); at 1024 its margin,
/// 0.0012, and the curvature shift's sixth of 0.05 stay below 0.52, so
/// every brick is empty. With the size missing from the occupancy's key the
/// reused renderer skipped everything and differed by that 4.9e-3.
#[test]
fn occupancy_follows_the_preint_table_size() {
    let (gpu, log) = common::gpu();
    let n = 24;
    let data: Vec<f32> = (0..n * n * n)
        .map(|i| if i % n < n / 2 { 0.45 } else { 0.5 })
        .collect();
    let edge = Volume::new([n as u32; 3], [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    let tf = tf(
        r#"{"points": [{"value": 0, "rgba": [0,0,0,0]}, {"value": 0.52, "rgba": [0,0,0,0]}, {"value": 0.56, "rgba": [1,0.5,0.2,0.8]}, {"value": 0.6, "rgba": [0,0,0,0]}, {"value": 1, "rgba": [0,0,0,0]}]}"#,
    );
    let camera = Camera {
        azimuth: 60.0,
        elevation: 20.0,
        ..Camera::default()
    };
    let scene = |entries: u32| {
        let mut s = common::scene(Mode::Composite, tf.clone(), 1.0, 0.0, false);
        s.classification = Classification::Preint;
        s.brick = voxray::render::Brick::Cubic(4);
        s.tables.preint = entries;
        s
    };
    let mut reused = Renderer::new(&gpu, &edge, None).unwrap();
    let (fine, _) = reused.render(&scene(1024), &camera, 48, 48).unwrap();
    let (after, _) = reused.render(&scene(16), &camera, 48, 48).unwrap();
    let mut fresh = Renderer::new(&gpu, &edge, None).unwrap();
    let (coarse, _) = fresh.render(&scene(16), &camera, 48, 48).unwrap();
    let moved = common::max_frame_diff(&fine, &coarse);
    assert!(moved > 1e-3, "16 entries change the image by {moved} only");
    let worst = common::max_frame_diff(&after, &coarse);
    assert!(worst <= 1e-6, "a reused renderer differs by {worst}");
    drop((reused, fresh));
    drop(gpu);
    common::assert_clean(&log);
}

/// The failure pre-integration exists for: a TF peak 0.04 wide on a blob
/// whose value changes by ~0.1 per voxel near the peak's isosurface. At
/// δ = 2 post-classification samples straddle the peak (rings, gaps);
/// pre-integration integrates it. Reference: post at δ = 1/32.
#[test]
fn preint_beats_post_on_a_narrow_peak_at_large_steps() {
    let (gpu, log) = common::gpu();
    let blob = Phantom::Blob.generate(64).unwrap();
    let tf = tf(
        r#"{"points": [{"value": 0, "rgba": [0,0,0,0]}, {"value": 0.48, "rgba": [0,0,0,0]}, {"value": 0.5, "rgba": [1,0.8,0.5,0.9]}, {"value": 0.52, "rgba": [0,0,0,0]}, {"value": 1, "rgba": [0,0,0,0]}]}"#,
    );
    let camera = Camera {
        azimuth: 20.0,
        elevation: 10.0,
        zoom: 1.2,
        ..Camera::default()
    };
    let mut renderer = Renderer::new(&gpu, &blob, None).unwrap();
    let render = |renderer: &mut Renderer, classification, step| {
        let mut scene = common::scene(Mode::Composite, tf.clone(), step, 0.0, false);
        scene.classification = classification;
        scene.early_exit = 1.0;
        renderer.render(&scene, &camera, 64, 64).unwrap().0
    };
    let reference = render(&mut renderer, Classification::Post, 1.0 / 32.0);
    assert!(
        reference.pixels.iter().any(|p| p[3] > 0.5),
        "the shell is visible"
    );
    let post = rmse(
        &render(&mut renderer, Classification::Post, 2.0),
        &reference,
    );
    let preint = rmse(
        &render(&mut renderer, Classification::Preint, 2.0),
        &reference,
    );
    assert!(
        preint * 3.0 <= post,
        "δ = 2: preint RMSE {preint:.4} is not 3× below post {post:.4}"
    );
    // Both converge: at δ = 1/4 each is within a small error of the reference.
    let post_fine = rmse(
        &render(&mut renderer, Classification::Post, 0.25),
        &reference,
    );
    let preint_fine = rmse(
        &render(&mut renderer, Classification::Preint, 0.25),
        &reference,
    );
    assert!(
        preint_fine < 0.02 && preint_fine < preint,
        "preint δ = 1/4: {preint_fine}"
    );
    assert!(
        post_fine < post,
        "post δ = 1/4: {post_fine} vs δ = 2: {post}"
    );
    eprintln!("RMSE vs δ=1/32: post δ2 {post:.4}, preint δ2 {preint:.4}, post δ¼ {post_fine:.4}, preint δ¼ {preint_fine:.4}");
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// Pre-integration does not lose to post-classification at equal δ, shaded
/// or not, on the chest CT under CT-Bone (a smooth ramp over a 6000-HU
/// window, which the 256² table used to round off: short segments take
/// the 4096-entry 1D table), the narrow peak (3–50× below post), and the
/// MNI brain under the gray window voxray chooses for it (Otsu to the
/// 99.5th percentile: 89–228, fixed here), which it used to lose 1.8× unshaded: clamping values
/// below the window to its bottom (now split, as above) and the chord's
/// curvature error (now shifted). Shaded, each segment's lighting is
/// interpolated between its ends. Reference: post at δ = 1/64, every sample.
#[test]
fn preint_never_loses_to_post() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    let read = |p: &str| Volume::read(&dir.join(p), &Default::default()).expect(p);
    let ct = read("ct_lung1_pyradiomics/lung1_image.nrrd");
    let mni = read("mri_mni152_2009a/mni_icbm152_t1_tal_nlin_sym_09a_converted.nii.gz");
    let bone = TransferFunction::preset("ct-bone", (0.0, 1.0)).unwrap();
    let gray = TransferFunction::gray(89.0, 228.0);
    let peak = tf(
        r#"{"points": [{"value": 0, "rgba": [0,0,0,0]}, {"value": 0.48, "rgba": [0,0,0,0]}, {"value": 0.5, "rgba": [1,0.8,0.5,0.9]}, {"value": 0.52, "rgba": [0,0,0,0]}, {"value": 1, "rgba": [0,0,0,0]}]}"#,
    );
    let blob = Phantom::Blob.generate(64).unwrap();
    let (gpu, log) = common::gpu();
    let scenes = [
        ("CT", &ct, bone, 1.3),
        ("peak", &blob, peak, 2.6),
        ("MNI", &mni, gray, 1.0),
    ];
    for (name, volume, tf, zoom) in scenes {
        let camera = Camera {
            azimuth: 20.0,
            elevation: 10.0,
            zoom,
            ..Camera::default()
        };
        let mut renderer = Renderer::new(&gpu, volume, None).unwrap();
        for shading in [false, true] {
            let mut render = |classification, step| {
                let mut scene = common::scene(Mode::Composite, tf.clone(), step, 0.0, shading);
                scene.classification = classification;
                scene.early_exit = 1.0;
                renderer.render(&scene, &camera, 96, 96).unwrap().0
            };
            let reference = render(Classification::Post, 1.0 / 64.0);
            for step in [0.125, 0.5, 1.0, 2.0] {
                let post = rmse(&render(Classification::Post, step), &reference);
                let preint = rmse(&render(Classification::Preint, step), &reference);
                eprintln!(
                    "{name} shaded {shading} δ = {step}: preint {preint:.3e}, post {post:.3e}"
                );
                assert!(
                    preint <= post,
                    "{name} shaded {shading} δ = {step}: preint {preint:.3e} > post {post:.3e}"
                );
            }
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// On a field linear along the ray, pre-integration is exact at any step:
/// its segments are the field's, the curvature shift is zero, and a segment
/// whose values leave the TF's table is split where they cross its edges
/// (clamping them instead took a value below the window for the window's
/// bottom, so a step from below it into the window ramped up over the whole
/// step: measured 5.5·10⁻³ too much opacity at δ = 4 before the split).
/// The view looks down z through a ramp v = z − ½ (voxel units, clamped at
/// the faces), under a tent TF from 16 to 32 whose table spans just the
/// tent, so every ray crosses both table edges, with opacity beyond both
/// (the TF's edge entries). Expected opacity:
/// 1 − exp(−∫ τ(v(z)) dz), with τ = −ln(1 − α) per voxel, integrated in f64
/// (10⁵ midpoint steps).
#[test]
fn preint_is_exact_on_a_linear_ramp_across_the_table_edges() {
    let (gpu, log) = common::gpu();
    let (n, depth) = (16u32, 64u32);
    let data = (0..n * n * depth).map(|i| (i / (n * n)) as f32).collect();
    let dims = [n, n, depth];
    let volume = Volume::new(dims, [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    let peak = 0.1;
    let tf = tf(&format!(
        r#"{{"points": [{{"value": 16, "rgba": [0.8, 0.6, 0.4, 0.01]}}, {{"value": 24, "rgba": [0.8, 0.6, 0.4, {peak}]}}, {{"value": 32, "rgba": [0.8, 0.6, 0.4, 0.02]}}]}}"#
    ));
    // The tent, and the TF's edge entries beyond it (0.01 below, 0.02 above).
    let alpha = |v: f64| match v {
        v if v < 16.0 => 0.01,
        v if v > 32.0 => 0.02,
        v if v < 24.0 => 0.01 + (peak - 0.01) * (v - 16.0) / 8.0,
        v => peak + (0.02 - peak) * (v - 24.0) / 8.0,
    };
    let steps = 100_000;
    let h = depth as f64 / steps as f64;
    let optical_depth: f64 = (0..steps)
        .map(|i| {
            let v = ((i as f64 + 0.5) * h - 0.5).clamp(0.0, depth as f64 - 1.0);
            -(1.0 - alpha(v)).ln() * h
        })
        .sum();
    let expected = 1.0 - (-optical_depth).exp();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    for step in [0.5, 1.0, 2.0, 3.0, 4.0] {
        let mut scene = common::scene(Mode::Composite, tf.clone(), step, 0.0, false);
        scene.early_exit = 1.0;
        scene.classification = Classification::Preint;
        let (frame, _) = renderer.render(&scene, &common::view_z(), n, n).unwrap();
        let p = frame.pixel(n / 2, n / 2);
        eprintln!("δ = {step}: opacity {} vs {expected:.6}", p[3]);
        assert!(
            (p[3] as f64 - expected).abs() < 2e-4,
            "δ = {step}: opacity {} vs {expected}",
            p[3]
        );
        assert!((p[0] - 0.8 * p[3]).abs() < 1e-4, "premultiplied red");
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}
