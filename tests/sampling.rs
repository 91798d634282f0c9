//! Where samples lie (`--sampling`): view- and object-aligned slices match the
//! CPU reference, and reproduce the slice-based methods' known failures —
//! intensity that changes with view angle, and popping when the dominant
//! axis switches — which ray sampling does not have.

mod common;

use voxray::render::{Camera, Frame, Mode, Renderer, Sampling, Scene, TransferFunction};
use voxray::volume::{DType, Phantom, Volume};

fn tf(json: &str) -> TransferFunction {
    TransferFunction::from_json(json).unwrap()
}

#[test]
fn slices_match_the_reference_in_every_mode() {
    let (gpu, log) = common::gpu();
    let blob = Phantom::Blob.generate(24).unwrap();
    let camera = Camera {
        azimuth: 30.0,
        elevation: 20.0,
        zoom: 1.3,
        ..Camera::default()
    };
    for sampling in [Sampling::ViewSlices, Sampling::ObjectSlices] {
        for mode in [
            Mode::Composite,
            Mode::Mip,
            Mode::Average,
            Mode::Distance,
            Mode::Iso,
        ] {
            let tf = match mode {
                Mode::Composite => tf(
                    r#"{"points": [{"value": 0, "rgba": [0,0,0,0]}, {"value": 1, "rgba": [1,0.6,0.3,0.3]}]}"#,
                ),
                Mode::Distance => tf(
                    r#"{"points": [{"value": 0, "rgba": [0,0,0,1]}, {"value": 30, "rgba": [1,1,1,1]}]}"#,
                ),
                _ => TransferFunction::preset("gray", (0.0, 1.0)).unwrap(),
            };
            for step in [0.5, 1.5] {
                let mut scene = common::scene(mode, tf.clone(), step, 0.5, mode == Mode::Iso);
                scene.sampling = sampling;
                let (_, err) = common::against_reference(&gpu, &blob, &scene, &camera, (20, 16));
                assert!(
                    err < 2e-3,
                    "{sampling:?} {mode:?} step {step}: GPU vs reference {err}"
                );
            }
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// A constant cube, α = 0.03 per voxel, seen edge-on at azimuth θ: the
/// centre ray crosses L = N / cos θ voxels (θ ≤ 45°). Ray sampling gives
/// 1 − (1 − α)^L. Object slices cross N planes δ apart whatever θ, with
/// opacity corrected for δ, so they give 1 − (1 − α)^N: too transparent
/// by a factor cos θ in optical depth, the 2D-texture-slicing artefact.
#[test]
fn object_slices_lose_opacity_with_view_angle_and_rays_do_not() {
    let (gpu, log) = common::gpu();
    let n = 32u32;
    let cube = Volume::new(
        [n; 3],
        [1.0; 3],
        DType::F32,
        vec![1.0; (n * n * n) as usize],
    )
    .unwrap();
    let alpha: f64 = 0.03;
    let tf = tf(&format!(
        r#"{{"points": [{{"value": 0, "rgba": [1, 1, 1, {alpha}]}}, {{"value": 1, "rgba": [1, 1, 1, {alpha}]}}]}}"#
    ));
    let mut renderer = Renderer::new(&gpu, &cube, None).unwrap();
    let step = 0.5;
    // The lattice's n samples cover n·δ within δ/2 of the path: opacity
    // within (1 − A)·(1 − (1 − α)^(δ/2)) < α·δ/2.
    let tolerance = alpha * step / 2.0;
    let centre = |sampling, azimuth: f64, renderer: &mut Renderer| {
        let scene = Scene {
            sampling,
            early_exit: 1.0,
            shading: false,
            step,
            ..Scene::new(Mode::Composite, tf.clone())
        };
        let camera = Camera {
            azimuth,
            elevation: 0.0,
            orthographic: true,
            ..Camera::default()
        };
        let (frame, _) = renderer.render(&scene, &camera, 33, 33).unwrap();
        frame.pixel(16, 16)[3] as f64
    };
    for azimuth in [0.0f64, 15.0, 30.0, 40.0] {
        let length = n as f64 / azimuth.to_radians().cos();
        let ray = centre(Sampling::Ray, azimuth, &mut renderer);
        let exact = 1.0 - (1.0 - alpha).powf(length);
        assert!(
            (ray - exact).abs() < tolerance,
            "ray θ {azimuth}: {ray} vs {exact}"
        );
        let object = centre(Sampling::ObjectSlices, azimuth, &mut renderer);
        let predicted = 1.0 - (1.0 - alpha).powf(n as f64);
        assert!(
            (object - predicted).abs() < tolerance,
            "object slices θ {azimuth}: {object} vs 1 − (1 − α)^N = {predicted}"
        );
        if azimuth >= 30.0 {
            assert!(
                exact - object > 5.0 * tolerance,
                "θ {azimuth}: the artefact shows"
            );
        }
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// Turning the camera by 0.02° changes a ray-sampled image a little. With
/// object slices the same turn across 45°, where the slicing axis switches
/// from y to x, moves every sample at once: the image pops.
#[test]
fn object_slices_pop_when_the_dominant_axis_switches() {
    let (gpu, log) = common::gpu();
    let head = Phantom::Head.generate(64).unwrap();
    let tf = TransferFunction::preset("ct-bone", head.value_range()).unwrap();
    let mut renderer = Renderer::new(&gpu, &head, None).unwrap();
    let mut image = |sampling, azimuth: f64| -> Frame {
        let scene = Scene {
            sampling,
            step: 2.0,
            ..Scene::new(Mode::Composite, tf.clone())
        };
        let camera = Camera {
            azimuth,
            elevation: 10.0,
            zoom: 1.3,
            ..Camera::default()
        };
        renderer.render(&scene, &camera, 64, 64).unwrap().0
    };
    let rmse = |a: &Frame, b: &Frame| {
        voxray::render::metrics::ImageError::between(a, b)
            .unwrap()
            .rmse
    };
    let mut turn =
        |sampling, from: f64| rmse(&image(sampling, from), &image(sampling, from + 0.02));
    let ray_across = turn(Sampling::Ray, 44.99);
    let object_across = turn(Sampling::ObjectSlices, 44.99);
    let object_within = turn(Sampling::ObjectSlices, 40.0);
    assert!(
        object_across > 5.0 * ray_across && object_across > 5.0 * object_within,
        "across 45°: object slices {object_across:.4}, rays {ray_across:.4}; object slices at 40°: {object_within:.4}"
    );
    eprintln!("0.02° turn RMSE: rays across 45° {ray_across:.5}, object slices across 45° {object_across:.5}, object slices at 40° {object_within:.5}");
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}
