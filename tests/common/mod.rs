//! Shared test set-up: a validated GPU context and small scene builders.
#![allow(dead_code)]

pub mod dicom;
pub mod written;

use voxray::render::{Camera, Frame, Gpu, Mode, Renderer, Scene, TexelFormat, TransferFunction};
use voxray::vk::MessageLog;
use voxray::volume::Volume;
use voxray::Error;

/// A GPU with the validation layer on. Outside CI a machine without the
/// layer runs unvalidated and says so; in CI the layer is required.
pub fn gpu() -> (Gpu, MessageLog) {
    let gpu = match Gpu::new(true, None) {
        Ok(g) => g,
        Err(Error::ValidationUnavailable) if std::env::var_os("CI").is_none() => {
            eprintln!("note: VK_LAYER_KHRONOS_validation missing; running without validation (outside CI only)");
            Gpu::new(false, None).expect("a Vulkan device (make setup installs lavapipe)")
        }
        Err(e) => panic!("no validated Vulkan device: {e}"),
    };
    let log = gpu.message_log();
    (gpu, log)
}

/// Fails the test if validation reported anything (call after dropping the GPU
/// objects, so teardown reports count too).
pub fn assert_clean(log: &MessageLog) {
    let messages = log.lock().map(|m| m.clone()).unwrap_or_default();
    assert!(messages.is_empty(), "validation messages: {messages:#?}");
}

pub fn scene(mode: Mode, tf: TransferFunction, step: f64, iso: f64, shading: bool) -> Scene {
    Scene {
        step,
        iso,
        shading,
        ..Scene::new(mode, tf)
    }
}

pub fn render(
    gpu: &Gpu,
    volume: &Volume,
    format: TexelFormat,
    scene: &Scene,
    camera: &Camera,
    size: (u32, u32),
) -> Frame {
    let mut renderer = Renderer::new(gpu, volume, Some(format)).expect("upload");
    let (frame, _) = renderer
        .render(scene, camera, size.0, size.1)
        .expect("render");
    frame
}

/// An axis view of +z that puts one pixel centre on every voxel column.
pub fn view_z() -> Camera {
    Camera {
        view: Some(voxray::render::ViewAxis::Z),
        ..Camera::default()
    }
}

/// Largest per-channel difference between a GPU frame and a reference image.
pub fn max_abs_diff(frame: &Frame, reference: &[[f64; 4]]) -> (f64, usize) {
    let mut worst = (0.0, 0);
    for (i, (p, r)) in frame.pixels.iter().zip(reference).enumerate() {
        for c in 0..4 {
            let d = (p[c] as f64 - r[c]).abs();
            assert!(p[c].is_finite(), "pixel {i} channel {c} is {}", p[c]);
            assert!(
                r[c].is_finite(),
                "reference pixel {i} channel {c} is {}",
                r[c]
            );
            if d > worst.0 {
                worst = (d, i);
            }
        }
    }
    worst
}

/// Largest per-channel difference between two GPU frames.
pub fn max_frame_diff(a: &Frame, b: &Frame) -> f32 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(p, q)| (0..4).map(move |c| (p[c] - q[c]).abs()))
        .fold(0.0, f32::max)
}

/// Renders `scene` on the GPU (R32F) and with the CPU reference; returns the
/// GPU frame and the largest difference.
pub fn against_reference(
    gpu: &Gpu,
    volume: &Volume,
    scene: &Scene,
    camera: &Camera,
    size: (u32, u32),
) -> (Frame, f64) {
    let frame = render(gpu, volume, TexelFormat::R32F, scene, camera, size);
    let rv =
        voxray::render::reference::ReferenceVolume::for_scene(volume, TexelFormat::R32F, scene);
    let expected = voxray::render::reference::render(&rv, scene, camera, size.0, size.1);
    let (err, _) = max_abs_diff(&frame, &expected);
    (frame, err)
}

/// A fresh path `name` in this test process' scratch folder for `group`
/// (one folder per test file, emptied of `name` first).
pub fn scratch_in(group: &str, name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-{group}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    let _ = std::fs::remove_file(&path);
    path
}

/// `--validate` where the validation layer exists (always in CI); outside
/// CI a machine without the layer renders unvalidated and says so.
pub fn validation_flag() -> Option<&'static str> {
    let layer = "/usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json";
    if std::path::Path::new(layer).exists() || std::env::var_os("CI").is_some() {
        Some("--validate")
    } else {
        eprintln!("note: no validation layer; CLI renders run unvalidated (outside CI only)");
        None
    }
}

/// The voxray binary run with `args`, its output captured.
pub fn voxray(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_voxray"))
        .args(args)
        .output()
        .expect("the voxray binary runs")
}

/// The small blob phantom (8³, a 4×4 image, quiet) rendered with `extra`
/// and `--stats`: the JSON it prints, after asserting success.
pub fn render_stats(group: &str, extra: &[&str]) -> serde_json::Value {
    phantom_stats(group, "blob", "8", extra)
}

/// [`render_stats`] of `phantom` at `side`³ voxels.
pub fn phantom_stats(group: &str, phantom: &str, side: &str, extra: &[&str]) -> serde_json::Value {
    let out = scratch_in(group, "stats.png");
    let mut args = vec!["render", "--phantom", phantom, "--phantom-size", side];
    args.extend([
        "--size",
        "4x4",
        "-q",
        "--stats",
        "-o",
        out.to_str().unwrap(),
    ]);
    args.extend_from_slice(extra);
    let run = voxray(&args);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{extra:?}: {err}");
    serde_json::from_slice(&run.stdout).expect("JSON on stdout")
}

/// A single-file NIfTI-1: the 352-byte header (dims, datatype with its
/// bits per voxel, pixdim[1..4], vox_offset), zeros up to `vox_offset`,
/// then `data`.
pub fn nifti1(
    dims: [i16; 3],
    (datatype, bitpix): (i16, i16),
    pixdim: [f32; 3],
    vox_offset: f32,
    data: &[u8],
) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    let dim = [3, dims[0], dims[1], dims[2], 1, 1, 1, 1];
    for (i, d) in dim.into_iter().enumerate() {
        h[40 + 2 * i..42 + 2 * i].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&datatype.to_le_bytes());
    h[72..74].copy_from_slice(&bitpix.to_le_bytes());
    for (i, p) in [1.0f32, pixdim[0], pixdim[1], pixdim[2]].iter().enumerate() {
        h[76 + 4 * i..80 + 4 * i].copy_from_slice(&p.to_le_bytes());
    }
    h[108..112].copy_from_slice(&vox_offset.to_le_bytes());
    h[344..348].copy_from_slice(b"n+1\0");
    h.resize((vox_offset as usize).max(352), 0);
    h.extend(data);
    h
}

/// A TF for `mode` on `volume`: composite's with transparent stretches (so
/// that bricks really are empty) rising to `top` opacity at the maximum;
/// distance's grey over the box's diagonal; the others' grey over the range.
pub fn tf_for(mode: Mode, volume: &Volume, top: f64) -> TransferFunction {
    let (lo, hi) = volume.value_range();
    match mode {
        Mode::Composite => TransferFunction::from_json(&format!(
            r#"{{"points": [{{"value": {lo}, "rgba": [0, 0, 0, 0]}},
                           {{"value": {}, "rgba": [0.2, 0.4, 0.8, 0]}},
                           {{"value": {}, "rgba": [0.9, 0.7, 0.3, 0.3]}},
                           {{"value": {hi}, "rgba": [1, 1, 1, {top}]}}]}}"#,
            lo + 0.4 * (hi - lo),
            lo + 0.7 * (hi - lo)
        ))
        .unwrap(),
        Mode::Distance => {
            let e = volume.extent();
            TransferFunction::gray(0.0, (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt())
        }
        _ => TransferFunction::gray(lo, hi),
    }
}
