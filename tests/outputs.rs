//! Outputs are written whole or not at all, and checked before any work: a
//! failed write is an error (never a 0-byte file with exit 0), outputs that
//! collide with each other or with an input are refused before rendering,
//! and a failure leaves an existing file as it was.

mod common;

use std::path::{Path, PathBuf};

use common::voxray;

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("outputs", name)
}

fn fails_with(args: &[&str], message: &str) {
    let o = voxray(args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "voxray {args:?} should fail");
    assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
    assert!(stderr.contains(message), "'{message}' not in: {stderr}");
}

const SMALL: [&str; 4] = ["--size", "16x12", "--phantom-size", "16"];

fn render(out: &Path, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = ["render", "-o", out.to_str().unwrap()]
        .iter()
        .chain(&SMALL)
        .map(|s| s.to_string())
        .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn refs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

#[test]
fn a_write_that_fails_is_an_error_and_leaves_the_old_file() {
    if !Path::new("/dev/full").exists() {
        eprintln!("note: no /dev/full; skipped");
        return;
    }
    let full = scratch("full.png");
    std::os::unix::fs::symlink("/dev/full", &full).unwrap();
    fails_with(&refs(&render(&full, &[])), "No space left on device");
    // The image would be fine, its statistics cannot be written: neither is.
    let kept = scratch("kept.png");
    std::fs::write(&kept, b"old").unwrap();
    let stats = scratch("stats.json");
    std::os::unix::fs::symlink("/dev/full", &stats).unwrap();
    let args = render(&kept, &["--stats", stats.to_str().unwrap()]);
    fails_with(&refs(&args), "No space left on device");
    assert_eq!(std::fs::read(&kept).unwrap(), b"old");
    let dir = kept.parent().unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.starts_with(".kept.png.") || name.starts_with(".stats.json.")
        })
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn colliding_or_unwritable_outputs_are_refused_before_rendering() {
    let out = scratch("same.png");
    let o = out.to_str().unwrap();
    fails_with(
        &refs(&render(&out, &["--stats", o])),
        "named for two outputs",
    );
    assert!(!out.exists());
    let nowhere = "/nonexistent-voxray-dir/stats.json";
    let png = scratch("nowhere.png");
    fails_with(&refs(&render(&png, &["--stats", nowhere])), "its folder");
    assert!(!png.exists());
    let in_nowhere = Path::new("/nonexistent-voxray-dir/x.png");
    fails_with(&refs(&render(in_nowhere, &[])), "its folder");
    // A raw volume's sidecar is an input: --stats must not overwrite it.
    // (Names of its own: the tests of this file run at once.)
    let raw = scratch("sidecar.raw");
    let sidecar = scratch("sidecar.json");
    std::fs::write(&raw, [0u8, 1, 2, 3, 4, 5, 6, 7]).unwrap();
    let meta = br#"{"raw_file": "sidecar.raw", "dims_xyz": [2, 2, 2], "dtype": "uint8"}"#;
    std::fs::write(&sidecar, meta).unwrap();
    let png = scratch("sidecar.png");
    let args = [
        "render",
        raw.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--stats",
        sidecar.to_str().unwrap(),
    ];
    fails_with(&args, "would overwrite the input");
    assert_eq!(std::fs::read(&sidecar).unwrap(), meta);
    assert!(!png.exists());
}

/// `--stats vol.json` beside a NRRD volume is no sidecar: it is written.
#[test]
fn a_json_beside_a_header_volume_is_an_output() {
    let vol = scratch("vol.nrrd");
    let mut f = b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n".to_vec();
    f.extend([0u8, 10, 20, 30, 40, 50, 60, 70]);
    std::fs::write(&vol, f).unwrap();
    let stats = scratch("vol.json");
    let png = scratch("vol.png");
    let args = [
        "render",
        vol.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--size",
        "8x8",
        "--stats",
        stats.to_str().unwrap(),
    ];
    let o = voxray(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stats.exists() && png.exists());
}

#[test]
fn outputs_are_complete_files() {
    let png = scratch("whole.png");
    let stats = scratch("whole.json");
    let args = render(&png, &["--stats", stats.to_str().unwrap()]);
    let o = voxray(&refs(&args));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (16, 12));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert_eq!(json["image"], serde_json::json!([16, 12]));
}
