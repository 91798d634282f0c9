//! Cropping and slabs: rays see only the crop box (VTK's cropping) and,
//! for MIP, MinIP and average, only a slab across the view through the
//! point looked at. Checked on blocks of known place, and against the f64
//! reference, which clips with the same `MarchParams::span`.

mod common;

use voxray::render::{Camera, Mode, Scene, TexelFormat, TransferFunction, ViewAxis};
use voxray::volume::{DType, Volume};

/// 24³, zero but for a bright block (1) at x 2..5, y 2..5 and a dim one
/// (0.5) at x, y 10..14, both at z 10..14.
fn blocks() -> Volume {
    let mut data = vec![0f32; 24 * 24 * 24];
    let mut fill = |x: std::ops::Range<usize>, y: std::ops::Range<usize>, v: f32| {
        for k in 10..14 {
            for j in y.clone() {
                for i in x.clone() {
                    data[(k * 24 + j) * 24 + i] = v;
                }
            }
        }
    };
    fill(2..5, 2..5, 1.0);
    fill(10..14, 10..14, 0.5);
    Volume::new([24; 3], [1.0; 3], DType::F32, data).unwrap()
}

fn mip(crop: Option<[[f64; 3]; 2]>, slab: Option<f64>) -> Scene {
    Scene {
        crop,
        slab,
        step: 0.25,
        ..Scene::new(Mode::Mip, TransferFunction::gray(0.0, 1.0))
    }
}

#[test]
fn rays_see_only_the_crop_box_and_the_slab() {
    let (gpu, log) = common::gpu();
    let volume = blocks();
    // Down z, one pixel per voxel column: the bright block at pixel (3, 20)
    // (row 0 is y = 24), the dim one at (11, 12).
    let down = common::view_z();
    let render = |scene: &Scene, camera: &Camera| {
        common::render(&gpu, &volume, TexelFormat::R32F, scene, camera, (24, 24))
    };
    let full = render(&mip(None, None), &down);
    assert!((full.pixel(3, 20)[0] - 1.0).abs() < 1e-5);
    let cropped = render(
        &mip(Some([[8.0, 0.0, 0.0], [24.0, 24.0, 24.0]]), None),
        &down,
    );
    assert!(cropped.pixel(3, 20)[0].abs() < 1e-5, "cropped away");
    assert!((cropped.pixel(11, 12)[0] - 0.5).abs() < 1e-5, "kept");
    // Along +y from the front: the bright block (y 2..5) lies in front of
    // the centre (y = 12); a 6 mm slab through the centre keeps only the dim one.
    let front = Camera {
        view: Some(ViewAxis::NegY),
        ..Camera::default()
    };
    let whole = render(&mip(None, None), &front);
    let slab = render(&mip(None, Some(6.0)), &front);
    // Image x runs with +x; rows from z = 24 down: the blocks sit at rows 10..14.
    assert!((whole.pixel(3, 12)[0] - 1.0).abs() < 1e-5);
    assert!(slab.pixel(3, 12)[0].abs() < 1e-5, "outside the slab");
    assert!(
        (slab.pixel(11, 12)[0] - 0.5).abs() < 1e-5,
        "inside the slab"
    );
    // The GPU and the reference clip the same way (orbit camera, both).
    let scene = mip(Some([[1.0, 3.0, 2.0], [20.0, 22.0, 21.0]]), Some(9.0));
    let (_, err) = common::against_reference(&gpu, &volume, &scene, &Camera::default(), (32, 32));
    assert!(err < 1e-5, "GPU against the reference: {err}");
    drop(gpu);
    common::assert_clean(&log);
}

#[test]
fn slabs_and_crops_are_checked() {
    let composite = Scene {
        slab: Some(4.0),
        ..Scene::new(Mode::Composite, TransferFunction::gray(0.0, 1.0))
    };
    assert!(composite
        .validate()
        .unwrap_err()
        .to_string()
        .contains("a slab is for mip"));
    let inverted = mip(Some([[5.0, 0.0, 0.0], [4.0, 1.0, 1.0]]), None);
    assert!(inverted
        .validate()
        .unwrap_err()
        .to_string()
        .contains("LO < HI"));
    let shadowed = Scene {
        shadows: voxray::render::Shadows::Volume,
        crop: Some([[0.0; 3], [4.0; 3]]),
        ..Scene::new(Mode::Composite, TransferFunction::gray(0.0, 1.0))
    };
    assert!(shadowed
        .validate()
        .unwrap_err()
        .to_string()
        .contains("--shadows volume does not crop"));
    let out = common::scratch_in("crop", "x.png");
    let run = common::voxray(&["render", "--crop", "1,2,3", "-o", out.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(2));
    // A crop outside the volume is refused; one reaching past it is clamped
    // (and recorded so).
    let small = [
        "render",
        "--phantom",
        "blob",
        "--phantom-size",
        "8",
        "--size",
        "8x8",
        "-q",
    ];
    let mut outside = small.to_vec();
    outside.extend(["--crop", "20,30,0,8,0,8", "-o", out.to_str().unwrap()]);
    let run = common::voxray(&outside);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(err.contains("--crop lies outside the volume"), "{err}");
    let stats = common::render_stats("crop", &["--crop", "-5,4,0,8,0,80"]);
    assert_eq!(
        stats["resolved"]["crop"],
        serde_json::json!([[0.0, 0.0, 0.0], [4.0, 8.0, 8.0]])
    );
}
