//! `--stats` accounts for the whole `render` process: its phases (startup,
//! device, read, scene, upload, frame, teardown, encode, write) are measured back to
//! back, so they sum to the process's own wall clock, and that clock is the
//! wall time the caller sees, less what happens outside `main` (the loader,
//! exit) and the renames that put the outputs in place. The frame's own parts (GPU passes, pipeline
//! builds) lie inside the frame.

mod common;

use std::time::Instant;

const PHASES: [&str; 9] = [
    "startup", "device", "read", "scene", "upload", "frame", "teardown", "encode", "write",
];

#[test]
fn the_phases_add_up_to_the_process() {
    let out = common::scratch_in("accounting", "head.png");
    // A shaded composite of a 128³ head at 384² (about a second here): every
    // phase does some work, and the fixed ~15 ms outside `main` is small.
    let args = [
        "render",
        "--phantom-size",
        "128",
        "--size",
        "384x384",
        "-q",
        "--stats",
        "-o",
        out.to_str().unwrap(),
    ];
    let started = Instant::now();
    let run = common::voxray(&args);
    let outside_ms = started.elapsed().as_secs_f64() * 1e3;
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stats: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let process = &stats["process"];
    let part = |name: &str| {
        process[format!("{name}_ms")]
            .as_f64()
            .unwrap_or_else(|| panic!("no {name}_ms in {process}"))
    };
    let wall = process["wall_ms"].as_f64().unwrap();
    let sum: f64 = PHASES.iter().map(|p| part(p)).sum();
    // Back to back: the sum misses only the JSON assembled after the last mark.
    assert!(
        sum <= wall && sum >= wall - 2.0,
        "phases {sum} ms, wall {wall} ms"
    );
    // The caller's clock adds the loader, exit and the write: within 5%.
    assert!(
        wall <= outside_ms && wall >= 0.95 * outside_ms,
        "process {wall} ms, seen from outside {outside_ms} ms: {process}"
    );
    assert!((part("read") - stats["read_ms"].as_f64().unwrap()).abs() < 1e-9);
    // The upload lies in its phase; inside the frame, the GPU passes it ran
    // and the pipelines it built (the first frame builds every one it uses).
    let gpu = &stats["gpu"];
    let ms = |k: &str| gpu[k].as_f64().unwrap();
    assert!(ms("upload_ms") <= part("upload"), "{gpu} {process}");
    let frame_passes = [
        "gradient_ms",
        "brick_map_ms",
        "tf_upload_ms",
        "classification_ms",
        "shadow_ms",
        "march_ms",
        "readback_ms",
    ];
    let passes: f64 = frame_passes.iter().map(|k| ms(k)).sum();
    let builds = stats["pipelines"].as_array().unwrap();
    let shaders: Vec<&str> = builds
        .iter()
        .map(|b| b["shader"].as_str().unwrap())
        .collect();
    // The head is pre-integrated by default: its table has a pass of its own.
    assert_eq!(
        shaders,
        ["bricks", "gradient", "march_composite", "preint"],
        "{builds:?}"
    );
    let built: f64 = builds.iter().map(|b| b["ms"].as_f64().unwrap()).sum();
    assert!(built > 0.0 && passes > 0.0);
    assert!(
        passes + built <= part("frame"),
        "passes {passes} + pipelines {built} > frame {}",
        part("frame")
    );
}
