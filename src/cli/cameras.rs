//! The cameras of many frames: `--orbit N` around the vertical axis, or a
//! `--cameras` path file, each camera over the command line's own.

use anyhow::{bail, Context, Result};
use serde::Deserialize;

use super::{RenderArgs, SceneArgs};
use crate::render::ViewAxis;

/// The most bytes a camera path file may have.
const CAMERAS_CAP: u64 = 16 << 20;

/// A camera of a path file: the command line's camera options, each one
/// optional (what a camera leaves out is the command line's).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct View {
    pub azimuth: Option<f64>,
    pub elevation: Option<f64>,
    pub zoom: Option<f64>,
    pub fov: Option<f64>,
    pub ortho: Option<bool>,
    pub view: Option<String>,
    pub camera_position: Option<[f64; 3]>,
    pub focal_point: Option<[f64; 3]>,
    pub up: Option<[f64; 3]>,
    pub roll: Option<f64>,
}

impl View {
    /// `args` seen by this camera. A camera's angles replace an inherited
    /// view or position, its view an inherited position, focal point and
    /// up; a camera may not give a view with angles, a position or an up,
    /// nor a fov to an orthographic camera. (A position with angles: the
    /// position wins, as on the command line's `Camera`.)
    pub fn apply(&self, args: &SceneArgs) -> Result<SceneArgs> {
        let angles = self.azimuth.is_some() || self.elevation.is_some();
        let placed = self.camera_position.is_some() || self.focal_point.is_some();
        if self.view.is_some() && (angles || placed || self.up.is_some()) {
            bail!("a camera gives a view and angles or a position: a view is one of its own");
        }
        let mut a = args.clone();
        if angles {
            (a.view, a.camera_position) = (None, None);
        }
        if let Some(name) = &self.view {
            let axis = ViewAxis::parse(name)
                .with_context(|| format!("camera view '{name}' is not an axis view"))?;
            (a.view, a.camera_position, a.focal_point, a.up) = (Some(axis), None, None, None);
        }
        if placed {
            a.view = None;
        }
        let set = |to: &mut f64, from: Option<f64>| *to = from.unwrap_or(*to);
        set(&mut a.azimuth, self.azimuth);
        set(&mut a.elevation, self.elevation);
        set(&mut a.zoom, self.zoom);
        set(&mut a.fov, self.fov);
        set(&mut a.roll, self.roll);
        a.ortho = self.ortho.unwrap_or(a.ortho);
        a.camera_position = self.camera_position.or(a.camera_position);
        a.focal_point = self.focal_point.or(a.focal_point);
        a.up = self.up.or(a.up);
        if self.fov.is_some() && a.ortho {
            bail!("a camera gives fov to an orthographic camera: it has no effect there");
        }
        Ok(a)
    }
}

/// The frames' cameras: `--orbit`'s, the `--cameras` file's, or the
/// command line's own.
pub fn views(args: &RenderArgs) -> Result<Vec<View>> {
    if let Some(n) = args.orbit {
        let start = args.scene.azimuth;
        return Ok((0..n)
            .map(|i| View {
                azimuth: Some(start + 360.0 * i as f64 / n as f64),
                ..View::default()
            })
            .collect());
    }
    let Some(path) = &args.cameras else {
        return Ok(vec![View::default()]);
    };
    let text = crate::input::read_text(path, CAMERAS_CAP)?;
    let mut parser = serde_json::Deserializer::from_str(&text);
    let views: Vec<View> = serde_path_to_error::deserialize(&mut parser).map_err(|e| {
        anyhow::anyhow!(
            "{}: a camera path is a JSON list of cameras ({e})",
            path.display()
        )
    })?;
    if views.is_empty() {
        bail!("{}: the camera path lists no camera", path.display());
    }
    Ok(views)
}
