//! Empty-space skipping never moves a sample: `skip on` and `skip off`
//! images agree within 1e-6 per channel in every mode, on phantoms and on
//! the real volumes, for every brick size; and skipping takes fewer samples.

mod common;

use std::path::Path;

use voxray::render::bricks::RangeMax;
use voxray::render::{Brick, Camera, Mode, Renderer, TransferFunction};
use voxray::volume::{Phantom, ReadOptions, Volume};

/// Renders every mode with skipping on and off; returns (samples on, samples off) summed.
fn compare(volume: &Volume, brick: Brick, size: u32) -> (u64, u64) {
    let (gpu, log) = common::gpu();
    let mut renderer = Renderer::new(&gpu, volume, None).unwrap();
    let (lo, hi) = volume.value_range();
    let camera = Camera {
        azimuth: 35.0,
        elevation: 25.0,
        zoom: 1.4,
        ..Camera::default()
    };
    let mut totals = (0, 0);
    for mode in Mode::ALL {
        let mut scene = common::scene(
            mode,
            common::tf_for(mode, volume, 0.6),
            0.5,
            lo + 0.6 * (hi - lo),
            true,
        );
        scene.brick = brick;
        scene.skip = false;
        let (off, off_stats) = renderer.render(&scene, &camera, size, size).unwrap();
        scene.skip = true;
        let (on, on_stats) = renderer.render(&scene, &camera, size, size).unwrap();
        let worst = common::max_frame_diff(&off, &on);
        assert!(
            worst <= 1e-6,
            "{mode:?} brick {brick:?}: skip changes the image by {worst}"
        );
        assert!(
            on_stats.samples <= off_stats.samples,
            "{mode:?}: skipping took more samples"
        );
        assert!(on_stats.bricks_visited > 0 && off_stats.bricks_visited == 0);
        totals.0 += on_stats.samples;
        totals.1 += off_stats.samples;
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
    totals
}

#[test]
fn skipping_is_exact_on_phantoms_for_every_brick_size() {
    for (phantom, n) in [
        (Phantom::Head, 64),
        (Phantom::Sphere, 40),
        (Phantom::MarschnerLobb, 41),
    ] {
        let volume = phantom.generate(n).unwrap();
        for brick in [4, 8, 16] {
            let (on, off) = compare(&volume, Brick::Cubic(brick), 40);
            assert!(
                on < off,
                "{} brick {brick}: no samples saved",
                phantom.name()
            );
        }
    }
}

#[test]
fn skipping_is_exact_on_real_volumes() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if !dir.is_dir() {
        eprintln!("skipping: {} is absent", dir.display());
        return;
    }
    let lung = Volume::read(
        &dir.join("ct_lung1_pyradiomics/lung1_image.nrrd"),
        &ReadOptions::default(),
    )
    .unwrap();
    let (on, off) = compare(&lung, Brick::Cubic(8), 48);
    assert!(
        on * 2 < off,
        "the chest CT should skip most samples: {on} of {off}"
    );
    let heart = voxray::volume::RawLayout {
        dims: [32, 32, 12],
        dtype: voxray::volume::DType::F32,
        spacing: [1.0, 1.0, 4.0],
        header_bytes: 0,
        big_endian: false,
        components: 1,
    };
    let heart = Volume::read(
        &dir.join("ct_heart_tiny_mayavi/ct_heart_tiny_mayavi.raw"),
        &ReadOptions {
            layout: Some(heart),
            ..Default::default()
        },
    )
    .unwrap();
    compare(&heart, Brick::Cubic(4), 32);
    compare(&heart, Brick::Voxels([3, 5, 2]), 32);
}

/// On an anisotropic grid (the head phantom with slices three voxels apart)
/// bricks near cubic in world units (8×8×3) are exact like voxel cubes
/// (8×8×8) and odd explicit shapes, and take fewer samples: a voxel cube is
/// 24 units deep here, so every brick grazing the skull holds a deep slab.
#[test]
fn world_cubic_bricks_are_exact_and_tighter_on_anisotropic_grids() {
    let head = Phantom::Head.generate(48).unwrap();
    let volume = Volume::new(head.dims, [1.0, 1.0, 3.0], head.dtype, head.data).unwrap();
    assert_eq!(Brick::Cubic(8).edges(volume.spacing), [8, 8, 3]);
    let (cubic, off) = compare(&volume, Brick::Cubic(8), 40);
    let (voxel_cube, _) = compare(&volume, Brick::Voxels([8, 8, 8]), 40);
    compare(&volume, Brick::Voxels([5, 1, 7]), 40);
    assert!(
        (cubic as f64) < 0.9 * voxel_cube as f64 && voxel_cube < off,
        "samples: world-cubic {cubic}, voxel cubes {voxel_cube}, unskipped {off}"
    );
}

/// Skipping MIP and MinIP take a ray's bricks by bound, highest (lowest)
/// first, and stop once none left can change the running value. Along a
/// ramp rising with z, seen from −z (values rising away from the eye), the
/// last of 8 bricks holds the maximum: taken first, it leaves every other
/// brick out, so a MIP ray takes about 1/8 of its samples (measured 0.117;
/// front to back it would take them all: each brick raises the maximum).
/// MinIP, seen from +z, finds its minimum in the farthest brick the same way
/// (0.133). Either way 7 bricks of 8 are left out.
#[test]
fn mip_takes_the_brick_with_the_highest_bound_first() {
    use voxray::render::ViewAxis;
    let n = 64u32;
    let data: Vec<f32> = (0..n * n * n).map(|i| (i / (n * n)) as f32).collect();
    let volume = Volume::new([n; 3], [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    let (gpu, log) = common::gpu();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    for (mode, view) in [(Mode::Mip, ViewAxis::NegZ), (Mode::Minip, ViewAxis::Z)] {
        let camera = Camera {
            view: Some(view),
            ..Camera::default()
        };
        let mut scene = common::scene(mode, TransferFunction::gray(0.0, 63.0), 0.5, 0.0, false);
        scene.skip = false;
        let (off, off_stats) = renderer.render(&scene, &camera, n, n).unwrap();
        scene.skip = true;
        let (on, on_stats) = renderer.render(&scene, &camera, n, n).unwrap();
        assert!(common::max_frame_diff(&off, &on) <= 1e-6, "{mode:?}");
        let share = on_stats.samples as f64 / off_stats.samples as f64;
        assert!(share < 0.2, "{mode:?}: {share} of the samples taken");
        assert_eq!(
            on_stats.bricks_skipped,
            7 * (n * n) as u64,
            "{mode:?}: 7 of 8 left out"
        );
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// On noise no sample reaches its brick's maximum, so every brick a MIP ray
/// crosses stays a candidate: more than the two passes by bound hold (8
/// each), so a third walk takes the rest in walk order: more brick steps than
/// two walks of the mean's and fewer than three (measured 2.71×; passes by
/// bound alone would walk once per 8 candidates), and the same image as
/// without skipping.
#[test]
fn mip_on_noise_walks_in_passes_and_stays_exact() {
    let n = 64u32;
    let data: Vec<f32> = (0..n * n * n)
        .map(|i| (i.wrapping_mul(2654435761) >> 8) as f32 / 16777216.0)
        .collect();
    let volume = Volume::new([n; 3], [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    compare(&volume, Brick::Cubic(4), 40);
    let (gpu, log) = common::gpu();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    let camera = Camera {
        azimuth: 35.0,
        elevation: 25.0,
        zoom: 1.4,
        ..Camera::default()
    };
    let mut visited = Vec::new();
    for mode in [Mode::Average, Mode::Mip] {
        let mut scene = common::scene(mode, TransferFunction::gray(0.0, 1.0), 0.5, 0.0, false);
        scene.brick = Brick::Cubic(4);
        scene.skip = true;
        let (_, stats) = renderer.render(&scene, &camera, 40, 40).unwrap();
        visited.push(stats.bricks_visited as f64);
    }
    // Two walks by bound and one in walk order in pieces (a step repeated at
    // each resume): over the image, under 3 of the mean's (long rays alone
    // reach ~3.1).
    assert!(
        visited[1] > 2.0 * visited[0] && visited[1] < 3.0 * visited[0],
        "MIP walked {} brick steps, the mean {}: not two passes by bound and one in walk order",
        visited[1],
        visited[0]
    );
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// The sparse table answers every range like a scan would.
#[test]
fn range_max_matches_a_scan() {
    let values: Vec<f64> = (0..300).map(|i| ((i * 37 % 101) as f64).sin()).collect();
    let table = RangeMax::new(values.clone());
    for lo in (0..300).step_by(7) {
        for hi in (lo..300).step_by(5) {
            let scan = values[lo..=hi].iter().copied().fold(f64::MIN, f64::max);
            assert_eq!(table.max(lo, hi), scan, "{lo}..={hi}");
        }
    }
}

/// Empty bricks are jumped a cube at a time (each brick knows its L∞
/// distance to the nearest useful one), not walked one by one: along z
/// through 128³ voxels in 8³ bricks a brick-by-brick walk takes 16 steps per
/// ray; with a small blob at the centre most columns are far from it, and
/// the walk takes under 4 steps per ray on average (measured 3.66). The
/// image still matches the unskipped one.
#[test]
fn empty_space_is_jumped_a_cube_at_a_time() {
    let n = 128u32;
    let data: Vec<f32> = (0..n * n * n)
        .map(|i| {
            let p = [i % n, (i / n) % n, i / (n * n)].map(|c| c as f32 + 0.5 - n as f32 / 2.0);
            f32::from(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] < 25.0)
        })
        .collect();
    let volume = Volume::new([n; 3], [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    let (gpu, log) = common::gpu();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    let mut scene = common::scene(
        Mode::Composite,
        common::tf_for(Mode::Composite, &volume, 0.6),
        0.5,
        0.5,
        false,
    );
    scene.skip = false;
    let (off, _) = renderer.render(&scene, &common::view_z(), n, n).unwrap();
    scene.skip = true;
    let (on, stats) = renderer.render(&scene, &common::view_z(), n, n).unwrap();
    assert!(common::max_frame_diff(&off, &on) <= 1e-6);
    let rays = (n * n) as f64;
    let steps_per_ray = stats.bricks_visited as f64 / rays;
    assert!(
        steps_per_ray < 4.0,
        "{steps_per_ray} brick steps per ray (16 without jumps)"
    );
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// With skipping, gradients are computed only in the blocks the scene's
/// useful bricks touch (its samples read no others). A renderer that skips
/// from its first frame gives the image of one that computed every block
/// (skip off), and a second scene showing more material adds the blocks it
/// needs: again the image of the full texture.
#[test]
fn gradients_are_computed_only_where_useful_bricks_are() {
    let volume = Phantom::Head.generate(64).unwrap();
    let (lo, hi) = volume.value_range();
    let ramp = |from: f64| {
        TransferFunction::from_json(&format!(
            r#"{{"points": [{{"value": {lo}, "rgba": [0, 0, 0, 0]}},
                           {{"value": {}, "rgba": [0.9, 0.7, 0.3, 0]}},
                           {{"value": {hi}, "rgba": [1, 1, 1, 0.6]}}]}}"#,
            lo + from * (hi - lo)
        ))
        .unwrap()
    };
    let camera = Camera {
        azimuth: 35.0,
        elevation: 25.0,
        ..Camera::default()
    };
    let (gpu, log) = common::gpu();
    let mut partial = Renderer::new(&gpu, &volume, None).unwrap();
    let mut full = Renderer::new(&gpu, &volume, None).unwrap();
    let mut coverage = Vec::new();
    for from in [0.8, 0.3] {
        let mut scene = common::scene(Mode::Composite, ramp(from), 0.5, 0.0, true);
        let (on, on_stats) = partial.render(&scene, &camera, 48, 48).unwrap();
        scene.skip = false;
        let (off, off_stats) = full.render(&scene, &camera, 48, 48).unwrap();
        assert_eq!(off_stats.gradient_coverage, 1.0);
        let worst = common::max_frame_diff(&off, &on);
        assert!(
            worst <= 1e-6,
            "from {from}: partial gradients change the image by {worst}"
        );
        coverage.push(on_stats.gradient_coverage);
    }
    // Measured 0.35 of the blocks for the skull alone, 0.65 once the brain shows too.
    assert!(coverage[0] > 0.0 && coverage[0] < 0.5, "{coverage:?}");
    assert!(
        coverage[1] > coverage[0] && coverage[1] < 1.0,
        "{coverage:?}"
    );
    drop((partial, full));
    drop(gpu);
    common::assert_clean(&log);
}

/// A ray through more runs of useful bricks than the march gathers at once
/// (MAX_RUNS = 8, shaders/include/runs.glsl) takes them in batches, never sampling the empty bricks
/// between them: their gradient blocks are never computed (zero), and zero
/// is opaque under this TF, so a sample there would show. Seen along x, 20
/// slabs of value 0.5 (faint), 8 voxels thick, 16 voxels of 1.0 (clear)
/// apart, 4-voxel bricks: two blocks of each gap lie beyond every useful
/// brick's reach; the image equals the one with every gradient.
#[test]
fn rays_through_many_runs_sample_only_useful_bricks() {
    let dims = [480u32, 8, 8];
    let data: Vec<f32> = (0..dims.iter().product::<u32>())
        .map(|i| if i % 480 % 24 < 8 { 0.5 } else { 1.0 })
        .collect();
    let volume = Volume::new(dims, [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    let tf = TransferFunction::from_json(
        r#"{"points": [{"value": 0, "rgba": [1, 0, 0, 0.5]}, {"value": 0.25, "rgba": [0, 0, 0, 0]},
                       {"value": 0.5, "rgba": [0.2, 0.8, 0.4, 0.005]}, {"value": 0.75, "rgba": [0, 0, 0, 0]},
                       {"value": 1, "rgba": [0, 0, 0, 0]}]}"#,
    )
    .unwrap();
    let camera = Camera {
        view: Some(voxray::render::ViewAxis::X),
        ..Camera::default()
    };
    let (gpu, log) = common::gpu();
    let mut scene = common::scene(Mode::Composite, tf, 0.5, 0.0, true);
    scene.brick = Brick::Cubic(4);
    let mut partial = Renderer::new(&gpu, &volume, None).unwrap();
    let (on, on_stats) = partial.render(&scene, &camera, 16, 16).unwrap();
    scene.skip = false;
    let mut full = Renderer::new(&gpu, &volume, None).unwrap();
    let (off, _) = full.render(&scene, &camera, 16, 16).unwrap();
    assert!(
        on_stats.gradient_coverage < 1.0,
        "{}",
        on_stats.gradient_coverage
    );
    // 20 runs of useful bricks along each ray: more than one batch.
    assert!(on_stats.bricks_skipped > 0);
    let worst = common::max_frame_diff(&off, &on);
    assert!(worst <= 1e-6, "many runs change the image by {worst}");
    assert!(
        on.pixel(8, 8)[3] > 0.2,
        "the slabs show: {:?}",
        on.pixel(8, 8)
    );
    drop((partial, full));
    drop(gpu);
    common::assert_clean(&log);
}

/// A shaded, skipping scene whose TF shows nothing makes the gradient
/// texture (cleared, laid out) and fills no block; the next scene fills the
/// blocks it needs, validation-clean, as a renderer with every block.
#[test]
fn an_empty_scene_then_a_visible_one() {
    let volume = Phantom::Head.generate(32).unwrap();
    let (lo, hi) = volume.value_range();
    let nothing = TransferFunction::from_json(&format!(
        r#"{{"points": [{{"value": {lo}, "rgba": [0, 0, 0, 0]}}, {{"value": {hi}, "rgba": [1, 1, 1, 0]}}]}}"#
    ))
    .unwrap();
    let camera = Camera::default();
    let (gpu, log) = common::gpu();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    let (empty, stats) = renderer
        .render(
            &common::scene(Mode::Composite, nothing, 0.5, 0.0, true),
            &camera,
            24,
            24,
        )
        .unwrap();
    assert_eq!(stats.gradient_coverage, 0.0);
    assert!(empty.pixels.iter().all(|p| p[3] == 0.0));
    let mut scene = common::scene(
        Mode::Composite,
        common::tf_for(Mode::Composite, &volume, 0.6),
        0.5,
        0.0,
        true,
    );
    let (on, on_stats) = renderer.render(&scene, &camera, 24, 24).unwrap();
    assert!(on_stats.gradient_coverage > 0.0);
    scene.skip = false;
    let mut full = Renderer::new(&gpu, &volume, None).unwrap();
    let (off, _) = full.render(&scene, &camera, 24, 24).unwrap();
    let worst = common::max_frame_diff(&off, &on);
    assert!(worst <= 1e-6, "{worst}");
    drop((renderer, full));
    drop(gpu);
    common::assert_clean(&log);
}

/// A TF that rises from the volume's minimum (the soft ramp over a zero
/// background): bricks of exact zeros away from the data are still skipped
/// — their samples are exactly 0, exactly transparent — where the margin
/// every other range gets would keep them all. Skip on = off, shaded or not,
/// with a fraction of the samples. Two TFs under which zero is not clear
/// (opaque at the domain's start; a domain starting below the data, so that
/// zero maps inside the ramp) keep the background, and match too.
#[test]
fn a_ramp_from_the_minimum_still_skips_the_background() {
    let n = 64u32;
    let data: Vec<f32> = (0..n * n * n)
        .map(|i| {
            let p = [i % n, (i / n) % n, i / (n * n)].map(|c| c as f32 - 32.0);
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            if r < 10.0 {
                1.0 - r / 20.0
            } else {
                0.0
            }
        })
        .collect();
    let volume = Volume::new([n; 3], [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    let tf = |json: &str| TransferFunction::from_json(json).unwrap();
    let ramp = tf(
        r#"{"points": [{"value": 0, "rgba": [0, 0, 0, 0]}, {"value": 1, "rgba": [1, 0.8, 0.6, 0.2]}]}"#,
    );
    let fog = tf(
        r#"{"points": [{"value": 0, "rgba": [0.2, 0.2, 0.9, 0.01]}, {"value": 1, "rgba": [1, 0.8, 0.6, 0.2]}]}"#,
    );
    let below = tf(
        r#"{"points": [{"value": -1, "rgba": [0, 0, 0, 0]}, {"value": 1, "rgba": [1, 0.8, 0.6, 0.2]}]}"#,
    );
    let (gpu, log) = common::gpu();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    let camera = Camera {
        azimuth: 30.0,
        elevation: 20.0,
        ..Camera::default()
    };
    for (name, tf, skips) in [
        ("ramp", ramp, true),
        ("fog", fog, false),
        ("below", below, false),
    ] {
        for shading in [false, true] {
            let mut scene = common::scene(Mode::Composite, tf.clone(), 0.5, 0.0, shading);
            scene.brick = Brick::Cubic(4);
            let (on, on_stats) = renderer.render(&scene, &camera, 40, 40).unwrap();
            scene.skip = false;
            let (off, off_stats) = renderer.render(&scene, &camera, 40, 40).unwrap();
            let worst = common::max_frame_diff(&off, &on);
            assert!(worst <= 1e-6, "{name}, shading {shading}: {worst}");
            assert!(
                on.pixels.iter().any(|p| p[3] > 0.05),
                "{name}: the ball shows"
            );
            // The ball fills 4/3·π·10³ / 64³ = 1.6% of the box; its bricks and
            // their neighbours 8³ of the 16³ four-voxel bricks.
            let fraction = on_stats.samples as f64 / off_stats.samples as f64;
            assert_eq!(
                fraction < 0.5,
                skips,
                "{name}, shading {shading}: {fraction}"
            );
        }
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// `--skip auto` walks the brick map for MIP and MinIP from 2^20 voxels on
/// (below, a ray crosses too few bricks to repay the walk), for the mean
/// there too where a quarter of the voxels or more lie at the minimum (the
/// head's air; the Marschner–Lobb field almost none), always for composite:
/// 101³ voxels lie just below the threshold, 102³ just above.
#[test]
fn skip_auto_follows_the_mode_and_the_volume() {
    for (mode, phantom, side, skips) in [
        ("mip", "blob", "101", false),
        ("mip", "blob", "102", true),
        ("minip", "blob", "101", false),
        ("minip", "blob", "102", true),
        ("average", "head", "101", false),
        ("average", "head", "102", true),
        ("average", "marschner-lobb", "102", false),
        ("composite", "blob", "8", true),
    ] {
        let stats = common::phantom_stats("skip_auto", phantom, side, &["--mode", mode]);
        assert_eq!(stats["skip"], skips, "{mode} of the {phantom} at {side}³");
    }
}
