//! 2D transfer functions over (value, |∇v|): one that equals a 1D TF along
//! the value axis gives the 1D image; one that ramps with |∇v| gives VTK's
//! gradient opacity; the PNG form reads like the bands; skipping keeps them.

mod common;

use std::sync::Arc;

use voxray::render::tf2d::TransferFunction2D;
use voxray::render::{Camera, Frame, Mode, Renderer, Scene, TransferFunction};
use voxray::volume::Phantom;

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-tf2d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

const RAMP: &str =
    r#"[{"value": 0, "rgba": [0.2, 0.5, 1, 0]}, {"value": 1, "rgba": [1, 0.8, 0.4, 0.3]}]"#;

fn tf2d(json: &str) -> Arc<TransferFunction2D> {
    // One file per call: tests run in parallel, and two JSONs of the same
    // length once shared a name, one test reading while the other wrote.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = scratch(&format!("tf{call}.json"));
    std::fs::write(&path, json).unwrap();
    Arc::new(TransferFunction2D::load(&path).unwrap())
}

fn camera() -> Camera {
    Camera {
        azimuth: 30.0,
        elevation: 20.0,
        zoom: 1.3,
        ..Camera::default()
    }
}

fn render(renderer: &mut Renderer, scene: &Scene) -> Frame {
    renderer.render(scene, &camera(), 48, 40).unwrap().0
}

#[test]
fn a_2d_tf_constant_in_gradient_gives_the_1d_image() {
    let (gpu, log) = common::gpu();
    let blob = Phantom::Blob.generate(32).unwrap();
    let mut renderer = Renderer::new(&gpu, &blob, None).unwrap();
    let tf = TransferFunction::from_json(&format!(r#"{{"points": {RAMP}}}"#)).unwrap();
    let one = Scene::new(Mode::Composite, tf.clone());
    let bands = tf2d(&format!(
        r#"{{"gradient_range": [0, 0.5], "bands": [{{"gradient": 0, "points": {RAMP}}}, {{"gradient": 0.5, "points": {RAMP}}}]}}"#
    ));
    let two = Scene {
        tf2d: Some(bands),
        ..one.clone()
    };
    let a = render(&mut renderer, &one);
    let b = render(&mut renderer, &two);
    let diff = common::max_frame_diff(&a, &b);
    assert!(diff < 1e-4, "2D TF constant in |∇v| vs 1D: {diff}");
    assert!(a.pixels.iter().any(|p| p[3] > 0.2));

    // The PNG form of the same, quantised to 8 bits.
    let png = scratch("ramp.png");
    let mut img = image::RgbaImage::new(256, 2);
    for (x, _, p) in img.enumerate_pixels_mut() {
        let c = tf.eval(x as f64 / 255.0);
        *p = image::Rgba(c.map(|v| (v * 255.0).round() as u8));
    }
    img.save(&png).unwrap();
    let from_png = tf2d(&format!(
        r#"{{"image": "{}", "value_range": [0, 1], "gradient_range": [0, 0.5]}}"#,
        png.file_name().unwrap().to_string_lossy()
    ));
    let c = render(
        &mut renderer,
        &Scene {
            tf2d: Some(from_png),
            ..one.clone()
        },
    );
    let diff = common::max_frame_diff(&a, &c);
    // Each sample's 8-bit opacity is off by up to 1/510; along a ray the
    // errors of its few dozen contributing samples add up (measured 0.015).
    assert!(diff < 0.03, "PNG 2D TF vs 1D: {diff}");
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// Opacity a·|∇v|/G from bands at |∇v| = 0 (clear) and G (α = a) is VTK's
/// gradient opacity with the ramp [0, G]; at δ = 1 the two orders of
/// opacity correction and ramp coincide.
#[test]
fn a_2d_tf_ramping_in_gradient_is_gradient_opacity() {
    let (gpu, log) = common::gpu();
    let blob = Phantom::Blob.generate(32).unwrap();
    let mut renderer = Renderer::new(&gpu, &blob, None).unwrap();
    let tf = TransferFunction::from_json(&format!(r#"{{"points": {RAMP}}}"#)).unwrap();
    let g = 0.08;
    let clear =
        r#"[{"value": 0, "rgba": [0.2, 0.5, 1, 0]}, {"value": 1, "rgba": [1, 0.8, 0.4, 0]}]"#;
    let bands = tf2d(&format!(
        r#"{{"gradient_range": [0, {g}], "bands": [{{"gradient": 0, "points": {clear}}}, {{"gradient": {g}, "points": {RAMP}}}]}}"#
    ));
    let vtk = Scene {
        step: 1.0,
        gradient_opacity: Some([0.0, g]),
        ..Scene::new(Mode::Composite, tf)
    };
    let ours = Scene {
        gradient_opacity: None,
        tf2d: Some(bands),
        ..vtk.clone()
    };
    let a = render(&mut renderer, &vtk);
    let b = render(&mut renderer, &ours);
    let diff = common::max_frame_diff(&a, &b);
    assert!(
        diff < 2e-3,
        "2D TF ramp in |∇v| vs gradient opacity: {diff}"
    );
    assert!(a.pixels.iter().any(|p| p[3] > 0.05));
    // Skipping keeps the 2D TF's image.
    let unskipped = render(
        &mut renderer,
        &Scene {
            skip: false,
            ..ours.clone()
        },
    );
    assert!(common::max_frame_diff(&b, &unskipped) <= 1e-6);
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}
