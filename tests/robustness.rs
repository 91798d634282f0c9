//! Inputs where methods are fragile: flat and constant fields, degenerate
//! volumes, a camera inside the box; plus determinism and "no more than a
//! scene needs" (no gradient texture for modes without normals).

mod common;

use voxray::render::{Camera, Mode, Renderer, TexelFormat, TransferFunction};
use voxray::volume::{DType, Phantom, Volume};

fn constant_tf(rgb: [f64; 3], alpha: f64) -> TransferFunction {
    TransferFunction::from_json(&format!(
        r#"{{"points": [{{"value": 0, "rgba": [{}, {}, {}, {alpha}]}}]}}"#,
        rgb[0], rgb[1], rgb[2]
    ))
    .unwrap()
}

/// A constant volume has zero gradient everywhere: the normal faces the
/// viewer, so on an axis view (headlight along the ray) every sample is lit
/// c·(ambient + diffuse) + specular (n·h = 1), and A = 1 − (1 − α)^L.
#[test]
fn flat_field_shades_as_facing_the_viewer() {
    let (gpu, log) = common::gpu();
    let volume = Volume::new([16, 16, 16], [1.0; 3], DType::F32, vec![7.0; 16 * 16 * 16]).unwrap();
    let c = [0.5, 0.25, 0.125];
    let scene = common::scene(Mode::Composite, constant_tf(c, 0.1), 0.5, 7.0, true);
    let mut scene = scene;
    scene.early_exit = 1.0;
    let frame = common::render(
        &gpu,
        &volume,
        TexelFormat::R32F,
        &scene,
        &common::view_z(),
        (16, 16),
    );
    let a = 1.0 - 0.9f64.powi(16);
    for p in &frame.pixels {
        assert!((p[3] as f64 - a).abs() < 1e-4, "alpha {} vs {a}", p[3]);
        for ch in 0..3 {
            let l = scene.lighting;
            let expected = a * (c[ch] * (l.ambient + l.diffuse) as f64 + l.specular as f64);
            assert!((p[ch] as f64 - expected).abs() < 1e-4, "{p:?}");
        }
    }
    // Iso on a constant volume at its value: the first point is already inside.
    let iso = common::scene(Mode::Iso, constant_tf([1.0; 3], 1.0), 0.5, 7.0, true);
    let frame = common::render(
        &gpu,
        &volume,
        TexelFormat::R32F,
        &iso,
        &common::view_z(),
        (16, 16),
    );
    assert!(frame
        .pixels
        .iter()
        .all(|p| p.iter().all(|v| v.is_finite()) && p[3] == 1.0));
    drop(gpu);
    common::assert_clean(&log);
}

/// A directional light at right angles to the view: on a flat field (normal
/// toward the viewer, +z on `--view z`) diffuse is 0 and the half vector is
/// 45° off, so each sample is c·ambient + specular·cos(45°)^shininess.
#[test]
fn directional_light_follows_blinn_phong() {
    let (gpu, log) = common::gpu();
    let volume = Volume::new([8, 8, 8], [1.0; 3], DType::F32, vec![1.0; 512]).unwrap();
    let c = [0.8, 0.4, 0.2];
    let mut scene = common::scene(Mode::Composite, constant_tf(c, 0.2), 1.0, 1.0, true);
    scene.early_exit = 1.0;
    scene.lighting.toward_light = Some([1.0, 0.0, 0.0]);
    scene.lighting.shininess = 4.0;
    let frame = common::render(
        &gpu,
        &volume,
        TexelFormat::R32F,
        &scene,
        &common::view_z(),
        (8, 8),
    );
    let l = scene.lighting;
    let a = 1.0 - 0.8f64.powi(8);
    let spec = l.specular as f64 * 0.5f64.sqrt().powi(4);
    for p in &frame.pixels {
        for ch in 0..3 {
            let expected = a * (c[ch] * l.ambient as f64 + spec);
            assert!(
                (p[ch] as f64 - expected).abs() < 1e-4,
                "{p:?} vs {expected}"
            );
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// A 1×N×N volume (one voxel thick) renders in every mode, finite, and
/// matches the reference; its gradient across x is zero by construction.
#[test]
fn single_voxel_thick_volume_renders_every_mode() {
    let (gpu, log) = common::gpu();
    let n = 16usize;
    let data: Vec<f32> = (0..n * n)
        .map(|i| ((i % n) as f32 * 0.3).sin() + (i / n) as f32 * 0.05)
        .collect();
    let volume = Volume::new([1, n as u32, n as u32], [1.0; 3], DType::F32, data).unwrap();
    let (lo, hi) = volume.value_range();
    let camera = Camera {
        azimuth: 70.0,
        elevation: 10.0,
        zoom: 1.2,
        ..Camera::default()
    };
    for mode in Mode::ALL {
        let tf = TransferFunction::gray(lo, hi);
        let mut scene = common::scene(mode, tf, 0.5, (lo + hi) / 2.0, true);
        scene.early_exit = 1.0;
        let (_, err) = common::against_reference(&gpu, &volume, &scene, &camera, (24, 24));
        assert!(err < 1e-3, "{mode:?}: {err}");
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// Zoomed in so far that the eye is inside the box: rays start at the eye
/// (t = 0), and the image still matches the reference.
#[test]
fn camera_inside_the_volume() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::Blob.generate(24).unwrap();
    let camera = Camera {
        zoom: 12.0,
        fov: 60.0,
        ..Camera::default()
    };
    let frame_eye = camera.frame(volume.extent(), 32, 32).eye;
    assert!(
        frame_eye.to_array().iter().all(|&x| x > 0.0 && x < 24.0),
        "eye {frame_eye} inside"
    );
    for mode in [Mode::Composite, Mode::Mip, Mode::Average] {
        let mut scene = common::scene(mode, TransferFunction::gray(0.0, 1.0), 0.5, 0.5, false);
        scene.early_exit = 1.0;
        let (frame, err) = common::against_reference(&gpu, &volume, &scene, &camera, (32, 32));
        assert!(err < 1e-3, "{mode:?}: {err}");
        assert!(
            frame.pixels.iter().all(|p| p[3] > 0.0),
            "every ray starts inside"
        );
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// Large steps (up to 4 voxels) stay finite and the error against a fine
/// step grows with δ.
#[test]
fn large_steps_stay_finite_and_error_grows() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::MarschnerLobb.generate(41).unwrap();
    let tf = TransferFunction::from_json(
        r#"{"points": [{"value": 0.3, "rgba": [0, 0, 0, 0]}, {"value": 0.7, "rgba": [1, 0.8, 0.6, 0.4]}]}"#,
    )
    .unwrap();
    let camera = Camera::default();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    let render = |r: &mut Renderer, step: f64| {
        let scene = common::scene(Mode::Composite, tf.clone(), step, 0.5, false);
        r.render(&scene, &camera, 48, 48).unwrap().0
    };
    let fine = render(&mut renderer, 1.0 / 32.0);
    let mut last = 0.0;
    for step in [0.5, 1.0, 2.0, 4.0] {
        let frame = render(&mut renderer, step);
        assert!(frame.pixels.iter().flatten().all(|v| v.is_finite()));
        let rmse = (frame
            .pixels
            .iter()
            .zip(&fine.pixels)
            .map(|(a, b)| (0..4).map(|c| (a[c] - b[c]).powi(2) as f64).sum::<f64>())
            .sum::<f64>()
            / (48.0 * 48.0 * 4.0))
            .sqrt();
        assert!(rmse > last, "step {step}: rmse {rmse} not above {last}");
        last = rmse;
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

#[test]
fn same_scene_twice_gives_identical_bits() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::Head.generate(48).unwrap();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    let tf = TransferFunction::preset("head", volume.value_range()).unwrap();
    let scene = common::scene(Mode::Composite, tf, 0.5, 500.0, true);
    let (a, _) = renderer.render(&scene, &Camera::default(), 40, 40).unwrap();
    let (b, _) = renderer.render(&scene, &Camera::default(), 40, 40).unwrap();
    let bits = |f: &voxray::render::Frame| {
        f.pixels
            .iter()
            .flatten()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// MIP, MinIP, average, distance and iso never create the gradient texture;
/// the first shaded composite does, and reports its 8 bytes per voxel.
#[test]
fn gradient_texture_only_when_normals_are_needed() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::Sphere.generate(16).unwrap();
    let mut renderer = Renderer::new(&gpu, &volume, Some(TexelFormat::R32F)).unwrap();
    for mode in [Mode::Mip, Mode::Minip, Mode::Average, Mode::Distance] {
        let scene = common::scene(mode, TransferFunction::gray(0.0, 10.0), 1.0, 0.0, true);
        let (_, stats) = renderer.render(&scene, &Camera::default(), 8, 8).unwrap();
        assert!(
            !renderer.has_gradient_texture(),
            "{mode:?} built a gradient texture"
        );
        assert_eq!(stats.memory.gradient_texture, 0);
        assert_eq!(stats.bytes_per_voxel, 4.0);
    }
    let unshaded = common::scene(
        Mode::Composite,
        TransferFunction::gray(0.0, 10.0),
        1.0,
        0.0,
        false,
    );
    renderer
        .render(&unshaded, &Camera::default(), 8, 8)
        .unwrap();
    assert!(
        !renderer.has_gradient_texture(),
        "unshaded composite needs no normals"
    );
    // Shaded iso lights one point per ray: six taps there, no texture.
    let iso = common::scene(Mode::Iso, TransferFunction::gray(0.0, 10.0), 1.0, 0.0, true);
    let (_, stats) = renderer.render(&iso, &Camera::default(), 8, 8).unwrap();
    assert!(stats.shading && !renderer.has_gradient_texture());
    assert_eq!(stats.bytes_per_voxel, 4.0);
    let shaded = common::scene(
        Mode::Composite,
        TransferFunction::gray(0.0, 10.0),
        1.0,
        0.0,
        true,
    );
    // On the fly, shaded composite takes six taps per sample instead.
    let on_the_fly = voxray::render::Scene {
        gradients: voxray::render::Gradients::OnTheFly,
        ..shaded.clone()
    };
    let (_, stats) = renderer
        .render(&on_the_fly, &Camera::default(), 8, 8)
        .unwrap();
    assert!(stats.shading && !renderer.has_gradient_texture());
    assert_eq!(stats.bytes_per_voxel, 4.0);
    let (_, stats) = renderer.render(&shaded, &Camera::default(), 8, 8).unwrap();
    assert!(renderer.has_gradient_texture());
    assert!(stats.gpu.gradient_ms > 0.0);
    assert_eq!(stats.bytes_per_voxel, 12.0);
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// R16 stores 16-bit values: half the memory of R32F, within 1/65535 of range.
#[test]
fn r16_halves_memory_and_stays_within_quantisation() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::Blob.generate(24).unwrap();
    let scene = common::scene(Mode::Mip, TransferFunction::gray(0.0, 1.0), 1.0, 0.0, false);
    let mut r32 = Renderer::new(&gpu, &volume, Some(TexelFormat::R32F)).unwrap();
    let mut r16 = Renderer::new(&gpu, &volume, Some(TexelFormat::R16)).unwrap();
    let (a, sa) = r32.render(&scene, &common::view_z(), 24, 24).unwrap();
    let (b, sb) = r16.render(&scene, &common::view_z(), 24, 24).unwrap();
    assert_eq!(sa.memory.value_texture, 2 * sb.memory.value_texture);
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        assert!((p[0] - q[0]).abs() <= 0.5 / 65535.0 + 1e-6, "{p:?} {q:?}");
    }
    drop((r32, r16));
    drop(gpu);
    common::assert_clean(&log);
}

/// Front-to-back "under" and back-to-front "over" compose the same samples:
/// they agree to float rounding when early termination is off.
#[test]
fn under_and_over_agree() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::MarschnerLobb.generate(41).unwrap();
    let tf = TransferFunction::from_json(
        r#"{"points": [{"value": 0.2, "rgba": [0.1, 0.3, 0.9, 0]}, {"value": 0.8, "rgba": [1, 0.6, 0.2, 0.3]}]}"#,
    )
    .unwrap();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    // Each classification, pre-integration's own back-to-front loop included.
    for classification in voxray::render::Classification::ALL {
        let mut scene = common::scene(Mode::Composite, tf.clone(), 0.5, 0.5, true);
        scene.early_exit = 1.0;
        scene.classification = classification;
        let (under, _) = renderer.render(&scene, &Camera::default(), 40, 40).unwrap();
        scene.compositing = voxray::render::Compositing::Over;
        let (over, stats) = renderer.render(&scene, &Camera::default(), 40, 40).unwrap();
        assert!(!stats.skip, "over cannot skip");
        let worst = common::max_frame_diff(&under, &over);
        assert!(
            worst < 1e-5,
            "{classification:?}: under and over differ by {worst}"
        );
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// The same seed gives the same bits; another seed moves the samples.
#[test]
fn jitter_is_deterministic_per_seed() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::Blob.generate(24).unwrap();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    let mut scene = common::scene(
        Mode::Composite,
        TransferFunction::gray(0.0, 1.0),
        1.0,
        0.5,
        false,
    );
    let bits = |f: &voxray::render::Frame| {
        f.pixels
            .iter()
            .flatten()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
    };
    scene.jitter = Some(1);
    let a = renderer
        .render(&scene, &Camera::default(), 32, 32)
        .unwrap()
        .0;
    let b = renderer
        .render(&scene, &Camera::default(), 32, 32)
        .unwrap()
        .0;
    scene.jitter = Some(2);
    let c = renderer
        .render(&scene, &Camera::default(), 32, 32)
        .unwrap()
        .0;
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}
