//! `mpirun -np R voxray render …` (the `mpi` feature; `make test-mpi`):
//! sort-last across 2 and 4 ranks on this machine (loopback,
//! oversubscribed) gives the one-process image to 1e-6 per channel: the
//! ranks' partial colours meet by "under" (associative: only float
//! rounding differs), a first hit is the nearest rank's, MIP, MinIP and
//! average meet by their running max, min and sum. With early
//! termination off (`--early-exit 1`); with it, a rank behind cannot know
//! where the rays in front stopped, so the image may differ by up to
//! 1 − early exit (0.001 by default), also checked.
#![cfg(feature = "mpi")]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn exr(path: &Path) -> Vec<[f32; 4]> {
    let image = image::open(path).unwrap().into_rgba32f();
    image.pixels().map(|p| p.0).collect()
}

/// Renders `args` with `ranks` processes (1: no mpirun) to an EXR.
fn render(ranks: usize, name: &str, args: &[&str]) -> (PathBuf, String) {
    let out = common::scratch_in("mpi", &format!("{name}-{ranks}.exr"));
    let bin = env!("CARGO_BIN_EXE_voxray");
    let mut command = match ranks {
        1 => Command::new(bin),
        n => {
            let mut c = Command::new("mpirun");
            c.args([
                "--allow-run-as-root",
                "--oversubscribe",
                "-np",
                &n.to_string(),
                bin,
            ]);
            c
        }
    };
    let run = command
        .arg("render")
        .args(args)
        .args(["--size", "48x40", "-o", out.to_str().unwrap(), "--stats"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(run.status.success(), "{ranks} ranks, {args:?}: {err}");
    (out, String::from_utf8_lossy(&run.stdout).into_owned())
}

fn worst(a: &[[f32; 4]], b: &[[f32; 4]]) -> f32 {
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..4).map(move |c| (p[c] - q[c]).abs()))
        .fold(0.0, f32::max)
}

#[test]
fn ranks_make_the_one_process_image() {
    // Bricks of 4: pieces small enough for a layer a rank along 48 voxels.
    let head = ["--phantom-size", "48", "--brick", "4"];
    let exact = [&head[..], &["--early-exit", "1"]].concat();
    let scenes: [(&str, Vec<&str>); 8] = [
        ("preint", exact.clone()),
        ("post", [&exact[..], &["--classification", "post"]].concat()),
        ("over", [&head[..], &["--compositing", "over"]].concat()),
        ("iso", [&head[..], &["--mode", "iso"]].concat()),
        ("distance", [&head[..], &["--mode", "distance"]].concat()),
        ("mip", [&head[..], &["--mode", "mip"]].concat()),
        ("minip", [&head[..], &["--mode", "minip"]].concat()),
        ("average", [&head[..], &["--mode", "average"]].concat()),
    ];
    for (name, args) in &scenes {
        let (one, _) = render(1, name, args);
        let one = exr(&one);
        assert!(
            one.iter().any(|p| p[3] > 0.0),
            "{name}: a blank image proves nothing"
        );
        for ranks in [2, 4] {
            let (many, stats) = render(ranks, name, args);
            let stats: serde_json::Value = serde_json::from_str(&stats).unwrap();
            assert_eq!(
                stats["ranks"]["ranks"].as_u64(),
                Some(ranks as u64),
                "{stats}"
            );
            let err = worst(&one, &exr(&many));
            assert!(err <= 1e-6, "{name}, {ranks} ranks: {err:e}");
        }
    }
    // With early termination at 0.5 (a bound the head reaches): within
    // 1 − 0.5 of the one process, and not equal to it (the test can fail).
    let early = [
        &head[..],
        &["--classification", "post", "--early-exit", "0.5"],
    ]
    .concat();
    let one = exr(&render(1, "early", &early).0);
    let err = worst(&one, &exr(&render(4, "early", &early).0));
    assert!(err > 1e-6 && err <= 0.5 + 1e-6, "early exit: {err:e}");
    // Back to front has no early termination: an early exit changes nothing.
    let over = [&head[..], &["--compositing", "over", "--early-exit", "0.3"]].concat();
    let one = exr(&render(1, "over-early", &over).0);
    let err = worst(&one, &exr(&render(2, "over-early", &over).0));
    assert!(err <= 1e-6, "over: {err:e}");
}

/// An eye inside the volume looking along y with a wide view: rays cross
/// the slabs (along x, the first of equal axes) both ways.
#[test]
fn rays_both_ways_across_the_slabs() {
    let args = [
        "--phantom-size",
        "48",
        "--brick",
        "4",
        "--early-exit",
        "1",
        "--camera-position",
        "20,4,24",
        "--focal-point",
        "20,44,24",
        "--fov",
        "90",
    ];
    let (one, _) = render(1, "inside", &args);
    let one = exr(&one);
    assert!(
        one.iter().any(|p| p[3] > 0.0),
        "a blank image proves nothing"
    );
    let (many, stats) = render(2, "inside", &args);
    let stats: serde_json::Value = serde_json::from_str(&stats).unwrap();
    assert_eq!(stats["ranks"]["slab_axis"].as_u64(), Some(0), "{stats}");
    let err = worst(&one, &exr(&many));
    assert!(err <= 1e-6, "inside: {err:e}");
}

/// What ranks cannot share is refused on every rank before any work, in
/// one line, and the job ends (no rank waits for the others).
#[test]
fn ranks_refuse_what_they_do_not_share_yet() {
    let out = common::scratch_in("mpi", "refused.png");
    let run = Command::new("mpirun")
        .args(["--allow-run-as-root", "--oversubscribe", "-np", "2"])
        .arg(env!("CARGO_BIN_EXE_voxray"))
        .args(["render", "--phantom-size", "24", "--orbit", "3", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{err}");
    assert!(err.contains("one frame of one volume a call"), "{err}");
    assert!(!out.exists());
}

/// A file that stays on disk (an uncompressed raw with its sidecar): the
/// ranks share the passes over it, each reads its own pieces' boxes, and
/// the scene and image are the one process's; `--stats` gives each rank's
/// peak host memory.
#[test]
fn ranks_read_their_pieces_from_the_file() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/density_xray_1jzv/density_xray_1jzv.json");
    let args = [file.to_str().unwrap(), "--brick", "4", "--early-exit", "1"];
    let (one, alone) = render(1, "file", &args);
    let one = exr(&one);
    assert!(
        one.iter().any(|p| p[3] > 0.0),
        "a blank image proves nothing"
    );
    let (many, stats) = render(2, "file", &args);
    let stats: serde_json::Value = serde_json::from_str(&stats).unwrap();
    assert_eq!(stats["in_place"], true, "{stats}");
    // The ranks' shared passes (range, histogram, content box) resolve the
    // one process' scene: its TF window and camera.
    let alone: serde_json::Value = serde_json::from_str(&alone).unwrap();
    assert_eq!(stats["resolved"], alone["resolved"]);
    let peaks = stats["ranks"]["host_peak_bytes_per_rank"].as_array();
    let peaks: Vec<u64> = peaks
        .into_iter()
        .flatten()
        .filter_map(|p| p.as_u64())
        .collect();
    assert!(peaks.len() == 2 && peaks.iter().all(|&p| p > 0), "{stats}");
    let err = worst(&one, &exr(&many));
    assert!(err <= 1e-6, "file: {err:e}");
}
