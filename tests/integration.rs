//! `--integration exact` against the f64 closed forms of
//! `render::oracles::cells` (pieces cut at the voxel planes, Gauss–Legendre
//! integrals, extremes at the derivative's roots, the first hit by f64
//! bisection): the shader walks cells with a DDA and expands each cell's
//! cubic in f32, so what is left is f32 rounding. Rays are arbitrary: a
//! random field on an anisotropic grid, cameras at random angles (and along
//! an axis, where direction components are zero, and through cell corners).

mod common;

use voxray::render::reference::{self, ReferenceVolume};
use voxray::render::{Camera, Frame, Integration, Mode, Scene, TexelFormat, TransferFunction};
use voxray::volume::{DType, Phantom, Volume};

const SIZE: (u32, u32) = (40, 32);

/// A seeded field of uniform values in [0, 1) on a 13×10×9 grid with
/// spacing (1, 0.7, 1.6): every cell a different cubic.
fn random_field() -> Volume {
    let dims = [13u32, 10, 9];
    let mut state = 0x2545_f491_u64;
    let data = (0..dims.iter().product::<u32>())
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        })
        .collect();
    Volume::new(dims, [1.0, 0.7, 1.6], DType::F32, data).unwrap()
}

fn cameras() -> Vec<Camera> {
    let mut out = vec![
        // Along an axis: two direction components are zero at the centre.
        Camera {
            azimuth: 0.0,
            elevation: 0.0,
            zoom: 1.1,
            orthographic: true,
            ..Camera::default()
        },
        // 45° in azimuth: rays through cell edges and corners.
        Camera {
            azimuth: 45.0,
            elevation: 0.0,
            zoom: 1.2,
            ..Camera::default()
        },
    ];
    let mut state = 7u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..3 {
        out.push(Camera {
            azimuth: 360.0 * next(),
            elevation: 170.0 * next() - 85.0,
            zoom: 0.9 + next(),
            orthographic: i == 1,
            ..Camera::default()
        });
    }
    out
}

fn exact_scene(mode: Mode, tf: TransferFunction, iso: f64, skip: bool) -> Scene {
    Scene {
        integration: Integration::Exact,
        skip,
        ..common::scene(mode, tf, 0.5, iso, mode == Mode::Iso)
    }
}

/// Per pixel, whether its four neighbours see the volume too: a ray at the
/// silhouette grazes the box, where f32 and f64 clip it differently
/// (measured: 5.5e-5 apart in MinIP for sampling and exact alike).
fn interior(expected: &[[f64; 4]]) -> Vec<bool> {
    let (w, h) = (SIZE.0 as usize, SIZE.1 as usize);
    let lit = |x: usize, y: usize| expected[y * w + x][3] > 0.0;
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            x > 0
                && y > 0
                && x + 1 < w
                && y + 1 < h
                && lit(x, y)
                && lit(x - 1, y)
                && lit(x + 1, y)
                && lit(x, y - 1)
                && lit(x, y + 1)
        })
        .collect()
}

/// The largest difference between `frame` and `expected` over the pixels
/// `keep` selects, and where.
fn max_diff(frame: &Frame, expected: &[[f64; 4]], keep: impl Fn(usize) -> bool) -> (f64, usize) {
    (0..expected.len())
        .filter(|&i| keep(i))
        .map(|i| {
            let d = (0..4)
                .map(|c| (frame.pixels[i][c] as f64 - expected[i][c]).abs())
                .fold(0.0, f64::max);
            (d, i)
        })
        .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
}

/// The largest difference from the oracle over the cameras, inside the
/// silhouette and on it, and how many pixels saw the volume.
fn error(volume: &Volume, format: TexelFormat, scene: &Scene) -> ([f64; 2], usize) {
    let (gpu, log) = common::gpu();
    let rv = ReferenceVolume::new(volume, format);
    let (mut worst, mut lit) = ([0.0f64; 2], 0);
    for camera in cameras() {
        let frame = common::render(&gpu, volume, format, scene, &camera, SIZE);
        let expected = reference::render(&rv, scene, &camera, SIZE.0, SIZE.1);
        let inside = interior(&expected);
        for (edge, part) in [false, true].into_iter().enumerate() {
            let (err, at) = max_diff(&frame, &expected, |i| inside[i] != part);
            if err > worst[edge] {
                eprintln!(
                    "  edge={part} at {at}: gpu {:?} f64 {:?}",
                    frame.pixels[at], expected[at]
                );
                worst[edge] = err;
            }
        }
        lit += inside.iter().filter(|&&i| i).count();
    }
    drop(gpu);
    common::assert_clean(&log);
    (worst, lit)
}

fn assert_exact(volume: &Volume, mode: Mode, tf: TransferFunction, iso: f64, tolerance: f64) {
    for format in [TexelFormat::R32F, TexelFormat::R16] {
        for skip in [false, true] {
            let scene = exact_scene(mode, tf.clone(), iso, skip);
            let ([inner, edge], lit) = error(volume, format, &scene);
            eprintln!("{mode:?} {format:?} skip={skip}: max error {inner:.2e} inside, {edge:.2e} at the silhouette");
            assert!(
                inner <= tolerance,
                "{mode:?} {format:?} skip={skip}: {inner:.2e} > {tolerance:.0e}"
            );
            assert!(
                edge <= SILHOUETTE,
                "{mode:?} {format:?} skip={skip}: {edge:.2e} at the silhouette"
            );
            let pixels = (SIZE.0 * SIZE.1) as usize * cameras().len();
            assert!(
                lit * 8 > pixels,
                "only {lit} of {pixels} pixels saw the volume inside"
            );
        }
    }
}

/// At the silhouette: |∇f| ≤ 1 per voxel times a clipping difference of
/// ~|eye|·2⁻²⁴·(1/sin of the grazing angle), a few 1e-5 voxels.
const SILHOUETTE: f64 = 2e-4;

// Tolerances: values in [0, 1]; a cell's cubic has coefficients up to a few
// units (corner differences × voxels per world unit ≤ 1.43 cubed), summed or
// compared over ≤ 35 cells per ray in f32 (2^-24 ≈ 6e-8 each): ≤ 1e-5.

#[test]
fn exact_mip_and_minip_are_the_true_extremes() {
    let v = random_field();
    assert_exact(&v, Mode::Mip, TransferFunction::gray(0.0, 1.0), 0.5, 1e-5);
    assert_exact(&v, Mode::Minip, TransferFunction::gray(0.0, 1.0), 0.5, 1e-5);
}

#[test]
fn exact_average_is_the_line_integral() {
    let v = random_field();
    assert_exact(
        &v,
        Mode::Average,
        TransferFunction::gray(0.2, 0.8),
        0.5,
        1e-5,
    );
}

#[test]
fn exact_distance_is_the_first_root() {
    // A sphere's signed distance: a ray that hits crosses σ = 0 steeply
    // except within a pixel of the silhouette. Distances in world units
    // over a table of 40: 1e-5 of it is 4e-4 world units.
    let v = Phantom::Sphere.generate(24).unwrap();
    assert_exact(
        &v,
        Mode::Distance,
        TransferFunction::gray(0.0, 40.0),
        0.0,
        1e-5,
    );
}

#[test]
fn exact_iso_hits_and_shades_where_f64_does() {
    let v = Phantom::MarschnerLobb.generate(21).unwrap();
    assert_exact(&v, Mode::Iso, TransferFunction::gray(0.0, 1.0), 0.5, 5e-5);
}

/// An exact image has no step: two steps 16× apart give the same bits.
/// Nor does skipping change a bit: a jump lands on the brick face the cell
/// walk would have reached (the same integer plane, the same arithmetic),
/// and the cells it passes add nothing (all-zero corners for the mean, a
/// brick max ≤ the running max for MIP, a range short of σ for iso).
#[test]
fn exact_images_depend_on_neither_step_nor_skipping() {
    let (gpu, log) = common::gpu();
    let head = Phantom::Head.generate(64).unwrap();
    let camera = &cameras()[2];
    let format = TexelFormat::R32F;
    let mut renderer = voxray::render::Renderer::new(&gpu, &head, Some(format)).unwrap();
    for mode in [Mode::Mip, Mode::Minip, Mode::Average, Mode::Iso] {
        let (lo, hi) = (-1000.0, 1500.0);
        let mut scene = exact_scene(mode, TransferFunction::gray(lo, hi), 300.0, true);
        if mode == Mode::Minip {
            // Inside the skull, where the minimum is not the air's.
            let e = head.extent();
            scene.crop = Some([e.map(|x| 0.35 * x), e.map(|x| 0.65 * x)]);
        }
        let (skipped, stats) = renderer.render(&scene, camera, SIZE.0, SIZE.1).unwrap();
        assert!(stats.bricks_skipped > 0, "{mode:?}: nothing skipped");
        // The corners come from the texel buffer: the texels once more, 4 bytes each.
        assert_eq!(stats.memory.voxel_buffer, 4 * 64 * 64 * 64, "{mode:?}");
        scene.step = 0.125;
        let (fine_step, _) = renderer.render(&scene, camera, SIZE.0, SIZE.1).unwrap();
        assert_eq!(
            skipped.pixels, fine_step.pixels,
            "{mode:?}: the step changed the image"
        );
        scene.skip = false;
        let (walked, _) = renderer.render(&scene, camera, SIZE.0, SIZE.1).unwrap();
        assert_eq!(
            skipped.pixels, walked.pixels,
            "{mode:?}: skipping changed the image"
        );
        let hit = walked.pixels.iter().filter(|p| p[3] > 0.0).count();
        let lit = walked.pixels.iter().filter(|p| p[0] > 0.05).count();
        assert!(
            hit >= 40 && lit * 4 > hit,
            "{mode:?}: {lit} of {hit} pixels show"
        );
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// Sampling converges to the exact image: its error falls as δ shrinks.
#[test]
fn sampling_converges_to_the_exact_image() {
    let (gpu, log) = common::gpu();
    let v = random_field();
    let camera = &cameras()[3];
    for mode in [Mode::Mip, Mode::Average] {
        let tf = TransferFunction::gray(0.0, 1.0);
        let exact = common::render(
            &gpu,
            &v,
            TexelFormat::R32F,
            &exact_scene(mode, tf.clone(), 0.5, false),
            camera,
            SIZE,
        );
        let reference: Vec<[f64; 4]> = exact.pixels.iter().map(|p| p.map(f64::from)).collect();
        let inside = interior(&reference);
        let errors: Vec<f64> = [1.0, 0.25, 0.0625]
            .iter()
            .map(|&step| {
                let scene = common::scene(mode, tf.clone(), step, 0.5, false);
                let sampled = common::render(&gpu, &v, TexelFormat::R32F, &scene, camera, SIZE);
                max_diff(&sampled, &reference, |i| inside[i]).0
            })
            .collect();
        eprintln!("{mode:?}: sampled − exact at δ 1, ¼, 1/16: {errors:?}");
        assert!(
            errors[0] > errors[1] && errors[1] > errors[2],
            "{mode:?}: {errors:?}"
        );
        assert!(errors[2] < 0.2 * errors[0], "{mode:?}: {errors:?}");
    }
    drop(gpu);
    common::assert_clean(&log);
}

#[test]
fn exact_integration_refuses_what_has_samples() {
    let tf = TransferFunction::gray(0.0, 1.0);
    let composite = exact_scene(Mode::Composite, tf.clone(), 0.5, true);
    let err = composite.validate().unwrap_err().to_string();
    assert!(err.contains("not composite"), "{err}");
    let jitter = Scene {
        jitter: Some(1),
        ..exact_scene(Mode::Mip, tf, 0.5, true)
    };
    assert!(jitter
        .validate()
        .unwrap_err()
        .to_string()
        .contains("--jitter"));
    let out = common::scratch_in("integration", "step.png");
    let run = common::voxray(&[
        "render",
        "--phantom",
        "blob",
        "--phantom-size",
        "8",
        "--size",
        "4x4",
        "--mode",
        "mip",
        "--integration",
        "exact",
        "--step",
        "0.25",
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && err.contains("--step has no effect"),
        "{err}"
    );
    assert!(!out.exists());
}

/// A texture with more texels than one texel-buffer view spans (lavapipe's
/// maxTexelBufferElements is 2²⁷ = 134,217,728: 520×520×497 is 134.4 M) is
/// read through the texture instead of the voxel buffer, and is exact the same.
#[test]
fn a_texture_too_large_for_a_buffer_is_read_as_a_texture() {
    let dims = [520u32, 520, 497];
    let data = (0..dims[2])
        .flat_map(|z| {
            (0..dims[1]).flat_map(move |y| {
                (0..dims[0]).map(move |x| ((7 * x + 13 * y + 5 * z) % 17) as f32)
            })
        })
        .collect();
    let v = Volume::new(dims, [1.0; 3], DType::F32, data).unwrap();
    let (gpu, log) = common::gpu();
    let texels = dims.iter().map(|&d| d as u64).product::<u64>();
    if texels <= gpu.limits().max_texel_buffer_elements {
        // A GPU may view it whole (the tests pin lavapipe, which does not).
        eprintln!("skipping: this device's texel buffers span {texels} texels");
        return;
    }
    let camera = &cameras()[2];
    let size = (12, 10);
    let rv = ReferenceVolume::new(&v, TexelFormat::R32F);
    let mut renderer = voxray::render::Renderer::new(&gpu, &v, Some(TexelFormat::R32F)).unwrap();
    for mode in [Mode::Mip, Mode::Average] {
        let scene = exact_scene(mode, TransferFunction::gray(0.0, 16.0), 0.5, false);
        let (frame, stats) = renderer.render(&scene, camera, size.0, size.1).unwrap();
        assert_eq!(stats.memory.voxel_buffer, 0, "no second copy");
        let expected = reference::render(&rv, &scene, camera, size.0, size.1);
        let (err, at) = common::max_abs_diff(&frame, &expected);
        // f32 positions ~10³ voxels from the eye round by ~10³·2⁻²⁴ ≈ 6e-5
        // voxel, and this field jumps by up to a whole table per voxel.
        assert!(err < 3e-4, "{mode:?}: {err:.2e} at {at}");
        eprintln!("{mode:?}: {err:.2e}");
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// `sweep --methods exact` is one point with no step, and against
/// `--reference cells` (the same exact image) it is error-free while
/// sampling's error falls with δ; `bench` times exact once, with no step.
#[test]
fn sweep_and_bench_time_exact_integration_once() {
    let csv = common::scratch_in("integration", "sweep.csv");
    let run = common::voxray(&[
        "sweep",
        "--phantom",
        "blob",
        "--phantom-size",
        "16",
        "--size",
        "24x24",
        "--mode",
        "mip",
        "--steps",
        "0.25,1",
        "--methods",
        "post,exact",
        "--reference",
        "cells",
        "--repeat",
        "1",
        "-q",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let rmse = |i: usize| rows[i][4].parse::<f64>().unwrap();
    assert_eq!(rows.len(), 3, "{text}");
    assert_eq!((rows[2][0], rows[2][1]), ("exact", ""), "{text}");
    assert_eq!(rmse(2), 0.0, "{text}");
    assert!(rmse(0) > 0.0 && rmse(0) < rmse(1), "{text}");

    let json = common::scratch_in("integration", "bench.json");
    let run = common::voxray(&[
        "bench",
        "--phantom",
        "blob",
        "--phantom-size",
        "16",
        "--size",
        "16x16",
        "--mode",
        "mip",
        "--integration",
        "exact",
        "--repeat",
        "1",
        "-q",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let rows: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2, "skip off and on");
    assert!(rows.iter().all(|r| r["step"].is_null()));
    let run = common::voxray(&[
        "bench",
        "--phantom",
        "blob",
        "--phantom-size",
        "16",
        "--mode",
        "mip",
        "--integration",
        "exact",
        "--steps",
        "0.5",
        "-q",
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && err.contains("--steps has no effect"),
        "{err}"
    );
}
