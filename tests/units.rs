//! Shading does not depend on the unit of the spacing: the same volume with
//! its spacing in metres, millimetres or micrometres (every spacing × k,
//! k from 1e-6 to 1e6) renders the same image, shaded and unshaded, with
//! gradients from the texture or on the fly, and with gradient opacity
//! (whose thresholds are per world unit, so they scale by 1/k).
//!
//! Gradients are stored per finest voxel (RGBA16F): per world unit, a field
//! in micrometres has gradients of 10^6 (past f16's 65504) and one in
//! metres of 10^-6 (below f16's normal range).

mod common;

use voxray::render::{Camera, Gradients, Mode, Scene, TexelFormat, TransferFunction};
use voxray::volume::{Phantom, Volume};

const UNITS: [f64; 5] = [1e-6, 1e-3, 1.0, 1e3, 1e6];

fn scaled(volume: &Volume, k: f64) -> Volume {
    Volume {
        spacing: volume.spacing.map(|s| s * k),
        ..volume.clone()
    }
}

fn scene(gradients: Gradients, gradient_opacity: Option<[f64; 2]>, k: f64) -> Scene {
    let tf = TransferFunction::preset("head", (0.0, 1.0)).expect("the head preset");
    Scene {
        shading: true,
        gradients,
        gradient_opacity: gradient_opacity.map(|[lo, hi]| [lo / k, hi / k]),
        ..Scene::new(Mode::Composite, tf)
    }
}

/// Orthographic cameras too: their eyes stand outside the box by a margin in
/// proportion to it (a margin of one world unit, as before, is most of the
/// way at k = 1e-6 and cost the rays' f32 origins a tenth of a voxel).
#[test]
fn orthographic_views_are_invariant_to_the_spacing_unit() {
    let (gpu, log) = common::gpu();
    let head = Phantom::Head.generate(24).expect("phantom");
    let cameras = [
        Camera {
            orthographic: true,
            azimuth: 30.0,
            elevation: 20.0,
            ..Camera::default()
        },
        common::view_z(),
    ];
    let unlit = Scene {
        shading: false,
        ..scene(Gradients::Texture, None, 1.0)
    };
    for camera in cameras {
        let base = common::render(&gpu, &head, TexelFormat::R32F, &unlit, &camera, (32, 32));
        assert!(base.pixels.iter().filter(|p| p[3] > 0.1).count() > 100);
        for k in UNITS {
            let frame = common::render(
                &gpu,
                &scaled(&head, k),
                TexelFormat::R32F,
                &unlit,
                &camera,
                (32, 32),
            );
            let diff = common::max_frame_diff(&base, &frame);
            assert!(diff <= 2e-3, "{camera:?} k={k}: {diff}");
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// Every pixel within 2e-3 of the k = 1 image (a few f32 ulps of camera
/// arithmetic at another scale move a sample by ~1e-7 of a voxel; f16
/// gradients and 8-bit outputs are far coarser). Before gradients were
/// stored per voxel the heart differed by up to 48/255 at k = 1e-6.
#[test]
fn shading_is_invariant_to_the_spacing_unit() {
    let (gpu, log) = common::gpu();
    // Anisotropic, so the relative spacing matters: z voxels twice as long.
    let mut head = Phantom::Head.generate(32).expect("phantom");
    head.spacing = [1.0, 1.0, 2.0];
    let camera = Camera {
        azimuth: 30.0,
        elevation: 20.0,
        ..Camera::default()
    };
    for (gradients, opacity) in [
        (Gradients::Texture, None),
        (Gradients::OnTheFly, None),
        (Gradients::Texture, Some([0.0, 0.05])),
    ] {
        let base = common::render(
            &gpu,
            &head,
            TexelFormat::R32F,
            &scene(gradients, opacity, 1.0),
            &camera,
            (48, 48),
        );
        let lit = base.pixels.iter().filter(|p| p[3] > 0.1).count();
        assert!(lit > 200, "{gradients:?}: the head covers {lit} pixels");
        for k in UNITS {
            let frame = common::render(
                &gpu,
                &scaled(&head, k),
                TexelFormat::R32F,
                &scene(gradients, opacity, k),
                &camera,
                (48, 48),
            );
            let diff = common::max_frame_diff(&base, &frame);
            assert!(diff <= 2e-3, "{gradients:?} {opacity:?} k={k}: {diff}");
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// The CPU reference agrees at both ends of the range (its gradients are
/// per voxel too): a unit-free model, not one that happens to match.
#[test]
fn the_reference_agrees_in_any_unit() {
    let (gpu, log) = common::gpu();
    let head = Phantom::Head.generate(24).expect("phantom");
    for k in [1e-6, 1e6] {
        let (_, err) = common::against_reference(
            &gpu,
            &scaled(&head, k),
            &scene(Gradients::Texture, None, k),
            &Camera::default(),
            (32, 32),
        );
        assert!(err < 2e-3, "k={k}: {err}");
    }
    drop(gpu);
    common::assert_clean(&log);
}
