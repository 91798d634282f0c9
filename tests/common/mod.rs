//! Shared test set-up: a validated GPU context and small scene builders.
#![allow(dead_code)]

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
    let rv = voxray::render::reference::ReferenceVolume::new(
        volume,
        TexelFormat::R32F,
        scene.needs_gradient_texture(),
    );
    let expected = voxray::render::reference::render(&rv, scene, camera, size.0, size.1);
    let (err, _) = max_abs_diff(&frame, &expected);
    (frame, err)
}
