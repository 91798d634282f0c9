//! `--integration voxels`: the nearest-neighbour field, each voxel a box of
//! constant value, integrated in closed form (Siddon's DRR). Truths that
//! need no renderer on axis views (a ray through a column's centres spends
//! exactly one voxel in each box), and the f64 pieces of
//! `render::oracles::cells::boxes` on oblique rays.

mod common;

use voxray::render::reference::{self, ReferenceVolume};
use voxray::render::{Camera, Integration, Mode, Renderer, Scene, TexelFormat, TransferFunction};
use voxray::volume::{DType, Phantom, Volume};

/// Values in [0, 1) from a xorshift on an 11×9×13 grid with spacing
/// (1, 1, 1.3) (square pixels on a `view z`): neighbouring boxes differ, so
/// a ray in the wrong box shows.
fn boxes_field() -> Volume {
    let dims = [11u32, 9, 13];
    let mut x = 0x9e37_79b9_u32;
    let data = (0..dims.iter().product::<u32>())
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x >> 8) as f32 / (1u32 << 24) as f32
        })
        .collect();
    Volume::new(dims, [1.0, 1.0, 1.3], DType::F32, data).unwrap()
}

/// Every mode voxels integrates.
const MODES: [Mode; 5] = [
    Mode::Mip,
    Mode::Minip,
    Mode::Average,
    Mode::Distance,
    Mode::Iso,
];

/// Distances in world units over [0, `depth`]; values over [`lo`, `hi`].
fn gray_for(mode: Mode, (lo, hi): (f64, f64), depth: f64) -> TransferFunction {
    if mode == Mode::Distance {
        TransferFunction::gray(0.0, depth)
    } else {
        TransferFunction::gray(lo, hi)
    }
}

fn voxels_scene(mode: Mode, tf: TransferFunction, iso: f64, skip: bool) -> Scene {
    Scene {
        integration: Integration::Voxels,
        skip,
        ..common::scene(mode, tf, 0.5, iso, false)
    }
}

/// The reduction of each (x, y) column along z, image row 0 at the top (+y).
fn columns(v: &Volume, f: impl Fn(Vec<f64>) -> f64) -> Vec<f64> {
    let [nx, ny, nz] = v.dims.map(|d| d as usize);
    let column = |x, y| (0..nz).map(|z| v.at(x, y, z) as f64).collect();
    (0..ny)
        .rev()
        .flat_map(|y| (0..nx).map(move |x| (x, y)))
        .map(|(x, y)| f(column(x, y)))
        .collect()
}

/// `view z`, one pixel per column: the ray spends one voxel of z in each
/// of the column's boxes, so MIP, MinIP and the mean are numpy's column
/// max, min and mean of the values (f32 sums of 13 terms: 1e-6), and the
/// distance to σ is k·Δz for the first box k from the top reaching it (exact in f32
/// up to the entry's rounding: 1e-5 of the table's span).
#[test]
fn axis_views_are_column_reductions() {
    let (gpu, log) = common::gpu();
    let v = boxes_field();
    let (nx, ny) = (v.dims[0], v.dims[1]);
    let depth = v.extent()[2];
    let sigma = 0.9;
    let first = |c: Vec<f64>| {
        // The camera looks down from +z: the column from its top.
        let k = c.iter().rev().position(|&x| x >= sigma);
        k.map_or(-1.0, |k| k as f64 * v.spacing[2] / depth)
    };
    let max = |c: Vec<f64>| c.into_iter().fold(f64::MIN, f64::max);
    let min = |c: Vec<f64>| c.into_iter().fold(f64::MAX, f64::min);
    let mean = |c: Vec<f64>| c.iter().sum::<f64>() / c.len() as f64;
    let cases: [(Mode, Vec<f64>, f64); 4] = [
        (Mode::Mip, columns(&v, max), 1e-6),
        (Mode::Minip, columns(&v, min), 1e-6),
        (Mode::Average, columns(&v, mean), 1e-6),
        (Mode::Distance, columns(&v, first), 1e-5),
    ];
    let hits = cases[3].1.iter().filter(|&&d| d >= 0.0).count();
    assert!(
        hits > 20 && hits < 99,
        "σ {sigma} splits the columns: {hits} of 99 hit"
    );
    for (mode, expected, tolerance) in cases {
        let tf = gray_for(mode, (0.0, 1.0), depth);
        for skip in [false, true] {
            let scene = voxels_scene(mode, tf.clone(), sigma, skip);
            let frame = common::render(
                &gpu,
                &v,
                TexelFormat::R32F,
                &scene,
                &common::view_z(),
                (nx, ny),
            );
            for (i, (p, e)) in frame.pixels.iter().zip(&expected).enumerate() {
                let (got, alpha) = (p[0] as f64, p[3]);
                let ok = if *e < 0.0 {
                    alpha == 0.0
                } else {
                    alpha == 1.0 && (got - e).abs() <= tolerance
                };
                assert!(ok, "{mode:?} skip={skip} pixel {i}: {p:?}, expected {e}");
            }
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// Oblique cameras, away from axes (where rays run inside box faces and f32
/// and f64 may pick either side).
fn cameras() -> [Camera; 3] {
    let at = |azimuth, elevation, orthographic| Camera {
        azimuth,
        elevation,
        zoom: 1.2,
        orthographic,
        ..Camera::default()
    };
    [
        at(23.7, 31.1, false),
        at(197.3, -48.9, true),
        at(301.9, 7.3, false),
    ]
}

/// A grazing ray's span is clipped differently by f32 and f64 (a few 1e-5
/// voxel, over a span of a voxel or less): its mean moves by up to 2e-4, as
/// tests/integration.rs bounds the trilinear cells' at the silhouette.
const SILHOUETTE: f64 = 2e-4;

/// Against the f64 pieces, per pixel: the mean to f32 rounding (≤ 40
/// terms, values < 1: 1e-5) but at the silhouette (`SILHOUETTE`), and MIP,
/// MinIP and the hits exactly, but on a ray passing within f32 rounding of
/// a box edge, where one of the two takes a sliver of a box the other does
/// not. Rays off by more than 1e-5 (shaded iso: 5e-5, its normal from f32
/// central differences as in tests/integration.rs): at most 0.1%
/// (measured: 0 of 2308–3207 rays per case, 1 of 2308 shaded).
#[test]
fn oblique_rays_match_the_f64_boxes() {
    let (gpu, log) = common::gpu();
    let v = boxes_field();
    let size = (48u32, 40u32);
    for format in [TexelFormat::R32F, TexelFormat::R16] {
        let rv = ReferenceVolume::new(&v, format);
        for mode in MODES {
            let tf = gray_for(mode, (0.0, 1.0), 20.0);
            let lit_too = if mode == Mode::Iso {
                &[(true, true)][..]
            } else {
                &[]
            };
            for &(skip, shading) in [(false, false), (true, false)].iter().chain(lit_too) {
                let scene = Scene {
                    shading,
                    ..voxels_scene(mode, tf.clone(), 0.85, skip)
                };
                let (mut off, mut lit) = (0, 0);
                for camera in cameras() {
                    let frame = common::render(&gpu, &v, format, &scene, &camera, size);
                    let expected = reference::render(&rv, &scene, &camera, size.0, size.1);
                    for (p, e) in frame.pixels.iter().zip(&expected) {
                        let d = (0..4)
                            .map(|c| (p[c] as f64 - e[c]).abs())
                            .fold(0.0, f64::max);
                        lit += usize::from(e[3] > 0.0 || p[3] > 0.0);
                        if mode == Mode::Average {
                            assert!(
                                d <= SILHOUETTE,
                                "{format:?} skip={skip}: mean off by {d:.2e}"
                            );
                        }
                        off += usize::from(d > if shading { 5e-5 } else { 1e-5 });
                    }
                }
                eprintln!(
                    "{mode:?} {format:?} skip={skip} shading={shading}: {off} of {lit} rays differ"
                );
                assert!(lit > 1500, "{mode:?}: only {lit} rays saw the volume");
                assert!(
                    off * 1000 <= lit,
                    "{mode:?} {format:?} skip={skip}: {off} of {lit} rays differ"
                );
            }
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// Skipping jumps whole bricks that cannot change the result (zeros for
/// the mean, bricks under the running max for MIP, over the running min
/// for MinIP, short of σ for distance and iso): the same boxes at the same
/// lengths, added in the same order, so the same bits, R32F and R16. And a
/// box model is not the trilinear one: their images differ (a box edge is
/// a step where the trilinear field ramps).
#[test]
fn skipping_changes_no_bit_and_boxes_are_not_cells() {
    let (gpu, log) = common::gpu();
    let head = Phantom::Head.generate(64).unwrap();
    let camera = cameras()[0];
    for format in [TexelFormat::R32F, TexelFormat::R16] {
        let mut renderer = Renderer::new(&gpu, &head, Some(format)).unwrap();
        for mode in MODES {
            let tf = gray_for(mode, (-1000.0, 1500.0), 300.0);
            let mut scene = voxels_scene(mode, tf, 300.0, true);
            if mode == Mode::Minip {
                // Inside the skull, where the minimum is not the air's.
                let e = head.extent();
                scene.crop = Some([e.map(|x| 0.35 * x), e.map(|x| 0.65 * x)]);
            }
            let (skipped, stats) = renderer.render(&scene, &camera, 48, 40).unwrap();
            assert!(
                stats.bricks_skipped > 0,
                "{mode:?} {format:?}: nothing skipped"
            );
            scene.skip = false;
            let (walked, _) = renderer.render(&scene, &camera, 48, 40).unwrap();
            assert_eq!(
                skipped.pixels, walked.pixels,
                "{mode:?} {format:?}: skipping changed the image"
            );
            let shown = walked
                .pixels
                .iter()
                .filter(|p| p[3] > 0.0 && p[0] > 0.02)
                .count();
            assert!(shown > 100, "{mode:?} {format:?}: {shown} pixels show");
            scene.integration = Integration::Exact;
            let (cells, _) = renderer.render(&scene, &camera, 48, 40).unwrap();
            let apart = common::max_frame_diff(&cells, &walked);
            assert!(
                apart > 1e-3,
                "{mode:?}: boxes and cells agree to {apart:.1e}"
            );
        }
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// What has samples is refused in one line, naming the integration.
#[test]
fn voxels_refuse_what_has_samples() {
    let refusals: [(&[&str], &str); 4] = [
        (
            &[],
            "--integration voxels is for mip, minip, average, distance and iso, not composite",
        ),
        (
            &["--mode", "mip", "--jitter", "1"],
            "--integration voxels takes no --jitter",
        ),
        (
            &["--mode", "mip", "--step", "0.5"],
            "--step has no effect here: --integration voxels has no step",
        ),
        (
            &["--mode", "iso", "--iso", "300", "--refine", "4"],
            "--integration voxels finds hits in closed form",
        ),
    ];
    let png = &common::scratch_in("voxels", "refused.png")
        .display()
        .to_string();
    let base = [
        "render",
        "--phantom",
        "head",
        "--phantom-size",
        "16",
        "--size",
        "8x8",
        "--integration",
        "voxels",
    ];
    for (extra, message) in refusals {
        let out = common::voxray(&[&base[..], extra, &["-o", png]].concat());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{extra:?} was accepted");
        assert!(err.contains(message), "{extra:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{extra:?}: {err}");
    }
    // bench and sweep on the same MIP scene: neither has a step to take.
    let mip = [
        "--phantom",
        "head",
        "--phantom-size",
        "16",
        "--mode",
        "mip",
        "--integration",
        "voxels",
    ];
    let out = common::voxray(&[&["bench"][..], &mip, &["--steps", "0.5"]].concat());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--integration voxels has no step"));
    let csv = common::scratch_in("voxels", "sweep.csv")
        .display()
        .to_string();
    let out = common::voxray(&[&["sweep"][..], &mip, &["-o", &csv]].concat());
    assert!(String::from_utf8_lossy(&out.stderr).contains("integrates another field"));
}

/// `--stats` `samples` counts the boxes a ray used: on a `view z`, every box
/// of the column for MIP, and for distance the boxes down to the first that
/// reaches σ (the walk's batch of four may step past it; those are not
/// counted). A ray may add one sliver of a box at a face of the volume,
/// where its f32 span ends a rounding past the plane (measured: MIP 99 for
/// 99 rays).
#[test]
fn samples_count_the_boxes_used() {
    let (gpu, log) = common::gpu();
    let v = boxes_field();
    let [nx, ny, nz] = v.dims;
    let sigma = 0.9;
    let used = columns(&v, |c| {
        let k = c.iter().rev().position(|&x| x >= sigma);
        k.map_or(c.len(), |k| k + 1) as f64
    });
    let mut renderer = Renderer::new(&gpu, &v, Some(TexelFormat::R32F)).unwrap();
    for (mode, expected) in [
        (Mode::Mip, u64::from(nx * ny * nz)),
        (Mode::Distance, used.iter().sum::<f64>() as u64),
    ] {
        let scene = voxels_scene(mode, TransferFunction::gray(0.0, 1.0), sigma, false);
        let (_, stats) = renderer.render(&scene, &common::view_z(), nx, ny).unwrap();
        let rays = u64::from(nx * ny);
        assert!(
            (expected..=expected + rays).contains(&stats.samples),
            "{mode:?}: {} boxes, {expected} in the columns",
            stats.samples
        );
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}
