//! The `voxray` binary's commands.

/// `println!` that reports a failed write (a closed pipe, a full disk) as
/// an error instead of panicking; `main` exits quietly on a closed pipe.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_line(format_args!($($arg)*))?
    };
}

mod args;
mod named;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde_json::json;

mod bench;
mod sweep;
mod sweep_chart;
mod tf_plot;

pub use args::{
    BenchArgs, Cli, Command, Light, OnOff, ReadArgs, Reference, RenderArgs, SceneArgs, Skip,
    SweepArgs,
};
use voxray::render::tf2d::TransferFunction2D;
use voxray::render::{
    Camera, Gpu, Gradients, Lighting, Mode, OutputKind, Renderer, Scene, TexelFormat,
    TransferFunction,
};
use voxray::vk::Limits;
use voxray::volume::histogram::Histogram;
use voxray::volume::{Phantom, RawLayout, ReadOptions, SizeLimit, Volume};

/// Writes one line to standard output.
pub fn write_line(line: std::fmt::Arguments) -> Result<()> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{line}")
        .and_then(|()| stdout.flush())
        .map_err(|e| StdoutError(e).into())
}

/// A failed write to standard output, said once.
#[derive(Debug)]
pub struct StdoutError(std::io::Error);

impl std::fmt::Display for StdoutError {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let message = voxray::output::io_message(&self.0);
        write!(f, "writing to standard output: {message}")
    }
}

impl std::error::Error for StdoutError {}

/// Whether `e` is a write to a reader that went away (`voxray info | head -1`).
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.downcast_ref::<StdoutError>()
        .is_some_and(|s| s.0.kind() == std::io::ErrorKind::BrokenPipe)
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render(args) => render(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Info { volume, read } => info(&volume, &read),
        Command::Devices => devices(),
        Command::Tf {
            tf,
            window,
            output,
            volume,
            read,
        } => write_tf(&tf, window, output.as_deref(), volume.as_deref(), &read),
    }
}

fn read_options(read: &ReadArgs) -> Result<ReadOptions> {
    let layout = match (read.dims, read.dtype) {
        (None, None) => None,
        (Some(dims), Some(dtype)) => Some(RawLayout {
            dims,
            dtype,
            spacing: read.spacing.unwrap_or([1.0; 3]),
            header_bytes: read.header_bytes,
            big_endian: read.big_endian,
            components: read.components,
        }),
        _ => bail!("--dims and --dtype go together"),
    };
    Ok(ReadOptions {
        layout,
        component: read.component,
        nan: read.nan,
        series: read.series.clone(),
        limit: None,
        confine_data: read.confine_data,
    })
}

fn read_volume(path: &Path, read: &ReadArgs, limit: Option<SizeLimit>) -> Result<Volume> {
    let options = ReadOptions {
        limit,
        ..read_options(read)?
    };
    let mut volume = Volume::read(path, &options)?;
    if let (Some(spacing), None) = (read.spacing, options.layout) {
        volume.spacing = spacing;
    }
    Ok(volume)
}

/// What the device (and the host) can hold of this scene's volume, known
/// before it is read.
fn size_limit(args: &SceneArgs, device: &Limits) -> SizeLimit {
    let gradients = args.gradients == Gradients::Texture
        && Scene::samples_gradients(
            args.mode,
            args.shading == OnOff::On,
            args.gradient_opacity.is_some(),
            args.tf2d.is_some(),
        );
    let host_voxels = voxray::input::available_memory().map_or(u64::MAX, |bytes| {
        bytes / voxray::volume::HOST_BYTES_PER_VOXEL
    });
    SizeLimit {
        downsample: args.downsample,
        host_voxels,
        ..voxray::render::texels::size_limit(device, args.format, gradients)
    }
}

fn load(args: &SceneArgs, limit: SizeLimit) -> Result<(Volume, Option<(Phantom, u32)>)> {
    if let Some(path) = &args.volume {
        if args.phantom.is_some() {
            bail!("give either a VOLUME file or --phantom, not both");
        }
        return Ok((read_volume(path, &args.read, Some(limit))?, None));
    }
    let phantom = args.phantom.unwrap_or(Phantom::Head);
    let n = args.phantom_size.unwrap_or(phantom.default_size());
    let label = format!("--phantom {} --phantom-size {n}", phantom.name());
    limit.check([n; 3]).context(label)?;
    Ok((phantom.generate(n)?, Some((phantom, n))))
}

/// What a scene shows when the user says nothing: the TF (and its window)
/// and the iso value, chosen from the data's histogram, with why.
pub struct Defaults {
    pub tf: TransferFunction,
    /// The TF's name (a preset) or file, as `--stats` reports it.
    pub tf_name: String,
    pub window: (f64, f64),
    pub iso: f64,
    /// What was derived rather than given, one phrase each.
    pub chosen: Vec<String>,
}

/// Whether values look like CT in Hounsfield units: air near −1000 and
/// bone or contrast above +300 both present.
fn looks_like_ct(h: &Histogram) -> bool {
    h.lo <= -900.0 && h.lo >= -3100.0 && h.percentile(0.999) >= 300.0
}

fn defaults(
    args: &SceneArgs,
    mode: Mode,
    volume: &Volume,
    phantom: Option<Phantom>,
) -> Result<Defaults> {
    let h = Histogram::of(volume);
    let mut chosen = Vec::new();
    let robust = (h.percentile(0.005), h.percentile(0.995));
    let robust = if robust.1 > robust.0 {
        robust
    } else {
        volume.value_range()
    };
    let ct = looks_like_ct(&h);
    let tf_name = match (args.tf.as_deref(), mode, phantom) {
        (Some(name), _, _) => name.to_string(),
        (None, Mode::Iso, _) => "white".into(),
        (None, Mode::Composite, Some(Phantom::Head)) => "head".into(),
        (None, Mode::Composite, None) if ct => {
            chosen.push("--tf ct-bone (values look like CT in HU)".into());
            "ct-bone".into()
        }
        _ => "gray".into(),
    };
    let window = match (args.window, mode) {
        (Some([lo, hi]), _) => (lo, hi),
        (None, Mode::Distance) => {
            let e = volume.extent();
            (0.0, (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt())
        }
        // A composite ramp starts where the object does (Otsu's split of
        // background from foreground), else it fogs the whole box.
        (None, Mode::Composite) if tf_name == "gray" && phantom.is_none() => {
            let w = (h.otsu(), robust.1);
            let w = if w.1 > w.0 { w } else { robust };
            chosen.push(format!(
                "--window {:.6},{:.6} (Otsu threshold to the 99.5th percentile)",
                w.0, w.1
            ));
            w
        }
        // A MIP shows ray maxima, a MinIP minima: the window keeps the far
        // end of the range (no saturated plateau) and drops outliers at the
        // near one; an average (a DRR) spans the bulk of the values.
        (None, Mode::Mip | Mode::Minip | Mode::Average) if phantom.is_none() => {
            let (w, why) = match mode {
                Mode::Mip => ((robust.0, h.hi), "0.5th percentile to the maximum"),
                Mode::Minip => ((h.lo, robust.1), "minimum to the 99.5th percentile"),
                _ => (robust, "0.5th to 99.5th percentile"),
            };
            chosen.push(format!("--window {:.6},{:.6} ({why})", w.0, w.1));
            w
        }
        (None, _) => volume.value_range(),
    };
    let iso = match (args.iso, volume.natural_iso) {
        (Some(v), _) | (None, Some(v)) => v,
        (None, None) => {
            let v = h.otsu();
            if matches!(mode, Mode::Iso | Mode::Distance) {
                chosen.push(format!("--iso {v:.6} (Otsu threshold)"));
            }
            v
        }
    };
    let tf = resolve_tf(&tf_name, window)?;
    Ok(Defaults {
        tf,
        tf_name,
        window,
        iso,
        chosen,
    })
}

/// A preset by name, else a JSON file.
fn resolve_tf(name: &str, window: (f64, f64)) -> Result<TransferFunction> {
    if let Some(tf) = TransferFunction::preset(name, window) {
        return Ok(tf);
    }
    // A file, perhaps with #NAME picking one entry of a presets file.
    let file = tf_file(name);
    if file.extension().is_some_and(|e| e == "json" || e == "xml") || file.exists() {
        return Ok(TransferFunction::load(Path::new(name))?);
    }
    let names: Vec<_> = voxray::render::transfer::preset_names()
        .into_iter()
        .map(|p| p.0)
        .collect();
    bail!(
        "--tf '{name}' is neither a preset ({}) nor a TF file (voxray or ParaView JSON, Slicer presets.xml#NAME)",
        names.join(", ")
    )
}

fn camera(args: &SceneArgs) -> Result<Camera> {
    if !(args.zoom.is_finite() && args.zoom > 0.0) {
        bail!("--zoom must be positive");
    }
    if !(args.fov > 0.0 && args.fov < 180.0) {
        bail!("--fov must be in (0, 180) degrees");
    }
    Ok(Camera {
        azimuth: args.azimuth,
        elevation: args.elevation,
        zoom: args.zoom,
        fov: args.fov,
        orthographic: args.ortho,
        view: args.view,
    })
}

/// A scene ready to render: everything a user can get wrong is checked
/// here, before the GPU does any work.
pub struct Prepared {
    pub volume: Volume,
    /// The file, or the phantom, for messages.
    pub label: String,
    pub scene: Scene,
    pub camera: Camera,
    pub size: (u32, u32),
    pub format: Option<TexelFormat>,
    /// Wall time to read (and downsample) the volume, or build the phantom.
    pub read_ms: f64,
    /// The phantom and its size, when the volume is one.
    pub phantom: Option<(Phantom, u32)>,
    /// Every parameter as resolved (defaults filled in), for `--stats`.
    pub resolved: serde_json::Value,
    /// The reader's warnings, then the defaults chosen (unless `--quiet`),
    /// for [`Prepared::tell`] once the command's checks have passed.
    pub notes: Vec<String>,
}

impl Prepared {
    /// Prints the notes on stderr, one line each.
    pub fn tell(&self) {
        for note in &self.notes {
            eprintln!("voxray: {note}");
        }
    }
}

/// The reader's warnings of `volume` on stderr (`info`, `tf`).
fn warn(volume: &Volume) {
    for warning in &volume.warnings {
        eprintln!("voxray: warning: {warning}");
    }
}

/// The scene's parameters after defaults, as `--stats` records them: enough
/// to render the same image again.
fn resolved(
    args: &SceneArgs,
    d: &Defaults,
    camera: &Camera,
    size: (u32, u32),
) -> serde_json::Value {
    json!({
        "version": env!("CARGO_PKG_VERSION"),
        "mode": args.mode.name(),
        "tf": d.tf_name,
        "tf_points": d.tf.points,
        "window": [d.window.0, d.window.1],
        "iso": d.iso,
        "step": args.step,
        "size": [size.0, size.1],
        "camera": {
            "azimuth": camera.azimuth,
            "elevation": camera.elevation,
            "zoom": camera.zoom,
            "fov": camera.fov,
            "orthographic": camera.orthographic,
            "view": camera.view.map(|v| v.name()),
        },
    })
}

/// `--size` with a missing side filled in: an axis view's face keeps its
/// shape (square pixels), an orbit's frame is square.
fn image_size(size: (Option<u32>, Option<u32>), camera: &Camera, extent: [f64; 3]) -> (u32, u32) {
    let (face_w, face_h) = camera.view.map_or((1.0, 1.0), |v| v.face(extent));
    let side = |n: u32, ratio: f64| (n as f64 * ratio).round().clamp(1.0, u32::MAX as f64) as u32;
    match size {
        (Some(w), Some(h)) => (w, h),
        (Some(w), None) => (w, side(w, face_h / face_w)),
        (None, Some(h)) => (side(h, face_w / face_h), h),
        (None, None) => (512, 512),
    }
}

/// The device a scene renders on, with validation when asked.
pub fn open_gpu(args: &SceneArgs) -> Result<Gpu> {
    let validate = args.validate || std::env::var("VOXRAY_VALIDATE").is_ok_and(|v| v == "1");
    Ok(Gpu::new(validate, args.device.as_deref())?)
}

/// Reads the volume (refused from its header when `gpu` cannot hold it)
/// and resolves the scene.
pub fn prepare(args: &SceneArgs, gpu: &Gpu) -> Result<Prepared> {
    let mode = args.mode;
    let camera = camera(args)?;
    let started = std::time::Instant::now();
    let (volume, phantom) = load(args, size_limit(args, &gpu.limits()))?;
    let volume = volume.downsample(args.downsample)?;
    let d = defaults(args, mode, &volume, phantom.map(|(p, _)| p))?;
    let (tf, iso) = (d.tf.clone(), d.iso);
    // Measured on lavapipe: skipping pays where empty bricks are static
    // (composite, iso, distance, average); for MIP/MinIP the per-brick
    // bookkeeping cost more than the samples it saved (README, performance).
    let skip = match args.skip {
        Skip::On => true,
        Skip::Off => false,
        Skip::Auto => !matches!(mode, Mode::Mip | Mode::Minip),
    };
    let scene = Scene {
        mode,
        tf,
        step: args.step,
        iso,
        shading: args.shading == OnOff::On,
        lighting: Lighting {
            ambient: args.ambient,
            diffuse: args.diffuse,
            specular: args.specular,
            shininess: args.shininess,
            toward_light: match args.light {
                Light::Headlight => None,
                Light::Toward(dir) => Some(dir),
            },
        },
        early_exit: args.early_exit,
        skip,
        brick: args.brick,
        jitter: args.jitter,
        gradient_opacity: args.gradient_opacity,
        compositing: args.compositing,
        classification: args.classification,
        sampling: args.sampling,
        shadows: args.shadows,
        gradients: args.gradients,
        tf2d: args
            .tf2d
            .as_deref()
            .map(TransferFunction2D::load)
            .transpose()?
            .map(std::sync::Arc::new),
        refine: args.refine,
    };
    scene.validate()?;
    let label = match &args.volume {
        Some(path) => path.display().to_string(),
        None => format!("phantom {}", args.phantom.unwrap_or(Phantom::Head).name()),
    };
    let size = image_size(args.size, &camera, volume.extent());
    let resolved = resolved(args, &d, &camera, size);
    let mut notes: Vec<String> = volume
        .warnings
        .iter()
        .map(|w| format!("warning: {w}"))
        .collect();
    if !args.quiet {
        notes.extend(d.chosen.iter().map(|c| format!("chose {c}")));
    }
    Ok(Prepared {
        resolved,
        notes,
        volume,
        label,
        scene,
        camera,
        size,
        format: args.format,
        read_ms: started.elapsed().as_secs_f64() * 1e3,
        phantom,
    })
}

/// The files a scene names: the volume, TF files (without a `#NAME`
/// suffix). The files a reader finds through them (a data file, a sidecar,
/// slices) are in `Volume::files` once read.
fn inputs(args: &SceneArgs) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = args.volume.iter().cloned().collect();
    files.retain(|f| f.is_file());
    files.extend(args.tf.iter().map(|t| tf_file(t)).filter(|p| p.is_file()));
    files.extend(args.tf2d.iter().cloned());
    files
}

/// The file a `--tf` names: the value, less a `#NAME` entry suffix.
fn tf_file(tf: &str) -> PathBuf {
    PathBuf::from(tf.rsplit_once('#').map_or(tf, |(f, _)| f))
}

/// Refuses, before any work, outputs that cannot be written, that name the
/// same file twice, or that would overwrite an input.
pub fn check_outputs(outputs: &[&Path], inputs: &[PathBuf]) -> Result<()> {
    for (i, out) in outputs.iter().enumerate() {
        voxray::output::check_target(out)?;
        if let Some(input) = inputs
            .iter()
            .find(|input| voxray::output::same_file(out, input))
        {
            bail!(
                "{}: the output would overwrite the input {}",
                out.display(),
                input.display()
            );
        }
        if outputs[..i]
            .iter()
            .any(|o| voxray::output::same_file(out, o))
        {
            bail!("{}: named for two outputs", out.display());
        }
    }
    Ok(())
}

fn render(args: &RenderArgs) -> Result<()> {
    let kind = OutputKind::of(&args.output)?;
    let stats_file = args.stats.as_ref().and_then(|s| s.as_deref());
    let outputs: Vec<&Path> = std::iter::once(args.output.as_path())
        .chain(stats_file)
        .collect();
    check_outputs(&outputs, &inputs(&args.scene))?;
    let gpu = open_gpu(&args.scene)?;
    let p = prepare(&args.scene, &gpu)?;
    check_outputs(&outputs, &p.volume.files)?;
    let log = gpu.message_log();
    let mut renderer = Renderer::new(&gpu, &p.volume, p.format).context(p.label.clone())?;
    let (frame, stats) = renderer.render(&p.scene, &p.camera, p.size.0, p.size.1)?;
    drop(renderer);
    drop(gpu);
    // Teardown reports (leaks) count too: nothing is written before this.
    Gpu::check_validation(&log)?;
    let image = frame.encode(kind, args.scene.background.map(|c| c as f32))?;
    let mut value = serde_json::to_value(&stats)?;
    value["read_ms"] = json!(p.read_ms);
    value["resolved"] = p.resolved.clone();
    let text = serde_json::to_string_pretty(&value)? + "\n";
    match &args.stats {
        Some(Some(path)) => voxray::output::write_all_atomically(&[
            (&args.output, &image),
            (path, text.as_bytes()),
        ])?,
        Some(None) => {
            voxray::output::write_atomically(&args.output, &image)?;
            out!("{}", text.trim_end());
        }
        None => voxray::output::write_atomically(&args.output, &image)?,
    }
    // Said once everything succeeded: a failure is one line.
    p.tell();
    if !args.scene.quiet {
        eprintln!(
            "voxray: wrote {} ({}×{}, {}, {:.0} ms of rendering)",
            args.output.display(),
            p.size.0,
            p.size.1,
            p.scene.mode.name(),
            stats.wall_ms
        );
    }
    Ok(())
}

fn info(path: &Path, read: &ReadArgs) -> Result<()> {
    let volume = read_volume(path, read, None)?;
    warn(&volume);
    let (lo, hi) = volume.value_range();
    let out = json!({
        "path": path.display().to_string(),
        "dims": volume.dims,
        "dtype": volume.dtype.name(),
        "spacing": volume.spacing,
        "extent": volume.extent(),
        "origin": volume.origin,
        "orientation": volume.orientation.map(|o| json!({
            "file_axes": o.code(),
            "rendered_axes": if o.anatomical { "LPS" } else { "+x+y+z" },
            "tilt_degrees": o.tilt_degrees,
        })),
        "components": volume.components,
        "component": if volume.components > 1 { read.component.label() } else { "scalar".into() },
        "non_finite_replaced": volume.non_finite,
        "value_range": [lo, hi],
        "voxels": volume.voxels(),
        "bytes": volume.voxels() * volume.dtype.bytes() as u64,
    });
    out!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

fn write_tf(
    name: &str,
    window: Option<[f64; 2]>,
    output: Option<&Path>,
    volume: Option<&Path>,
    read: &ReadArgs,
) -> Result<()> {
    if let Some(out) = output {
        let mut inputs: Vec<PathBuf> = volume.iter().map(|p| p.to_path_buf()).collect();
        inputs.extend(Some(tf_file(name)).filter(|p| p.is_file()));
        check_outputs(&[out], &inputs)?;
    }
    let volume = volume.map(|p| read_volume(p, read, None)).transpose()?;
    if let (Some(out), Some(v)) = (output, &volume) {
        check_outputs(&[out], &v.files)?;
    }
    volume.iter().for_each(warn);
    let window = match (window, &volume) {
        (Some([lo, hi]), _) => (lo, hi),
        (None, Some(v)) => v.value_range(),
        (None, None) => (0.0, 1.0),
    };
    let tf = resolve_tf(name, window)?;
    match output {
        Some(path)
            if path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("png")) =>
        {
            tf_plot::write(&tf, volume.as_ref(), path)
        }
        Some(path) => Ok(voxray::output::write_atomically(
            path,
            (tf.to_json() + "\n").as_bytes(),
        )?),
        None => {
            out!("{}", tf.to_json());
            Ok(())
        }
    }
}

fn devices() -> Result<()> {
    for d in Gpu::devices()? {
        out!(
            "{}: {} [{}] Vulkan {}, maxImageDimension3D {}, device-local heap {:.1} GiB",
            d.index,
            d.name,
            d.kind,
            d.api_version,
            d.max_image_dimension_3d,
            d.device_local_heap_bytes as f64 / (1u64 << 30) as f64
        );
    }
    Ok(())
}
