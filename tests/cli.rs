//! The binary: outputs, `info`, `devices`, and every bad input giving one
//! clear line, a non-zero exit and no output file.

mod common;

use common::{validation_flag, voxray};
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("cli", name)
}

fn render_ok(extra: &[&str], out: &Path) {
    let out_s = out.to_str().unwrap();
    let mut args = vec!["render", "-o", out_s, "--size", "32x24"];
    args.extend(extra);
    args.extend(validation_flag());
    let o = voxray(&args);
    assert!(
        o.status.success(),
        "voxray {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.exists(), "{} not written", out.display());
}

fn assert_fails(args: &[&str], out: &Path, expect_in_message: &str) {
    let o = voxray(args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "voxray {args:?} should fail");
    assert_eq!(stderr.trim().lines().count(), 1, "one line, got:\n{stderr}");
    assert!(
        stderr.contains(expect_in_message),
        "'{expect_in_message}' not in: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out.exists(), "{} must not be written", out.display());
}

#[test]
fn every_mode_renders_png_and_exr_with_validation() {
    for mode in ["composite", "mip", "minip", "average", "distance", "iso"] {
        for ext in ["png", "exr"] {
            let out = scratch(&format!("{mode}.{ext}"));
            render_ok(
                &["--mode", mode, "--phantom", "blob", "--phantom-size", "16"],
                &out,
            );
            let img = image::open(&out).unwrap();
            assert_eq!((img.width(), img.height()), (32, 24));
        }
    }
}

#[test]
fn exr_holds_the_gray_value_and_hit_alpha() {
    // MIP of the blob with gray over its range: centre pixel is the peak (1.0).
    let out = scratch("mip_gray.exr");
    render_ok(
        &[
            "--mode",
            "mip",
            "--phantom",
            "blob",
            "--phantom-size",
            "17",
            "--view",
            "z",
            "--step",
            "1",
        ],
        &out,
    );
    let img = image::open(&out).unwrap().to_rgba32f();
    let centre = img.get_pixel(16, 12).0;
    assert!(centre[3] == 1.0 && centre[0] > 0.9, "centre {centre:?}");
    let corner = img.get_pixel(0, 0).0;
    assert!(corner[0] < 0.05, "corner {corner:?}");
}

#[test]
fn raw_volume_and_info() {
    let raw = scratch("ramp.raw");
    let (nx, ny, nz) = (8u32, 6u32, 4u32);
    let bytes: Vec<u8> = (0..nx * ny * nz)
        .flat_map(|i| (i as u16).to_be_bytes())
        .collect();
    std::fs::write(&raw, &bytes).unwrap();
    let raw_s = raw.to_str().unwrap();
    let flags = [
        "--dims",
        "8,6,4",
        "--dtype",
        "u16",
        "--spacing",
        "1,1,2",
        "--big-endian",
    ];
    let mut args = vec!["info", raw_s];
    args.extend(flags);
    let o = voxray(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(info["dims"], serde_json::json!([8, 6, 4]));
    assert_eq!(info["spacing"], serde_json::json!([1.0, 1.0, 2.0]));
    assert_eq!(info["value_range"], serde_json::json!([0.0, 191.0]));
    assert_eq!(info["bytes"], 384);
    let out = scratch("ramp.png");
    let mut args = vec![raw_s, "--mode", "mip"];
    args.extend(flags);
    render_ok(&args, &out);
}

#[test]
fn stats_report_passes_and_memory() {
    let out = scratch("stats.png");
    let stats = scratch("stats.json");
    render_ok(
        &[
            "--mode",
            "mip",
            "--phantom",
            "sphere",
            "--phantom-size",
            "16",
            "--stats",
            stats.to_str().unwrap(),
        ],
        &out,
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(s["mode"], "mip");
    assert_eq!(
        s["memory"]["gradient_texture"], 0,
        "MIP allocates no gradient texture"
    );
    assert_eq!(s["bytes_per_voxel"], 4.0);
    assert!(s["samples"].as_u64().unwrap() > 0);
    assert!(s["gpu"]["march_ms"].as_f64().unwrap() > 0.0);
}

#[test]
fn devices_lists_at_least_one() {
    let o = voxray(&["devices"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("0: "));
}

/// A number picks a device by index only: past the last device it is
/// refused, though a device's name ("llvmpipe (LLVM 15.0.6, 256 bits)")
/// may hold the digits.
#[test]
fn a_device_number_is_an_index() {
    let listed = String::from_utf8_lossy(&voxray(&["devices"]).stdout)
        .lines()
        .count();
    let past = listed.to_string();
    let out = scratch("device.png");
    let args = [
        "render",
        "--phantom",
        "blob",
        "--phantom-size",
        "8",
        "--size",
        "8x8",
    ];
    let o = voxray(&[&args[..], &["--device", &past, "-o", out.to_str().unwrap()]].concat());
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let first = voxray(&[&args[..], &["--device", "0", "-o", out.to_str().unwrap()]].concat());
    assert!(first.status.success());
}

#[test]
fn bad_inputs_fail_cleanly_without_output() {
    let out = scratch("bad.png");
    let o = out.to_str().unwrap();
    let missing = scratch("missing.nrrd");
    assert_fails(
        &["render", missing.to_str().unwrap(), "-o", o],
        &out,
        "no such file",
    );

    let short = scratch("short.raw");
    std::fs::write(&short, vec![0u8; 100]).unwrap();
    let s = short.to_str().unwrap();
    assert_fails(
        &["render", s, "-o", o, "--dims", "10,10,10", "--dtype", "u8"],
        &out,
        "file has 100 bytes",
    );
    assert_fails(
        &["render", s, "-o", o, "--dims", "0,10,10", "--dtype", "u8"],
        &out,
        "zero dimension",
    );
    assert_fails(
        &[
            "render",
            s,
            "-o",
            o,
            "--dims",
            "4000000,4000000,4000000",
            "--dtype",
            "u8",
        ],
        &out,
        "voxels",
    );
    assert_fails(
        &["render", s, "-o", o, "--dims", "10,10,1", "--dtype", "u9"],
        &out,
        "unknown --dtype",
    );
    assert_fails(&["render", s, "-o", o], &out, "needs --dims");
    // A 1D TF given as a 2D one, and scene flags on modes they do not apply to.
    let one_d = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/tf/narrow_peak.json");
    assert_fails(
        &["render", "-o", o, "--tf2d", one_d],
        &out,
        "a 1D TF goes to --tf",
    );
    assert_fails(
        &["render", "-o", o, "--mode", "mip", "--shadows", "volume"],
        &out,
        "applies to composite only",
    );
    assert_fails(
        &[
            "render",
            "-o",
            o,
            "--sampling",
            "view-slices",
            "--jitter",
            "2",
        ],
        &out,
        "does not apply to --sampling",
    );
    // A volume over the device's maxImageDimension3D (lavapipe: 4096) is
    // refused before allocation when its scene cannot go in pieces
    // (shadows; tests/past_the_device.rs renders it in pieces otherwise).
    let long = scratch("long.raw");
    std::fs::write(&long, vec![0u8; 5000]).unwrap();
    assert_fails(
        &[
            "render",
            long.to_str().unwrap(),
            "-o",
            o,
            "--dims",
            "5000,1,1",
            "--dtype",
            "u8",
            "--shadows",
            "ray",
        ],
        &out,
        "maxImageDimension3D",
    );
    let not_nrrd = scratch("fake.nrrd");
    std::fs::write(&not_nrrd, b"hello\n\n").unwrap();
    assert_fails(
        &["render", not_nrrd.to_str().unwrap(), "-o", o],
        &out,
        "not a NRRD file",
    );
    assert_fails(
        &["render", "--phantom", "teapot", "-o", o],
        &out,
        "unknown --phantom",
    );
    assert_fails(
        &["render", "--tf", "nope", "-o", o],
        &out,
        "neither a preset",
    );
    assert_fails(
        &["render", "--step", "0", "-o", o, "--phantom-size", "8"],
        &out,
        "step",
    );
    let bad_out = scratch("bad.tiff");
    assert_fails(
        &["render", "-o", bad_out.to_str().unwrap()],
        &bad_out,
        ".png or .exr",
    );
}

/// `voxray tf` writes the file format back; rendering with the written file
/// gives the same pixels as rendering with the preset (the PNGs' recorded
/// parameters differ: they name the preset and the file).
#[test]
fn tf_written_back_renders_identically() {
    let json = scratch("bone.json");
    let o = voxray(&["tf", "ct-bone", "-o", json.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = scratch("bone_preset.png");
    let b = scratch("bone_file.png");
    let common = ["--phantom", "head", "--phantom-size", "24"];
    render_ok(&[&common[..], &["--tf", "ct-bone"]].concat(), &a);
    render_ok(
        &[&common[..], &["--tf", json.to_str().unwrap()]].concat(),
        &b,
    );
    let pixels = |p: &std::path::Path| image::open(p).unwrap().to_rgb8().into_raw();
    assert_eq!(pixels(&a), pixels(&b));
}

/// With no usable driver the run fails with one line, not a crash.
#[test]
fn missing_driver_is_a_clean_error() {
    let out = scratch("nodriver.png");
    let o = Command::new(env!("CARGO_BIN_EXE_voxray"))
        .args([
            "render",
            "-o",
            out.to_str().unwrap(),
            "--phantom",
            "blob",
            "--phantom-size",
            "8",
        ])
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("Vulkan"), "{stderr}");
    assert!(!out.exists());
}

/// `voxray tf … -o tf.png` draws the TF: colour strip along the bottom,
/// opacity curve from bottom (0) to top (1); with --volume, a histogram.
#[test]
fn tf_picture_shows_colour_and_opacity() {
    let png = scratch("gray_tf.png");
    let o = voxray(&["tf", "gray", "--window", "0,1", "-o", png.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (512, 256));
    let (left, right) = (img.get_pixel(0, 250).0, img.get_pixel(511, 250).0);
    assert!(
        left[0] < 3 && right[0] > 252,
        "strip runs black to white: {left:?} {right:?}"
    );
    // Opacity 1 at the right edge: the curve is at the top of the plot.
    assert_eq!(img.get_pixel(511, 0).0, [255, 255, 255]);
    assert_eq!(
        img.get_pixel(0, 231).0,
        [255, 255, 255],
        "opacity 0 at the left, bottom of the plot"
    );
}

#[test]
fn vector_volume_info_and_render_by_component() {
    // 3-vectors (1, 2, 2)·v per voxel: magnitude 3v, component 2 is 2v.
    let raw = scratch("vec.raw");
    let bytes: Vec<u8> = (0..4 * 4 * 4)
        .flat_map(|v| [1.0f32, 2.0, 2.0].map(|c| c * v as f32))
        .flat_map(|x| x.to_le_bytes())
        .collect();
    std::fs::write(&raw, bytes).unwrap();
    let raw_s = raw.to_str().unwrap();
    let flags = ["--dims", "4,4,4", "--dtype", "f32", "--components", "3"];
    let info = |component: &str| {
        let mut args = vec!["info", raw_s, "--component", component];
        args.extend(flags);
        let o = voxray(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let magnitude = info("magnitude");
    assert_eq!(magnitude["components"], 3);
    assert_eq!(magnitude["component"], "magnitude");
    assert_eq!(magnitude["value_range"], serde_json::json!([0.0, 189.0]));
    assert_eq!(info("2")["value_range"], serde_json::json!([0.0, 126.0]));
    let out = scratch("vec.png");
    let mut args = vec![raw_s, "--mode", "mip", "--component", "1"];
    args.extend(flags);
    render_ok(&args, &out);
    let bad = scratch("vec-bad.png");
    let bad_s = bad.to_str().unwrap();
    let mut args = vec!["render", raw_s, "-o", bad_s, "--component", "3"];
    args.extend(flags);
    assert_fails(&args, &bad, "the volume has 3 component(s)");
    let mut args = vec!["render", raw_s, "-o", bad_s, "--nan", "sometimes"];
    args.extend(flags);
    assert_fails(&args, &bad, "--nan 'sometimes'");
}
