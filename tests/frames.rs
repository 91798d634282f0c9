//! Many frames in one call: `--orbit`, `--cameras`, several volumes. Each
//! frame must equal the single render of its camera (same bytes of pixels:
//! one device, one upload, the scene resolved once changes nothing), and
//! every file pattern must say what it writes or refuse before any work.

mod common;

use std::path::{Path, PathBuf};

const HEAD: [&str; 6] = [
    "--phantom",
    "head",
    "--phantom-size",
    "40",
    "--size",
    "48x40",
];

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("frames", name)
}

fn run(args: &[&str]) -> std::process::Output {
    let out = common::voxray(args);
    assert!(
        out.status.success(),
        "voxray {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn refused(args: &[&str], expected: &str) {
    let out = common::voxray(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?} must fail: {stderr}");
    assert!(stderr.contains(expected), "{args:?}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
}

/// The RGB frames of a PNG: one for a still image, each frame of an APNG.
fn frames_of(path: &Path) -> Vec<Vec<u8>> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let count = reader
        .info()
        .animation_control()
        .map_or(1, |a| a.num_frames);
    (0..count)
        .map(|_| {
            let mut buf = vec![0; reader.output_buffer_size().unwrap()];
            let info = reader.next_frame(&mut buf).unwrap();
            buf.truncate(info.buffer_size());
            buf
        })
        .collect()
}

fn single(azimuth: f64, name: &str) -> Vec<u8> {
    let out = scratch(name);
    let azimuth = azimuth.to_string();
    let mut args = vec![
        "render",
        "-q",
        "-o",
        out.to_str().unwrap(),
        "--azimuth",
        &azimuth,
    ];
    args.extend(HEAD);
    run(&args);
    frames_of(&out).remove(0)
}

/// `--orbit 4` from azimuth 30: an APNG of 4 frames, 90° apart, each the
/// single render at its azimuth; numbered files hold the same frames.
#[test]
fn an_orbit_is_the_single_renders_around_the_vertical_axis() {
    let apng = scratch("orbit.png");
    let stats = scratch("orbit.json");
    let mut args = vec!["render", "-q", "--orbit", "4", "-o", apng.to_str().unwrap()];
    args.extend(["--stats", stats.to_str().unwrap()]);
    args.extend(HEAD);
    run(&args);
    let animated = frames_of(&apng);
    assert_eq!(animated.len(), 4);
    let dir = scratch("numbered");
    std::fs::create_dir_all(&dir).unwrap();
    let pattern = dir.join("%03d.png");
    let mut args = vec![
        "render",
        "-q",
        "--orbit",
        "4",
        "-o",
        pattern.to_str().unwrap(),
    ];
    args.extend(HEAD);
    run(&args);
    for (i, frame) in animated.iter().enumerate() {
        let azimuth = 30.0 + 90.0 * i as f64;
        assert_eq!(
            frame,
            &single(azimuth, &format!("single{i}.png")),
            "frame {i}"
        );
        let file = dir.join(format!("{i:03}.png"));
        assert_eq!(&frames_of(&file)[0], frame, "{}", file.display());
    }
    assert_ne!(animated[0], animated[1], "the frames differ");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let frames = report["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 4);
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(f["camera"]["azimuth"], 30.0 + 90.0 * i as f64);
        assert!(f["wall_ms"].as_f64().unwrap() > 0.0);
    }
}

/// A camera path file: each entry over the command line's camera.
#[test]
fn a_camera_path_renders_each_camera() {
    let path = scratch("cameras.json");
    std::fs::write(&path, r#"[{"azimuth": 75}, {"azimuth": -20, "zoom": 1.0}]"#).unwrap();
    let dir = scratch("path");
    std::fs::create_dir_all(&dir).unwrap();
    let pattern = dir.join("f%d.png");
    let mut args = vec!["render", "-q", "--cameras", path.to_str().unwrap()];
    args.extend(["-o", pattern.to_str().unwrap()]);
    args.extend(HEAD);
    run(&args);
    assert_eq!(
        frames_of(&dir.join("f0.png"))[0],
        single(75.0, "path75.png")
    );
    assert_eq!(
        frames_of(&dir.join("f1.png"))[0],
        single(-20.0, "path-20.png")
    );
}

/// Two volumes in one call, `{stem}` naming each one's image.
#[test]
fn several_volumes_render_each_to_its_stem() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    let heart = data.join("ct_heart_tiny_mayavi/ct_heart_tiny_mayavi.json");
    let brain = data.join("mri_emri_small/mri_emri_small.json");
    let dir = scratch("stems");
    std::fs::create_dir_all(&dir).unwrap();
    let pattern = dir.join("{stem}.png");
    let (h, b) = (heart.to_str().unwrap(), brain.to_str().unwrap());
    run(&[
        "render",
        "-q",
        h,
        b,
        "--size",
        "32x32",
        "-o",
        pattern.to_str().unwrap(),
    ]);
    for (volume, stem) in [(h, "ct_heart_tiny_mayavi"), (b, "mri_emri_small")] {
        let alone = scratch(&format!("{stem}-alone.png"));
        run(&[
            "render",
            "-q",
            volume,
            "--size",
            "32x32",
            "-o",
            alone.to_str().unwrap(),
        ]);
        let together = dir.join(format!("{stem}.png"));
        assert_eq!(frames_of(&together), frames_of(&alone), "{stem}");
    }
}

/// Patterns that cannot hold what is asked are refused before any work,
/// with nothing written.
#[test]
fn impossible_outputs_are_refused_up_front() {
    let out = scratch("refused.png");
    let o = out.to_str().unwrap();
    refused(&["render", "a.nrrd", "b.nrrd", "-o", o], "{stem}");
    let exr = scratch("refused.exr");
    refused(
        &["render", "--orbit", "3", "-o", exr.to_str().unwrap()],
        "%03d",
    );
    let bad = scratch("bad-cameras.json");
    std::fs::write(&bad, r#"[{"azimut": 10}]"#).unwrap();
    refused(
        &["render", "--cameras", bad.to_str().unwrap(), "-o", o],
        "unknown field `azimut`",
    );
    std::fs::write(&bad, "[]").unwrap();
    refused(
        &["render", "--cameras", bad.to_str().unwrap(), "-o", o],
        "no camera",
    );
    std::fs::write(&bad, r#"[{"view": "sideways"}]"#).unwrap();
    refused(
        &["render", "--cameras", bad.to_str().unwrap(), "-o", o],
        "sideways",
    );
    assert!(!out.exists() && !exr.exists());
    let usage = common::voxray(&["render", "--orbit", "0", "-o", o]);
    assert_eq!(usage.status.code(), Some(2), "--orbit 0 is a usage error");
}

/// `{stem}` with one volume and one frame is the volume's stem too, in the
/// image and the `--stats` file.
#[test]
fn one_volume_fills_in_its_stem() {
    let dir = scratch("one-stem");
    std::fs::create_dir_all(&dir).unwrap();
    let image = dir.join("{stem}.png");
    let stats = dir.join("{stem}.json");
    let mut args = vec!["render", "-q", "-o", image.to_str().unwrap()];
    args.extend(["--stats", stats.to_str().unwrap()]);
    args.extend(HEAD);
    run(&args);
    assert_eq!(
        frames_of(&dir.join("head.png"))[0],
        single(30.0, "stem30.png")
    );
    assert!(dir.join("head.json").is_file());
    assert!(!dir.join("{stem}.png").exists());
}

/// Cameras that would make every frame the same, or that say two things,
/// are refused before any work.
#[test]
fn contradictory_cameras_are_refused() {
    let out = scratch("cameras-refused.png");
    let o = out.to_str().unwrap();
    let usage = common::voxray(&["render", "--orbit", "3", "--view", "coronal", "-o", o]);
    assert_eq!(
        usage.status.code(),
        Some(2),
        "--orbit with --view is a usage error"
    );
    let path = scratch("two-things.json");
    std::fs::write(&path, r#"[{"view": "coronal", "azimuth": 10}]"#).unwrap();
    let p = path.to_str().unwrap();
    refused(
        &["render", "--cameras", p, "-o", o],
        "a view is one of its own",
    );
    std::fs::write(&path, r#"[{"zoom": -1}]"#).unwrap();
    refused(&["render", "--cameras", p, "-o", o], "--zoom");
    let jpeg = scratch("frames").join("%03d.jpg");
    refused(
        &["render", "--orbit", "2", "-o", jpeg.to_str().unwrap()],
        ".png or .exr",
    );
    assert!(!out.exists());
}

/// Cameras whose frames differ in size (an axis view keeps its face's
/// shape, an orbit is square) cannot share an animated PNG: refused before
/// the first frame; as files they are fine.
#[test]
fn an_animation_needs_one_size() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    let heart = data.join("ct_heart_tiny_mayavi/ct_heart_tiny_mayavi.json");
    let path = scratch("sizes.json");
    std::fs::write(&path, r#"[{"view": "y"}, {"azimuth": 10}]"#).unwrap();
    let (h, p) = (heart.to_str().unwrap(), path.to_str().unwrap());
    let apng = scratch("sizes.png");
    let args = ["render", h, "-q", "--width", "40", "--cameras", p, "-o"];
    refused(
        &[&args[..], &[apng.to_str().unwrap()]].concat(),
        "share one size",
    );
    assert!(!apng.exists());
    let dir = scratch("sizes");
    std::fs::create_dir_all(&dir).unwrap();
    let pattern = dir.join("%d.png");
    run(&[&args[..], &[pattern.to_str().unwrap()]].concat());
    let sizes: Vec<(u32, u32)> = ["0.png", "1.png"]
        .iter()
        .map(|f| {
            let info = png::Decoder::new(std::io::BufReader::new(
                std::fs::File::open(dir.join(f)).unwrap(),
            ))
            .read_info()
            .unwrap();
            (info.info().width, info.info().height)
        })
        .collect();
    assert_eq!(sizes[1], (40, 40));
    assert_ne!(sizes[0], sizes[1]);
}
