//! A volume rendered in pieces (`--device-memory`, render::bricked) is the
//! single-volume render, bit for bit: every mode, shaded too, for 2 to 27
//! pieces, outside and inside the volume, with the options pieces take, on
//! phantoms and a shared CT. The claim is exact equality, not a tolerance:
//! every sample lands on the same texels with the same weights (march.comp's
//! `in_piece`), and each ray adds its samples in the same order.

mod common;

use std::path::Path;

use voxray::render::{
    bricked, Brick, Camera, Classification, Compositing, Frame, Gradients, Integration, Mode,
    Renderer, Sampling, Scene, Shadows, TexelFormat, TransferFunction,
};
use voxray::volume::{Phantom, ReadOptions, Volume};

fn scene_for(mode: Mode, volume: &Volume) -> Scene {
    let (lo, hi) = volume.value_range();
    let mut scene = common::scene(
        mode,
        common::tf_for(mode, volume, 0.9),
        0.5,
        lo + 0.6 * (hi - lo),
        true,
    );
    scene.brick = Brick::Cubic(4);
    scene
}

fn orbit() -> Camera {
    Camera {
        azimuth: 35.0,
        elevation: 25.0,
        zoom: 1.4,
        ..Camera::default()
    }
}

/// Texels of `sides` (x, y, z) at the bytes `scene` keeps per texel: R32F
/// values, and RGBA16F gradients when it reads a gradient texture.
fn budget(scene: &Scene, sides: [u64; 3]) -> u64 {
    let texel = if scene.needs_gradient_texture() {
        12
    } else {
        4
    };
    sides.iter().product::<u64>() * texel
}

/// The first pixel and channel where two frames differ in any bit.
fn first_difference(a: &Frame, b: &Frame) -> Option<(usize, f32, f32)> {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .enumerate()
        .find_map(|(i, (p, q))| {
            (0..4)
                .find(|&c| p[c].to_bits() != q[c].to_bits())
                .map(|c| (i, p[c], q[c]))
        })
}

struct Compared {
    pieces: usize,
    /// Samples whole and in pieces.
    samples: [u64; 2],
}

/// Renders `scene` whole and in pieces of `budget` bytes and asserts the
/// two images equal bit for bit.
fn compare(volume: &Volume, scene: &Scene, camera: &Camera, budget: u64, what: &str) -> Compared {
    let (gpu, log) = common::gpu();
    let size = (48, 40);
    let (whole, stats) = Renderer::new(&gpu, volume, None)
        .unwrap()
        .render(scene, camera, size.0, size.1)
        .unwrap();
    let (pieces, done) =
        bricked::render(&gpu, (volume, None), budget, (scene, camera), size).unwrap();
    common::assert_clean(&log);
    assert!(
        whole.pixels.iter().any(|p| p[0] > 0.0),
        "{what}: a blank image proves nothing"
    );
    if let Some((i, a, b)) = first_difference(&whole, &pieces) {
        panic!(
            "{what}, {} pieces: pixel {i} is {a} whole, {b} in pieces (worst {})",
            done.pieces,
            common::max_frame_diff(&whole, &pieces)
        );
    }
    Compared {
        pieces: done.pieces,
        samples: [stats.samples, done.stats.samples],
    }
}

#[test]
fn pieces_render_the_whole_volume_in_every_mode() {
    let volume = Phantom::Head.generate(40).unwrap();
    for mode in Mode::ALL {
        let scene = scene_for(mode, &volume);
        let c = compare(
            &volume,
            &scene,
            &orbit(),
            budget(&scene, [32; 3]),
            mode.name(),
        );
        assert_eq!(c.pieces, 8, "{mode:?}");
        // Each sample belongs to one piece. (MIP and MinIP take bricks
        // highest bound first within each piece, not over the whole ray:
        // the same extremum from more samples.)
        if !matches!(mode, Mode::Mip | Mode::Minip) {
            assert_eq!(c.samples[0], c.samples[1], "{mode:?}");
        }
    }
}

/// 40³ splits into 2, 4 and 8 pieces of 32-texel sides; 48³ into 3, 9 and
/// 27. Orthographic, perspective from outside, and from inside the volume
/// (rays start in the middle piece: the order follows each ray both ways).
#[test]
fn two_to_twenty_seven_pieces_from_any_eye() {
    let inside = Camera {
        position: Some([21.0, 17.0, 23.0]),
        focal: Some([40.0, 48.0, 0.0]),
        ..Camera::default()
    };
    let ortho = Camera {
        orthographic: true,
        ..orbit()
    };
    let mut counts = Vec::new();
    for n in [40, 48] {
        let volume = Phantom::Head.generate(n).unwrap();
        for (mode, camera) in [
            (Mode::Composite, &orbit()),
            (Mode::Iso, &ortho),
            (Mode::Average, &inside),
            (Mode::Composite, &inside),
        ] {
            let scene = scene_for(mode, &volume);
            let n = n as u64;
            for sides in [[32, n, n], [32, 32, n], [32, 32, 32]] {
                let what = format!("{mode:?} {sides:?}");
                counts.push(compare(&volume, &scene, camera, budget(&scene, sides), &what).pieces);
            }
        }
    }
    for expected in [2, 3, 4, 8, 9, 27] {
        assert!(
            counts.contains(&expected),
            "{expected} pieces untested: {counts:?}"
        );
    }
}

/// What pieces take beside the defaults: skipping asked off (pieces walk
/// anyway: the same image), jitter, a crop, a slab, gradient opacity,
/// gradients on the fly or in RGBA32F, R16 texels, early termination, an
/// anisotropic grid with explicit bricks.
#[test]
fn pieces_take_the_options_that_change_samples() {
    let volume = Phantom::Head.generate(40).unwrap();
    let base = scene_for(Mode::Composite, &volume);
    let variants: Vec<(&str, Scene)> = vec![
        (
            "skip off",
            Scene {
                skip: false,
                ..base.clone()
            },
        ),
        (
            "jitter",
            Scene {
                jitter: Some(7),
                ..base.clone()
            },
        ),
        (
            "crop",
            Scene {
                crop: Some([[5.0, 3.0, 8.0], [33.0, 30.0, 36.0]]),
                ..base.clone()
            },
        ),
        (
            "slab",
            Scene {
                slab: Some(12.0),
                ..scene_for(Mode::Mip, &volume)
            },
        ),
        (
            "gradient opacity",
            Scene {
                gradient_opacity: Some([0.0, 0.05]),
                ..base.clone()
            },
        ),
        (
            "on the fly",
            Scene {
                gradients: Gradients::OnTheFly,
                ..base.clone()
            },
        ),
        (
            "RGBA32F gradients",
            Scene {
                gradients: Gradients::TextureF32,
                ..base.clone()
            },
        ),
        (
            "pre-integrated",
            Scene {
                classification: Classification::Preint,
                ..base.clone()
            },
        ),
        (
            "pre-integrated, on the fly, step 1",
            Scene {
                classification: Classification::Preint,
                gradients: Gradients::OnTheFly,
                step: 1.0,
                ..base.clone()
            },
        ),
        (
            "over, back to front",
            Scene {
                compositing: Compositing::Over,
                ..base.clone()
            },
        ),
        (
            "over, pre-integrated",
            Scene {
                compositing: Compositing::Over,
                classification: Classification::Preint,
                ..base.clone()
            },
        ),
        (
            "pre-classified",
            Scene {
                classification: Classification::Pre,
                ..base.clone()
            },
        ),
        (
            "early exit",
            Scene {
                early_exit: 0.5,
                ..base.clone()
            },
        ),
        (
            "bricks 3x5x2",
            Scene {
                brick: Brick::Voxels([3, 5, 2]),
                ..base.clone()
            },
        ),
        (
            "iso step 1",
            Scene {
                step: 1.0,
                ..scene_for(Mode::Iso, &volume)
            },
        ),
    ];
    for (what, scene) in &variants {
        let sides = if scene.gradients == Gradients::TextureF32 {
            [16, 32, 40]
        } else {
            [32, 32, 40]
        };
        let c = compare(&volume, scene, &orbit(), budget(scene, sides), what);
        assert!(c.pieces > 1, "{what}");
        // Each sample is one piece's (pieces skip even when the whole does
        // not; MIP takes bricks by bound within a piece).
        if scene.skips() && scene.mode != Mode::Mip || scene.compositing == Compositing::Over {
            assert_eq!(c.samples[0], c.samples[1], "{what}");
        }
    }
    // R16 texels: the format is the renderer's choice both ways.
    let (gpu, _log) = common::gpu();
    let scene = scene_for(Mode::Mip, &volume);
    let (whole, _) = Renderer::new(&gpu, &volume, Some(TexelFormat::R16))
        .unwrap()
        .render(&scene, &orbit(), 48, 40)
        .unwrap();
    let (pieces, _) = bricked::render(
        &gpu,
        (&volume, Some(TexelFormat::R16)),
        32 * 32 * 40 * 2,
        (&scene, &orbit()),
        (48, 40),
    )
    .unwrap();
    assert_eq!(first_difference(&whole, &pieces), None, "R16");
}

/// The chest CT (512 × 512 × 48, 5 mm slices: bricks of 8 × 8 × 1) in
/// pieces of at most 16 MiB: shaded composite, post- and pre-integrated,
/// the mean (a DRR), and MIP.
#[test]
fn a_shared_ct_in_pieces() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/ct_lung1_pyradiomics/lung1_image.nrrd");
    if !path.is_file() {
        eprintln!("skipping: {} is absent", path.display());
        return;
    }
    let volume = Volume::read(&path, &ReadOptions::default()).unwrap();
    for (mode, classification) in [
        (Mode::Composite, Classification::Post),
        (Mode::Composite, Classification::Preint),
        (Mode::Average, Classification::Post),
        (Mode::Mip, Classification::Post),
    ] {
        let mut scene = scene_for(mode, &volume);
        scene.brick = Brick::Cubic(8);
        scene.classification = classification;
        let what = format!("{mode:?} {classification:?}");
        let c = compare(&volume, &scene, &orbit(), 16 << 20, &what);
        assert!(c.pieces >= 4, "{what}: {} pieces", c.pieces);
    }
}

#[test]
fn pieces_refuse_what_they_cannot_render_as_the_whole() {
    let volume = Phantom::Head.generate(24).unwrap();
    let base = scene_for(Mode::Composite, &volume);
    let (gpu, _log) = common::gpu();
    for (flag, scene) in [
        (
            "--shadows",
            Scene {
                shadows: Shadows::Ray,
                ..base.clone()
            },
        ),
        (
            "--integration exact",
            Scene {
                integration: Integration::Exact,
                ..scene_for(Mode::Mip, &volume)
            },
        ),
        (
            "--sampling planes",
            Scene {
                sampling: Sampling::ViewSlices,
                ..base.clone()
            },
        ),
    ] {
        let e = bricked::render(&gpu, (&volume, None), 1 << 20, (&scene, &orbit()), (8, 8))
            .err()
            .unwrap_or_else(|| panic!("{flag} rendered in pieces"));
        let text = e.to_string();
        assert!(
            text.contains("does not take") && text.contains(flag.split(' ').next().unwrap()),
            "{flag}: {text}"
        );
    }
    // A budget below one brick and its apron is refused, not looped over.
    let e = bricked::render(&gpu, (&volume, None), 4096, (&base, &orbit()), (8, 8)).unwrap_err();
    assert!(e.to_string().contains("does not fit 4096 bytes"), "{e}");
}

/// `voxray render --device-memory`: the same EXR, byte for byte, as the
/// whole-volume render; `--stats` says how many pieces; a size that is not
/// one, and options that pieces cannot take, are refused before any work.
#[test]
fn the_cli_renders_in_pieces_to_the_same_file() {
    let whole = common::scratch_in("bricked", "whole.exr");
    let cut = common::scratch_in("bricked", "pieces.exr");
    let scene = [
        "--phantom",
        "head",
        "--phantom-size",
        "48",
        "--size",
        "40x32",
        "-q",
    ];
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec!["render"];
        args.extend_from_slice(&scene);
        args.extend_from_slice(&["-o", out.to_str().unwrap()]);
        args.extend_from_slice(extra);
        common::voxray(&args)
    };
    assert!(run(&whole, &[]).status.success());
    // 48³ texels of R32F and RGBA16F gradients are 1.3 MiB; 1 MiB holds
    // 32 × 48 × 48, whose 32-texel sides own (32 − 2·4 − 1) / 8 = 2 of the
    // 6 bricks across: 3 pieces. (The head is pre-integrated: its preset.)
    let out = run(&cut, &["--device-memory", "1MiB", "--stats"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let stats: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let said = (stats["pieces"].as_u64(), stats["classification"].as_str());
    assert_eq!(said, (Some(3), Some("preint")), "{stats}");
    let value_bytes = stats["memory"]["value_texture"].as_u64();
    assert_eq!(value_bytes, Some(32 * 48 * 48 * 4), "{stats}");
    assert_eq!(std::fs::read(&whole).unwrap(), std::fs::read(&cut).unwrap());
    for (extra, says) in [
        (&["--device-memory", "12XB"][..], "a size is digits"),
        (&["--device-memory", "0"], "1 byte"),
        (
            &["--device-memory", "1MiB", "--shadows", "ray"],
            "does not take --shadows",
        ),
        (
            &["--device-memory", "1MiB", "--tolerance", "0.01"],
            "cannot be used with",
        ),
    ] {
        let out = run(&cut, extra);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(says),
            "{extra:?}: {err}"
        );
    }
}

/// Many frames in pieces (`--orbit`, numbered EXRs): each the whole
/// volume's frame, byte for byte.
#[test]
fn an_orbit_in_pieces_is_the_whole_orbit() {
    let run = |dir: &str, extra: &[&str]| {
        let pattern = common::scratch_in("bricked-orbit", &format!("{dir}-%d.exr"));
        let mut args = vec!["render", "--phantom-size", "40", "--size", "32x24", "-q"];
        args.extend_from_slice(&["--orbit", "3", "-o", pattern.to_str().unwrap()]);
        args.extend_from_slice(extra);
        let out = common::voxray(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        (0..3)
            .map(|i| {
                let file = pattern.to_str().unwrap().replace("%d", &i.to_string());
                std::fs::read(file).unwrap()
            })
            .collect::<Vec<_>>()
    };
    let whole = run("whole", &[]);
    // 40³ R32F and RGBA16F gradients are 768 000 bytes: 512 KiB cuts them.
    let cut = run("cut", &["--device-memory", "512KiB"]);
    assert_ne!(whole[0], whole[1], "the orbit turns");
    assert_eq!(whole, cut);
}

/// A field opaque up to its faces, on sides no power of two divides: the
/// last piece along each axis repeats the last voxel to its power-of-two
/// side, and rays sampling within half a voxel of a face read those texels
/// (with weights the whole volume's clamp gives the last voxel), shaded
/// from the gradient texture too. Along x the last piece's data (40 − 16
/// texels) ends at a 4³ gradient block's edge, so its first repeated texel
/// is a block of its own, which the gradient pass must cover.
#[test]
fn a_field_dense_to_its_faces() {
    let dims = [40u32, 29, 41];
    let mut data = Vec::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let [x, y, z] = [x, y, z].map(|v| v as f32);
                data.push((0.3 * x).sin() + (0.2 * y).cos() + 0.05 * z);
            }
        }
    }
    let volume = Volume::new(dims, [1.0, 1.2, 0.9], voxray::volume::DType::F32, data).unwrap();
    let (lo, hi) = volume.value_range();
    let tf = TransferFunction::from_json(&format!(
        r#"{{"points": [{{"value": {lo}, "rgba": [0.1, 0.3, 0.9, 0.05]}},
                       {{"value": {hi}, "rgba": [1, 0.6, 0.2, 0.3]}}]}}"#
    ))
    .unwrap();
    let mut scene = common::scene(Mode::Composite, tf, 0.5, 0.0, true);
    scene.brick = Brick::Cubic(4);
    for camera in [
        orbit(),
        Camera {
            azimuth: 200.0,
            elevation: -35.0,
            ..orbit()
        },
    ] {
        let c = compare(
            &volume,
            &scene,
            &camera,
            budget(&scene, [32, 16, 32]),
            "dense",
        );
        assert!(c.pieces >= 8, "{} pieces", c.pieces);
    }
}

/// A sharp slab two voxels thick (x = 18, 19) a brick from a piece's edge,
/// pre-integrated: the occupancy widens each brick by its neighbours'
/// ranges, and a neighbour in another piece counts as it does in the whole
/// volume (pieces take the whole volume's ranges, gathered first). Seen
/// from −x and at an angle; 4 pieces of 16-texel sides along x.
#[test]
fn a_sharp_edge_beside_a_piece_boundary() {
    let dims = [64u32, 16, 16];
    let data: Vec<f32> = (0..dims.iter().product::<u32>())
        .map(|i| {
            if (18..20).contains(&(i % 64)) {
                1.0
            } else {
                0.1
            }
        })
        .collect();
    let volume = Volume::new(dims, [1.0; 3], voxray::volume::DType::F32, data).unwrap();
    let tf = TransferFunction::from_json(
        r#"{"points": [{"value": 0.1, "rgba": [0, 0, 0, 0]}, {"value": 0.12, "rgba": [0, 0, 0, 0]},
                       {"value": 0.2, "rgba": [1, 0.5, 0.2, 0.1]}, {"value": 1, "rgba": [1, 1, 1, 0.1]}]}"#,
    )
    .unwrap();
    for shading in [false, true] {
        let mut scene = common::scene(Mode::Composite, tf.clone(), 0.5, 0.0, shading);
        scene.classification = Classification::Preint;
        scene.brick = Brick::Cubic(4);
        for camera in [
            Camera {
                view: Some(voxray::render::ViewAxis::NegX),
                ..Camera::default()
            },
            Camera {
                view: Some(voxray::render::ViewAxis::X),
                ..Camera::default()
            },
            Camera {
                azimuth: -60.0,
                ..orbit()
            },
        ] {
            let what = format!("shading {shading}, {camera:?}");
            let c = compare(
                &volume,
                &scene,
                &camera,
                budget(&scene, [16, 16, 16]),
                &what,
            );
            assert!(c.pieces >= 4, "{what}: {} pieces", c.pieces);
            assert_eq!(c.samples[0], c.samples[1], "{what}");
        }
    }
}
