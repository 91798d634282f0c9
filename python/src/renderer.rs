//! `voxray.Renderer`: a volume on the device, rendered frame after frame.
//! A scene is resolved (defaults from the data, the framed box) once per
//! set of scene keywords and reused while only the camera changes.

use std::sync::{Arc, Mutex, MutexGuard, TryLockError};

use numpy::{PyArray1, PyArray3, PyArray4, PyArrayMethods};
use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use voxray::cli::{host, tolerance};
use voxray::cli::{Over, Resolved};
use voxray::render::bricked::Held;
use voxray::render::reference::{self, ReferenceVolume};
use voxray::render::{Camera, Classification, Frame, Gpu, Sampling, Shadows, TexelFormat};
use voxray::vk::MessageLog;
use voxray::volume::histogram::Histogram;

use crate::errors::{from_voxray, to_py};
use crate::options::{role, Role, Tokens};
use crate::volume::Volume;

/// The last resolved scene and what it was resolved from.
struct Cached {
    /// Scene tokens, the camera flags given (not their values), the TF.
    key: (Vec<String>, Vec<String>, Option<String>),
    resolved: Resolved,
}

/// A volume uploaded once to a Vulkan device (`device`: an index or a name
/// fragment, as `--device`), with `format` its texel format on the device
/// and `validate` Vulkan's validation layers on. With `device_memory`
/// (bytes, or a size such as "256MiB", as `--device-memory`), or when the
/// device cannot hold the volume, each frame renders it in pieces instead.
///
/// One frame at a time: a call from a second thread while one renders
/// raises `RuntimeError` (use a Renderer per thread).
#[pyclass(module = "voxray", frozen)]
pub struct Renderer {
    state: Mutex<State>,
    volume: Py<Volume>,
}

/// What frames change: the device's resources, the scene cache.
struct State {
    // Declared before `gpu`: dropped first.
    inner: Held,
    gpu: Gpu,
    log: Option<MessageLog>,
    histogram: Option<Histogram>,
    cached: Option<Cached>,
    stats: Vec<String>,
}

/// The flag of a `--flag=value` token.
fn flag(token: &str) -> &str {
    token.split_once('=').map_or(token, |(f, _)| f)
}

/// What a camera's keyword replaces of the call's besides itself, so that
/// no camera meets the command line's conflicts with the call's keywords:
/// angles replace a view or position, a position angles and a view, a view
/// angles, a position and the perspective's settings.
const REPLACES: [(&str, &[&str]); 5] = [
    ("--azimuth", &["--view", "--camera-position"]),
    ("--elevation", &["--view", "--camera-position"]),
    (
        "--view",
        &[
            "--azimuth",
            "--elevation",
            "--camera-position",
            "--focal-point",
            "--up",
            "--ortho",
            "--fov",
        ],
    ),
    ("--camera-position", &["--view", "--azimuth", "--elevation"]),
    ("--focal-point", &["--view"]),
];

/// `base`'s camera tokens with every camera keyword `view` names replaced
/// by its tokens (one that says None or False drops the base's), and what
/// the keywords it gives a value replace (`REPLACES`) dropped.
fn merged(base: &[String], view: &Tokens) -> Vec<String> {
    let given: Vec<&str> = view.camera.iter().map(|t| flag(t)).collect();
    let gone = |f: &str| {
        view.camera_flags.iter().any(|g| g == f)
            || REPLACES
                .iter()
                .any(|(by, what)| given.contains(by) && what.contains(&f))
    };
    let replaced = |t: &&String| gone(flag(t));
    base.iter()
        .filter(|t| !replaced(t))
        .chain(&view.camera)
        .cloned()
        .collect()
}

/// A byte count: an int, or a size such as "256MiB" (`--device-memory`'s).
fn bytes(value: &Bound<'_, PyAny>) -> PyResult<u64> {
    let text = if value.is_instance_of::<pyo3::types::PyBool>() {
        None
    } else if let Ok(n) = value.extract::<i128>() {
        Some(n.to_string())
    } else {
        value.extract::<String>().ok()
    };
    let Some(text) = text else {
        return Err(PyTypeError::new_err(
            "device_memory is bytes (an int) or a size such as '256MiB'",
        ));
    };
    voxray::cli::parse_bytes(&text)
        .map_err(|e| PyValueError::new_err(format!("device_memory: {e}")))
}

/// `e` said of camera `i` of a `render_many`, of the same exception type.
fn in_camera(py: Python<'_>, i: usize, e: PyErr) -> PyErr {
    let message = format!("camera {i}: {}", e.value(py));
    match e.get_type(py).call1((message.clone(),)) {
        Ok(value) => PyErr::from_value(value),
        Err(_) => PyValueError::new_err(message),
    }
}

/// A pixel as returned: premultiplied linear RGBA, or opaque over
/// `background` when one is given.
fn over(p: [f64; 4], background: Option<[f64; 3]>) -> [f64; 4] {
    let Some(b) = background else { return p };
    let c = |i: usize| p[i] + (1.0 - p[3]) * b[i];
    [c(0), c(1), c(2), 1.0]
}

/// Appends `frame`'s pixels (over `background`) to `out`, reserved first:
/// a stack of frames grown by doubling would copy and first-touch its
/// pages twice over (36 DRRs of 256²: 38 MB).
fn push_pixels(out: &mut Vec<f32>, frame: &Frame, background: Option<[f64; 3]>) {
    let over = |p: &[f32; 4]| over(p.map(f64::from), background).map(|c| c as f32);
    out.reserve(4 * frame.pixels.len());
    out.extend(frame.pixels.iter().flat_map(over));
}

#[pymethods]
impl Renderer {
    #[new]
    #[pyo3(signature = (volume, device=None, format=None, validate=false, device_memory=None))]
    fn new(
        py: Python<'_>,
        volume: Py<Volume>,
        device: Option<&Bound<'_, PyAny>>,
        format: Option<&str>,
        validate: bool,
        device_memory: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Renderer> {
        let budget = device_memory.map(bytes).transpose()?;
        let device = device.map(|d| d.str().map(|s| s.to_string())).transpose()?;
        let format = format
            .map(|f| {
                TexelFormat::parse(f).ok_or_else(|| {
                    let names: Vec<&str> = TexelFormat::ALL.iter().map(|t| t.name()).collect();
                    PyValueError::new_err(format!("format '{f}': one of {}", names.join(", ")))
                })
            })
            .transpose()?;
        let data = Arc::clone(&volume.get().inner);
        let (gpu, inner) = py
            .detach(|| {
                let gpu = Gpu::new(validate, device.as_deref())?;
                let inner = Held::new(&gpu, &data, format, budget)?;
                Ok((gpu, inner))
            })
            .map_err(from_voxray)?;
        let log = validate.then(|| gpu.message_log());
        let state = State {
            inner,
            gpu,
            log,
            histogram: None,
            cached: None,
            stats: Vec::new(),
        };
        Ok(Renderer {
            state: Mutex::new(state),
            volume,
        })
    }

    /// One frame: keywords are `voxray render`'s options (see the module's
    /// help); returns an `(H, W, 4)` float32 array, row 0 the top.
    #[pyo3(signature = (**options))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let tokens = Tokens::of(options, false)?;
        let (data, (w, h)) =
            self.state()?
                .frames(py, self.volume.get(), &tokens, &[Tokens::default()])?;
        PyArray1::from_vec(py, data).reshape([h as usize, w as usize, 4])
    }

    /// A frame per camera (each a dict of camera keywords: `azimuth`,
    /// `elevation`, `zoom`, `fov`, `ortho`, `view`, `camera_position`,
    /// `focal_point`, `up`, `roll`, `size`, `width`, `height`) over the
    /// scene the other keywords describe: an `(N, H, W, 4)` array.
    #[pyo3(signature = (cameras, **options))]
    fn render_many<'py>(
        &self,
        py: Python<'py>,
        cameras: &Bound<'py, PyAny>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray4<f32>>> {
        let tokens = Tokens::of(options, false)?;
        let mut views = Vec::new();
        for (i, camera) in cameras.try_iter()?.enumerate() {
            let camera = camera?;
            let camera = camera
                .cast::<PyDict>()
                .map_err(|_| PyTypeError::new_err("each camera is a dict of camera keywords"))?;
            let view = Tokens::of(Some(camera), false).map_err(|e| in_camera(py, i, e))?;
            let not_camera = camera
                .keys()
                .iter()
                .filter_map(|k| k.extract::<String>().ok())
                .find(|k| role(k) != Role::Camera);
            if let Some(key) = not_camera {
                return Err(PyTypeError::new_err(format!(
                    "camera {i}: '{key}' is not a camera keyword: give it to render_many itself"
                )));
            }
            views.push(view);
        }
        if views.is_empty() {
            return Err(PyValueError::new_err(
                "render_many needs at least one camera",
            ));
        }
        let n = views.len();
        let (data, (w, h)) = self
            .state()?
            .frames(py, self.volume.get(), &tokens, &views)?;
        PyArray1::from_vec(py, data).reshape([n, h as usize, w as usize, 4])
    }

    /// The frame `render(**options)` gives, made by voxray's f64 CPU
    /// reference marcher from the same stored texels (slow: for tests and
    /// error measurement): an `(H, W, 4)` float64 array.
    #[pyo3(signature = (**options))]
    fn reference<'py>(
        &self,
        py: Python<'py>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let tokens = Tokens::of(options, false)?;
        let volume = self.volume.get();
        let (plan, format) = {
            let mut state = self.state()?;
            let plan = state.plan(volume, &tokens, &Tokens::default())?;
            (plan, state.inner.format())
        };
        if plan.tolerance.is_some() {
            return Err(PyValueError::new_err(
                "the reference renders the scene as given: tolerance chooses for render()",
            ));
        }
        let s = &plan.scene;
        if s.shadows != Shadows::Off
            || s.tf2d.is_some()
            || s.classification != Classification::Post
            || s.sampling != Sampling::Ray
        {
            return Err(PyValueError::new_err(
                "the reference models post-classified 1D TFs sampled along rays without shadows: \
                 shadows, tf2d, classification and sampling keep their defaults here (the head \
                 preset defaults to classification='preint': pass classification='post')",
            ));
        }
        let (w, h) = plan.size;
        let data = &volume.inner;
        let pixels = py.detach(|| {
            let rv = ReferenceVolume::for_scene(data, format, &plan.scene);
            reference::render(&rv, &plan.scene, &plan.camera, w, h)
        });
        let flat: Vec<f64> = pixels
            .iter()
            .flat_map(|p| over(*p, plan.background))
            .collect();
        PyArray1::from_vec(py, flat).reshape([h as usize, w as usize, 4])
    }

    /// The last call's frames' statistics (as `--stats` writes them), one
    /// JSON object each.
    fn last_stats(&self) -> PyResult<Vec<String>> {
        Ok(self.state()?.stats.clone())
    }

    /// The device's name.
    #[getter]
    fn device(&self) -> PyResult<String> {
        Ok(self.state()?.gpu.info().name.clone())
    }

    /// The texel format of the volume on the device.
    #[getter]
    fn format(&self) -> PyResult<&'static str> {
        Ok(self.state()?.inner.format().name())
    }

    /// The volume this renderer holds.
    #[getter]
    fn volume(&self, py: Python<'_>) -> Py<Volume> {
        self.volume.clone_ref(py)
    }
}

impl Renderer {
    fn state(&self) -> PyResult<MutexGuard<'_, State>> {
        self.state.try_lock().map_err(|e| match e {
            TryLockError::WouldBlock => {
                PyRuntimeError::new_err("this Renderer is rendering in another thread")
            }
            TryLockError::Poisoned(_) => PyRuntimeError::new_err("this Renderer failed mid-frame"),
        })
    }
}

/// One frame's scene, camera and size, and the background to lay it over.
struct Plan {
    scene: voxray::render::Scene,
    camera: Camera,
    size: (u32, u32),
    background: Option<[f64; 3]>,
    /// What `--stats` says of the frame beyond its own statistics: the
    /// resolved parameters (this camera's), the defaults chosen.
    record: serde_json::Value,
    /// `tolerance=E`: the settings are chosen on the first frame's camera.
    tolerance: Option<f64>,
}

impl State {
    /// The plan of a frame: the scene of `tokens` (resolved, or found
    /// cached) seen by the camera of `view`'s tokens over `tokens`' own.
    fn plan(&mut self, volume: &Volume, tokens: &Tokens, view: &Tokens) -> PyResult<Plan> {
        let camera = merged(&tokens.camera, view);
        let line: Vec<String> = tokens.scene.iter().chain(&camera).cloned().collect();
        let (args, given) = host::parse_scene(&line).map_err(|e| to_py(&e))?;
        let resolved = self.resolved(volume, tokens, &camera, (&args, &given))?;
        let scene = resolved.scene.clone();
        let target = resolved.camera.target;
        let mut parameters = resolved.resolved.clone();
        let chosen = resolved.chosen.clone();
        let (camera, size) =
            host::frame(&args, target, volume.inner.extent()).map_err(|e| to_py(&e))?;
        parameters["camera"] = host::camera_json(&camera, &args);
        parameters["size"] = serde_json::json!([size.0, size.1]);
        let background = given.has("background").then_some(args.background);
        Ok(Plan {
            scene,
            camera,
            size,
            background,
            record: serde_json::json!({ "resolved": parameters, "chose": chosen }),
            tolerance: args.tolerance,
        })
    }

    /// A frame per view: every frame's pixels, and their one size.
    fn frames(
        &mut self,
        py: Python<'_>,
        volume: &Volume,
        tokens: &Tokens,
        views: &[Tokens],
    ) -> PyResult<(Vec<f32>, (u32, u32))> {
        // Every camera checked before the first frame (named when several).
        let name = |i: usize, e: PyErr| {
            if views.len() > 1 {
                in_camera(py, i, e)
            } else {
                e
            }
        };
        let plans = views
            .iter()
            .enumerate()
            .map(|(i, view)| self.plan(volume, tokens, view).map_err(|e| name(i, e)))
            .collect::<PyResult<Vec<Plan>>>()?;
        let size = plans.first().map_or((0, 0), |p| p.size);
        if plans.iter().any(|p| p.size != size) {
            return Err(PyValueError::new_err(
                "every camera of render_many must give frames of one size",
            ));
        }
        let mut plans = plans;
        if let Some((e, first)) = plans.first().and_then(|p| Some((p.tolerance?, p))) {
            // One choice for every frame, as `voxray render --orbit` makes it.
            let inner = self.inner.whole().ok_or_else(|| {
                PyValueError::new_err("tolerance chooses for a volume held whole, not in pieces")
            })?;
            let choice = py
                .detach(|| {
                    tolerance::choose(inner, &first.scene, &first.camera, first.size, e, None)
                })
                .map_err(|e| to_py(&e))?;
            let record =
                serde_json::to_value(&choice).map_err(|e| PyValueError::new_err(e.to_string()))?;
            for plan in &mut plans {
                plan.scene = choice.scene.clone();
                plan.record["tolerance"] = record.clone();
            }
        }
        let pixels = size.0 as usize * size.1 as usize;
        let mut out = Vec::new();
        out.try_reserve_exact(plans.len() * 4 * pixels)
            .map_err(|_| {
                PyMemoryError::new_err(format!("{} frames of {pixels} pixels", plans.len()))
            })?;
        self.stats.clear();
        for plan in plans {
            let (inner, gpu, data) = (&mut self.inner, &self.gpu, &*volume.inner);
            let view = (&plan.scene, &plan.camera);
            let (frame, stats, pieces) = py
                .detach(|| inner.render(gpu, data, view, plan.size))
                .map_err(from_voxray)?;
            if let Some(log) = &self.log {
                Gpu::check_validation(log).map_err(from_voxray)?;
            }
            push_pixels(&mut out, &frame, plan.background);
            let json_error = |e: serde_json::Error| PyValueError::new_err(e.to_string());
            let mut stats = serde_json::to_value(&stats).map_err(json_error)?;
            stats["resolved"] = plan.record["resolved"].clone();
            stats["chose"] = plan.record["chose"].clone();
            stats["pieces"] = serde_json::json!(pieces);
            if let Some(choice) = plan.record.get("tolerance") {
                stats["tolerance"] = choice.clone();
            }
            self.stats.push(stats.to_string());
        }
        Ok((out, size))
    }

    /// The resolved scene of `tokens`: the cached one when the scene's
    /// tokens, the camera flags given and the TF are the same.
    fn resolved(
        &mut self,
        volume: &Volume,
        tokens: &Tokens,
        camera: &[String],
        (args, given): (&voxray::cli::SceneArgs, &voxray::cli::Given),
    ) -> PyResult<&Resolved> {
        let flags = camera.iter().map(|t| flag(t).to_string()).collect();
        let tf = tokens.tf.as_ref().map(|tf| tf.to_json());
        let key = (tokens.scene.clone(), flags, tf);
        if self.cached.as_ref().is_none_or(|c| c.key != key) {
            let data: &voxray::volume::Volume = &volume.inner;
            let histogram = self.histogram.get_or_insert_with(|| Histogram::of(data));
            let over = Over {
                volume: data,
                share: &voxray::volume::Alone,
                histogram,
                phantom: volume.phantom,
                tf: tokens.tf.as_ref(),
            };
            let resolved = voxray::cli::resolve(args, given, &over).map_err(|e| to_py(&e))?;
            self.cached = Some(Cached { key, resolved });
        }
        match &self.cached {
            Some(c) => Ok(&c.resolved),
            None => Err(PyValueError::new_err("no scene resolved")),
        }
    }
}
