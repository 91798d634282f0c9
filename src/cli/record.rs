//! What `--stats` and a PNG's parameters record of a scene: every
//! parameter after defaults, enough to render the same image again.

use serde_json::json;

use super::args::Fit;
use super::defaults::Defaults;
use super::SceneArgs;
use crate::render::{Camera, Classification, Mode, Scene};

/// The scene's parameters after defaults, as `--stats` records them: enough
/// to render the same image again.
pub(super) fn resolved(
    args: &SceneArgs,
    d: &Defaults,
    (scene, camera): (&Scene, &Camera),
    size: (u32, u32),
) -> serde_json::Value {
    let l = scene.lighting;
    let tf2d = args.tf2d.is_some();
    json!({
        "version": env!("CARGO_PKG_VERSION"),
        "mode": scene.mode.name(),
        "tf": (!tf2d).then_some(&d.tf_name),
        "tf_points": (!tf2d).then_some(&scene.tf.points),
        "tf2d": args.tf2d,
        "window": [d.window.0, d.window.1],
        "iso": matches!(scene.mode, Mode::Iso | Mode::Distance).then_some(scene.iso),
        "step": scene.step,
        "early_exit": scene.early_exit,
        "size": [size.0, size.1],
        "background": args.background,
        "shading": scene.shading,
        "lighting": {
            "ambient": l.ambient, "diffuse": l.diffuse, "specular": l.specular,
            "shininess": l.shininess, "toward_light": l.toward_light,
        },
        "shadows": scene.shadows.name(),
        "gradients": scene.gradients.name(),
        "gradient_opacity": scene.gradient_opacity,
        "classification": scene.classification.name(),
        "tf_entries": (!tf2d).then_some(scene.tables.tf),
        "preint_entries": (scene.classification == Classification::Preint)
            .then_some(scene.tables.preint),
        "compositing": scene.compositing.name(),
        "sampling": scene.sampling.name(),
        "integration": scene.integration.name(),
        "jitter": scene.jitter,
        "crop": scene.crop,
        "slab": scene.slab,
        "camera": camera_json(camera, args.fit),
    })
}

/// A camera as `--stats` and a PNG's parameters record it.
pub(super) fn camera_json(camera: &Camera, fit: Fit) -> serde_json::Value {
    json!({
        "azimuth": camera.azimuth, "elevation": camera.elevation, "zoom": camera.zoom,
        "fov": camera.fov, "orthographic": camera.orthographic,
        "view": camera.view.map(|v| v.name()),
        "fit": format!("{fit:?}").to_lowercase(), "target": camera.target,
        "position": camera.position, "focal_point": camera.focal, "up": camera.up,
        "roll": camera.roll,
    })
}
