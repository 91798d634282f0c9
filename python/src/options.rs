//! Keywords to command-line tokens: `step=0.5` is `--step=0.5`,
//! `ortho=True` is `--ortho`, `shading=False` is `--shading=off`,
//! `size=(256, 128)` is `--size=256x128`, a sequence is its items joined by
//! commas (nested ones flattened: `crop=((x0, x1), (y0, y1), (z0, z1))`),
//! `None` is the default. The command line's parser then checks them, so a
//! keyword takes exactly what its flag takes.

use std::sync::OnceLock;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};
use voxray::cli::host::{scene_options, SceneOption};
use voxray::render::transfer::{ControlPoint, TransferFunction};

/// What a keyword is for: a frame's camera, a scene, or reading a volume.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Camera,
    Scene,
    Read,
}

/// The camera's keywords: they change between frames of one scene.
const CAMERA: [&str; 13] = [
    "azimuth",
    "elevation",
    "zoom",
    "fov",
    "ortho",
    "view",
    "camera_position",
    "focal_point",
    "up",
    "roll",
    "size",
    "width",
    "height",
];

/// Read options (`voxray.load`).
const READ: [&str; 11] = [
    "dims",
    "dtype",
    "spacing",
    "header_bytes",
    "big_endian",
    "components",
    "component",
    "nan",
    "series",
    "confine_data",
    "downsample",
];

/// Options a `Renderer` fixes when it is made, or that name a volume.
const NOT_PER_FRAME: [&str; 5] = ["device", "validate", "phantom", "phantom_size", "format"];

fn known() -> &'static [SceneOption] {
    static OPTIONS: OnceLock<Vec<SceneOption>> = OnceLock::new();
    OPTIONS.get_or_init(scene_options)
}

pub fn role(id: &str) -> Role {
    if CAMERA.contains(&id) {
        Role::Camera
    } else if READ.contains(&id) {
        Role::Read
    } else {
        Role::Scene
    }
}

/// Keywords spelt as tokens, in the order given; `tf` given as points
/// is taken out as a transfer function.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tokens {
    pub camera: Vec<String>,
    /// Every camera keyword given, as its flag, even where it says "the
    /// default" (None, False): a frame's camera replaces them all.
    pub camera_flags: Vec<String>,
    pub scene: Vec<String>,
    pub read: Vec<String>,
    pub tf: Option<TransferFunction>,
}

impl Tokens {
    /// The tokens of `kwargs`, for a frame (`reading`: false) or a load.
    pub fn of(kwargs: Option<&Bound<'_, PyDict>>, reading: bool) -> PyResult<Tokens> {
        let mut tokens = Tokens::default();
        let Some(kwargs) = kwargs else {
            return Ok(tokens);
        };
        for (key, value) in kwargs.iter() {
            let key: String = key.extract()?;
            let option = known()
                .iter()
                .find(|o| o.id == key)
                .ok_or_else(|| unknown(&key))?;
            let role = role(&key);
            check_place(&key, role, reading)?;
            if role == Role::Camera {
                tokens.camera_flags.push(flag(&key));
            }
            if key == "tf" && !value.is_none() && !is_name(&value) {
                tokens.tf = Some(points(&value)?);
                continue;
            }
            if key == "crop" && !value.is_none() {
                check_crop(&value)?;
            }
            let Some(token) = token(option, &value)? else {
                continue;
            };
            match role {
                Role::Camera => tokens.camera.push(token),
                Role::Scene => tokens.scene.push(token),
                Role::Read => tokens.read.push(token),
            }
        }
        Ok(tokens)
    }
}

/// `--id` of a keyword.
pub fn flag(id: &str) -> String {
    format!("--{}", id.replace('_', "-"))
}

/// `crop` as the command line orders it, flat (`x0, x1, y0, y1, z0, z1`) or
/// per axis (`((x0, x1), (y0, y1), (z0, z1))`); a box as corners
/// (`[[x0, y0, z0], [x1, y1, z1]]`, as `--stats` records it) would flatten
/// to another box, so it is refused.
fn check_crop(value: &Bound<'_, PyAny>) -> PyResult<()> {
    let np = value.py().import("numpy")?;
    let shape: Vec<usize> = np.call_method1("shape", (value,))?.extract()?;
    if shape == [6] || shape == [3, 2] {
        return Ok(());
    }
    Err(PyValueError::new_err(format!(
        "crop is (x0, x1, y0, y1, z0, z1) or ((x0, x1), (y0, y1), (z0, z1)), not of shape {shape:?}"
    )))
}

fn unknown(key: &str) -> PyErr {
    let near = known()
        .iter()
        .map(|o| (strsim::levenshtein(key, &o.id), &o.id))
        .min()
        .filter(|(d, _)| *d <= 3)
        .map_or(String::new(), |(_, n)| format!(" (did you mean '{n}'?)"));
    PyTypeError::new_err(format!("unexpected keyword argument '{key}'{near}"))
}

/// Refuses read options in a frame and frame options in a load.
fn check_place(key: &str, role: Role, reading: bool) -> PyResult<()> {
    let frame_only = !reading && (role == Role::Read || NOT_PER_FRAME.contains(&key));
    if frame_only {
        let home = match key {
            "device" | "validate" | "format" => "voxray.Renderer(volume, ...)",
            "phantom" | "phantom_size" => "voxray.phantom(...)",
            _ => "voxray.load(path, ...)",
        };
        return Err(PyTypeError::new_err(format!(
            "'{key}' is not a frame's option: pass it to {home}"
        )));
    }
    if reading && role != Role::Read {
        return Err(PyTypeError::new_err(format!(
            "'{key}' is not a read option: pass it to Renderer.render"
        )));
    }
    Ok(())
}

/// `--id=VALUE` for `value`, `--id` for a true switch, None when nothing
/// is said (None, a false switch).
fn token(option: &SceneOption, value: &Bound<'_, PyAny>) -> PyResult<Option<String>> {
    let flag = flag(&option.id);
    if value.is_none() {
        return Ok(None);
    }
    if option.switch {
        let on: bool = value
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("'{}' takes True or False", option.id)))?;
        return Ok(on.then_some(flag));
    }
    let text = if option.id == "size" && !value.is_instance_of::<PyString>() {
        items(value)?.join("x")
    } else {
        items(value)?.join(",")
    };
    Ok(Some(format!("{flag}={text}")))
}

/// A value's text: a bool as on/off, a number as Rust writes it (shortest
/// round trip), a string or path as itself, a sequence item by item.
fn items(value: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    if value.is_instance_of::<PyBool>() {
        let on: bool = value.extract()?;
        return Ok(vec![if on { "on" } else { "off" }.into()]);
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(vec![value.extract::<i128>()?.to_string()]);
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(vec![value.extract::<f64>()?.to_string()]);
    }
    if is_name(value) {
        return Ok(vec![text(value)?]);
    }
    if let Ok(iter) = value.try_iter() {
        let mut out = Vec::new();
        for item in iter {
            out.extend(items(&item?)?);
        }
        return Ok(out);
    }
    // numpy scalars and other numbers.
    if let Ok(v) = value.extract::<f64>() {
        return Ok(vec![v.to_string()]);
    }
    Err(PyTypeError::new_err(format!(
        "a keyword's value must be a number, a string, a path or a sequence of them, not {}",
        value.get_type().name()?
    )))
}

/// Whether `value` is a string or an `os.PathLike`.
fn is_name(value: &Bound<'_, PyAny>) -> bool {
    value.is_instance_of::<PyString>() || value.hasattr("__fspath__").unwrap_or(false)
}

fn text(value: &Bound<'_, PyAny>) -> PyResult<String> {
    let os = value.py().import("os")?;
    os.call_method1("fspath", (value,))?.extract()
}

/// `tf=[(value, (r, g, b, a)), ...]`: control points, values ascending.
fn points(value: &Bound<'_, PyAny>) -> PyResult<TransferFunction> {
    let bad = || {
        PyValueError::new_err(
            "tf must be a preset name, a TF file, or a list of (value, (r, g, b, a))",
        )
    };
    let mut points = Vec::new();
    for item in value.try_iter().map_err(|_| bad())? {
        let (value, rgba): (f64, [f64; 4]) = item?.extract().map_err(|_| bad())?;
        points.push(ControlPoint { value, rgba });
    }
    let tf = TransferFunction { points };
    tf.validate().map_err(crate::errors::from_voxray)?;
    Ok(tf)
}
