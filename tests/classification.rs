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

/// Pre-integration does not lose to post-classification at equal δ ≤ 1, on
/// the two cases the sweep showed: the chest CT under CT-Bone (a smooth ramp
/// over a 6000-HU window, where the 256² table used to round off the TF:
/// short segments now take the 4096-entry 1D table; measured 2.7× below post
/// at δ = ⅛, 1.4× at ½) and the narrow peak (3–30×). Unshaded: lit, preint
/// takes its segments' normals from their ends and is within 3–10% of post
/// on the CT (README). Reference: post at δ = 1/32, every sample.
#[test]
fn preint_never_loses_to_post() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    let ct = dir.join("ct_lung1_pyradiomics/lung1_image.nrrd");
    let ct = voxray::volume::Volume::read(&ct, &Default::default()).expect("the shared chest CT");
    let bone = TransferFunction::preset("ct-bone", (0.0, 1.0)).unwrap();
    let peak = tf(
        r#"{"points": [{"value": 0, "rgba": [0,0,0,0]}, {"value": 0.48, "rgba": [0,0,0,0]}, {"value": 0.5, "rgba": [1,0.8,0.5,0.9]}, {"value": 0.52, "rgba": [0,0,0,0]}, {"value": 1, "rgba": [0,0,0,0]}]}"#,
    );
    let blob = Phantom::Blob.generate(64).unwrap();
    let (gpu, log) = common::gpu();
    for (name, volume, tf, zoom) in [("CT", &ct, bone, 1.3), ("peak", &blob, peak, 2.6)] {
        let camera = Camera {
            azimuth: 20.0,
            elevation: 10.0,
            zoom,
            ..Camera::default()
        };
        let mut renderer = Renderer::new(&gpu, volume, None).unwrap();
        let mut render = |classification, step| {
            let mut scene = common::scene(Mode::Composite, tf.clone(), step, 0.0, false);
            scene.classification = classification;
            scene.early_exit = 1.0;
            renderer.render(&scene, &camera, 96, 96).unwrap().0
        };
        let reference = render(Classification::Post, 1.0 / 32.0);
        for step in [0.125, 0.5, 1.0, 2.0] {
            let post = rmse(&render(Classification::Post, step), &reference);
            let preint = rmse(&render(Classification::Preint, step), &reference);
            eprintln!("{name} δ = {step}: preint {preint:.3e}, post {post:.3e}");
            // At δ = 2 on the CT the segments' linear value (between samples
            // two voxels apart) costs preint what post's point samples cost
            // it: measured 4.70 vs 4.62·10⁻³; elsewhere preint is ahead.
            let margin = if step >= 2.0 { 1.05 } else { 1.0 };
            assert!(
                preint <= margin * post,
                "{name} δ = {step}: preint {preint:.3e} > {margin} × post {post:.3e}"
            );
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}
