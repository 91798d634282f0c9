//! Every ray function on the GPU against the f64 CPU reference marcher: same
//! rays, same sample lattice, same stored texels and table. What is left is
//! f32 arithmetic and the driver's filtering, bounded here by 1e-3.

mod common;

use voxray::render::reference::{self, ReferenceVolume};
use voxray::render::{Camera, Mode, TexelFormat, TransferFunction};
use voxray::volume::Phantom;

const SIZE: (u32, u32) = (48, 40);
const TOLERANCE: f64 = 1e-3;

fn cameras() -> [Camera; 2] {
    [
        Camera {
            azimuth: 30.0,
            elevation: 20.0,
            zoom: 1.3,
            ..Camera::default()
        },
        Camera {
            azimuth: -60.0,
            elevation: 35.0,
            zoom: 1.2,
            orthographic: true,
            ..Camera::default()
        },
    ]
}

fn check(phantom: Phantom, n: u32, mode: Mode, tf: TransferFunction, iso: f64, shading: bool) {
    check_with(phantom, n, mode, tf, iso, shading, |_| ());
}

fn check_with(
    phantom: Phantom,
    n: u32,
    mode: Mode,
    tf: TransferFunction,
    iso: f64,
    shading: bool,
    adjust: impl Fn(&mut voxray::render::Scene),
) {
    let (gpu, log) = common::gpu();
    let volume = phantom.generate(n).unwrap();
    for format in [TexelFormat::R32F, TexelFormat::R16] {
        let mut scene = common::scene(mode, tf.clone(), 0.5, iso, shading);
        // Early termination is a threshold: f32 and f64 may stop one sample
        // apart. It has its own test (exact.rs); here every sample counts.
        scene.early_exit = 1.0;
        adjust(&mut scene);
        let rv = ReferenceVolume::for_scene(&volume, format, &scene);
        for camera in cameras() {
            let frame = common::render(&gpu, &volume, format, &scene, &camera, SIZE);
            let expected = reference::render(&rv, &scene, &camera, SIZE.0, SIZE.1);
            let (err, at) = common::max_abs_diff(&frame, &expected);
            assert!(
                err < TOLERANCE,
                "{} {:?} {:?} ortho={}: max error {err:.2e} at pixel {at}: gpu {:?} cpu {:?}",
                phantom.name(),
                mode,
                format,
                camera.orthographic,
                frame.pixels[at],
                expected[at]
            );
            // The test must see something: a blank frame would match a blank reference.
            let lit = expected.iter().filter(|p| p[3] > 0.0).count();
            assert!(
                lit > (SIZE.0 * SIZE.1 / 10) as usize,
                "only {lit} pixels hit the volume"
            );
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

fn blob_tf() -> TransferFunction {
    TransferFunction::from_json(
        r#"{"points": [{"value": 0.0, "rgba": [0.1, 0.2, 0.9, 0.0]},
                       {"value": 0.4, "rgba": [0.9, 0.5, 0.1, 0.08]},
                       {"value": 1.0, "rgba": [1.0, 1.0, 1.0, 0.3]}]}"#,
    )
    .unwrap()
}

#[test]
fn composite_unshaded_matches_reference() {
    check(Phantom::Blob, 32, Mode::Composite, blob_tf(), 0.5, false);
}

#[test]
fn composite_shaded_matches_reference() {
    check(
        Phantom::MarschnerLobb,
        41,
        Mode::Composite,
        blob_tf(),
        0.5,
        true,
    );
}

#[test]
fn mip_matches_reference() {
    check(
        Phantom::Blob,
        32,
        Mode::Mip,
        TransferFunction::gray(0.0, 1.0),
        0.5,
        false,
    );
}

#[test]
fn minip_matches_reference() {
    check(
        Phantom::Sphere,
        32,
        Mode::Minip,
        TransferFunction::gray(-8.0, 12.0),
        0.0,
        false,
    );
}

#[test]
fn average_matches_reference() {
    check(
        Phantom::MarschnerLobb,
        41,
        Mode::Average,
        TransferFunction::gray(0.0, 1.0),
        0.5,
        false,
    );
}

#[test]
fn distance_matches_reference() {
    check(
        Phantom::Sphere,
        32,
        Mode::Distance,
        TransferFunction::gray(0.0, 56.0),
        0.0,
        false,
    );
}

#[test]
fn iso_matches_reference() {
    let tf = TransferFunction::preset("white", (0.0, 1.0)).unwrap();
    check(Phantom::MarschnerLobb, 41, Mode::Iso, tf, 0.5, true);
}

/// Jittered phases (same hash on both sides), with skipping on: the lattice
/// moves per pixel and the brick walk follows it.
#[test]
fn jittered_composite_and_iso_match_reference() {
    check_with(
        Phantom::Blob,
        32,
        Mode::Composite,
        blob_tf(),
        0.5,
        false,
        |s| s.jitter = Some(7),
    );
    let tf = TransferFunction::preset("white", (0.0, 1.0)).unwrap();
    check_with(Phantom::MarschnerLobb, 41, Mode::Iso, tf, 0.5, true, |s| {
        s.jitter = Some(99)
    });
}

#[test]
fn back_to_front_composite_matches_reference() {
    check_with(
        Phantom::Blob,
        32,
        Mode::Composite,
        blob_tf(),
        0.5,
        true,
        |s| s.compositing = voxray::render::Compositing::Over,
    );
}

#[test]
fn gradient_opacity_matches_reference() {
    for shading in [false, true] {
        check_with(
            Phantom::MarschnerLobb,
            41,
            Mode::Composite,
            blob_tf(),
            0.5,
            shading,
            |s| s.gradient_opacity = Some([0.0, 2.0]),
        );
    }
}

#[test]
fn composite_with_gradients_on_the_fly_matches_reference() {
    check_with(
        Phantom::Blob,
        24,
        Mode::Composite,
        blob_tf(),
        0.0,
        true,
        |s| {
            s.gradients = voxray::render::Gradients::OnTheFly;
            s.gradient_opacity = Some([0.0, 0.05]);
        },
    );
}

/// The RGBA32F gradient texture (`gradient_f32`, what `sweep --sources`
/// measures RGBA16F against) is exact: the GPU meets the unrounded
/// reference within 1e-5 (measured 9.6e-7: f32 arithmetic), where RGBA16F's
/// rounding moves the shaded blob by 7.1e-4, so a variant that stored halves
/// would fail by 70×.
#[test]
fn the_f32_gradient_texture_is_exact() {
    let (gpu, log) = common::gpu();
    let volume = Phantom::Blob.generate(24).unwrap();
    let mut scene = common::scene(Mode::Composite, blob_tf(), 0.5, 0.0, true);
    scene.early_exit = 1.0;
    let camera = &cameras()[0];
    let half = common::render(&gpu, &volume, TexelFormat::R32F, &scene, camera, SIZE);
    scene.gradients = voxray::render::Gradients::TextureF32;
    let full = common::render(&gpu, &volume, TexelFormat::R32F, &scene, camera, SIZE);
    let rv = ReferenceVolume::for_scene(&volume, TexelFormat::R32F, &scene);
    let expected = reference::render(&rv, &scene, camera, SIZE.0, SIZE.1);
    let (err, _) = common::max_abs_diff(&full, &expected);
    let rounding = common::max_frame_diff(&half, &full) as f64;
    assert!(
        err <= 1e-5,
        "RGBA32F against the exact reference: {err:.2e}"
    );
    assert!(
        rounding >= 1e-4,
        "RGBA16F moves the image by {rounding:.2e} only: the test cannot tell them apart"
    );
    drop(gpu);
    common::assert_clean(&log);
}
