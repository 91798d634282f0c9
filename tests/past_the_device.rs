//! A volume past a device limit renders in pieces (render::bricked) on its
//! own. Lavapipe's maxImageDimension3D is 4096: a 4100-voxel side is past
//! it, so the whole volume has no single-texture render to compare with.
//! The pieces are held instead to the f64 CPU reference marcher (same rays,
//! lattice, texels and table; 1e-3 as in tests/reference.rs), and the CLI's
//! own switch to the pieces an explicit `--device-memory` makes.

mod common;

use voxray::render::reference::{self, ReferenceVolume};
use voxray::render::{bricked, Brick, Camera, Mode, Renderer, TexelFormat};
use voxray::volume::{DType, Volume};

/// 4100 × 6 × 6 voxels, 0.005 apart along x (20.5 × 6 × 6 world units): a
/// rod whose values wave along x and fall off from its axis.
fn rod() -> Volume {
    let dims = [4100u32, 6, 6];
    let mut data = Vec::with_capacity(4100 * 36);
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let (dy, dz) = (y as f32 - 2.5, z as f32 - 2.5);
                let wave = 0.5 + 0.5 * (x as f32 / 150.0).sin();
                data.push(wave * (-(dy * dy + dz * dz) / 8.0).exp());
            }
        }
    }
    Volume::new(dims, [0.005, 1.0, 1.0], DType::F32, data).unwrap()
}

#[test]
fn a_side_past_the_device_renders_in_pieces_as_the_reference() {
    let (gpu, log) = common::gpu();
    let side = gpu.limits().max_image_dimension_3d;
    let volume = rod();
    assert!(volume.dims[0] > side, "the test needs a side past {side}");
    // The whole volume is refused by the device, in one line.
    let whole = Renderer::new(&gpu, &volume, None)
        .err()
        .map(|e| e.to_string());
    assert!(
        whole.as_deref().is_some_and(|e| e.contains("device limit")),
        "{whole:?}"
    );
    let camera = Camera {
        azimuth: 20.0,
        elevation: 30.0,
        zoom: 1.2,
        ..Camera::default()
    };
    let size = (64, 24);
    for mode in [Mode::Mip, Mode::Composite] {
        let mut scene = common::scene(mode, common::tf_for(mode, &volume, 0.9), 0.5, 0.5, true);
        scene.brick = Brick::Voxels([64, 2, 2]);
        scene.early_exit = 1.0; // a threshold f32 and f64 may cross a sample apart
        let (frame, done) =
            bricked::render(&gpu, (&volume, None), u64::MAX, (&scene, &camera), size).unwrap();
        // 65 bricks of 64 across, ~63 to a 4096-texel piece with its apron: 2.
        assert_eq!(done.pieces, 2, "{mode:?}");
        let rv = ReferenceVolume::for_scene(&volume, TexelFormat::R32F, &scene);
        let expected = reference::render(&rv, &scene, &camera, size.0, size.1);
        let (err, at) = common::max_abs_diff(&frame, &expected);
        assert!(err < 1e-3, "{mode:?}: {err:.2e} at pixel {at}");
        // A blank frame would match a blank reference: the rod is seen.
        let lit = expected.iter().filter(|p| p[3] > 0.0).count();
        assert!(lit > 100, "{mode:?}: {lit} of 1536 pixels lit");
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// The CLI renders a volume the device refuses in pieces, says so, and
/// writes what `--device-memory` with a budget above the device's makes;
/// a scene pieces cannot take is refused from the header, as before.
#[test]
fn the_cli_goes_to_pieces_when_the_device_refuses() {
    let raw = common::scratch_in("past", "rod.raw");
    let bytes: Vec<u8> = rod().data.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&raw, bytes).unwrap();
    let run = |out: &str, extra: &[&str]| {
        let out = common::scratch_in("past", out);
        let mut args = vec![
            "render",
            raw.to_str().unwrap(),
            "--dims",
            "4100,6,6",
            "--dtype",
            "f32",
            "--spacing",
            "0.005,1,1",
            "--size",
            "64x24",
            "-o",
        ];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(extra);
        (common::voxray(&args), out)
    };
    let (auto, auto_exr) = run("auto.exr", &["--stats"]);
    let err = String::from_utf8_lossy(&auto.stderr);
    assert!(auto.status.success(), "{err}");
    assert!(
        err.contains("maxImageDimension3D 4096") && err.contains("rendering it in pieces"),
        "{err}"
    );
    let stats: serde_json::Value = serde_json::from_slice(&auto.stdout).unwrap();
    assert_eq!(stats["pieces"].as_u64(), Some(2), "{stats}");
    let (asked, asked_exr) = run("asked.exr", &["--device-memory", "1GiB", "-q"]);
    assert!(asked.status.success());
    assert_eq!(
        std::fs::read(auto_exr).unwrap(),
        std::fs::read(asked_exr).unwrap()
    );
    let (shadows, out) = run("shadows.exr", &["--shadows", "ray"]);
    let err = String::from_utf8_lossy(&shadows.stderr);
    assert_eq!(shadows.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot go in pieces with --shadows")
            && err.contains("--downsample 2 would fit"),
        "{err}"
    );
    assert!(!out.exists());
}
