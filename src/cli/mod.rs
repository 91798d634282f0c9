//! The command line's front end: arguments, defaults chosen from the data,
//! the commands. The `voxray` binary is `main` over [`run`]; the Python
//! package resolves its keywords through [`SceneArgs`] the same way.
#![forbid(unsafe_code)]

/// `println!` that reports a failed write (a closed pipe, a full disk) as
/// an error instead of panicking; `main` exits quietly on a closed pipe.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_line(format_args!($($arg)*))?
    };
}

mod args;
mod named;
mod parse;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde_json::json;

mod bench;
mod cameras;
mod defaults;
mod frames;
pub mod host;
mod prepare;
#[cfg(feature = "mpi")]
mod ranks;
mod record;
mod resolve;
mod sources;
mod sweep;
mod sweep_chart;
mod tf_plot;
pub mod timeline;
pub mod tolerance;
mod unused;

use crate::render::{Gpu, OutputKind, Renderer};
pub use args::{
    BenchArgs, Cli, Command, OnOff, ReadArgs, Reference, RenderArgs, SceneArgs, Skip, SweepArgs,
};
use defaults::resolve_tf;
pub use defaults::Over;
pub use parse::{parse_bytes, Light};
pub use prepare::{open_gpu, prepare};
use prepare::{read_volume, warn};
pub use resolve::{resolve, Resolved};
pub use unused::Given;

/// A progress bar on standard error (drawn only on a terminal) counting
/// `total` of `unit` ("renders", "frames").
pub(crate) fn progress(total: u64, unit: &str) -> indicatif::ProgressBar {
    let template = format!("{{bar:40}} {{pos}}/{{len}} {unit}, {{elapsed}} {{msg}}");
    indicatif::ProgressBar::new(total).with_style(
        indicatif::ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    )
}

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
        let message = crate::output::io_message(&self.0);
        write!(f, "writing to standard output: {message}")
    }
}

impl std::error::Error for StdoutError {}

/// Whether `e` is a write to a reader that went away (`voxray info | head -1`).
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.downcast_ref::<StdoutError>()
        .is_some_and(|s| s.0.kind() == std::io::ErrorKind::BrokenPipe)
}

pub fn run(cli: Cli, given: &Given) -> Result<()> {
    match cli.command {
        Command::Render(args) => render(&args, given),
        Command::Bench(args) => bench::run(&args, given),
        Command::Sweep(args) if args.sources => sources::run(&args, given),
        Command::Sweep(args) => sweep::run(&args, given),
        Command::Info { volume, read } => info(&volume, &read),
        Command::Devices => devices(),
        Command::Tf { list: true, .. } => list_presets(),
        Command::Tf {
            tf,
            window,
            output,
            volume,
            read,
            ..
        } => write_tf(
            tf.as_deref().unwrap_or("gray"),
            window,
            output.as_deref(),
            volume.as_deref(),
            &read,
        ),
    }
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
        crate::output::check_target(out)?;
        if let Some(input) = inputs
            .iter()
            .find(|input| crate::output::same_file(out, input))
        {
            bail!(
                "{}: the output would overwrite the input {}",
                out.display(),
                input.display()
            );
        }
        if outputs[..i]
            .iter()
            .any(|o| crate::output::same_file(out, o))
        {
            bail!("{}: named for two outputs", out.display());
        }
    }
    Ok(())
}

/// Whether an MPI launcher may have started this process (a rank's
/// variables; `VOXRAY_MPI=0` says no, for a voxray a rank starts).
fn mpi_hinted() -> bool {
    let launcher = ["OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"]
        .iter()
        .any(|v| std::env::var_os(v).is_some());
    launcher && std::env::var("VOXRAY_MPI").map_or(true, |v| v != "0")
}

fn render(args: &RenderArgs, given: &Given) -> Result<()> {
    #[cfg(feature = "mpi")]
    if mpi_hinted() && ranks::render(args, given)? {
        return Ok(());
    }
    #[cfg(not(feature = "mpi"))]
    if mpi_hinted() {
        eprintln!(
            "voxray: warning: an MPI launcher started this voxray, built without the mpi \
             feature: each rank renders the whole frame (cargo build --release --features mpi)"
        );
    }
    let views = cameras::views(args)?;
    let stem = |p: &Path| p.to_string_lossy().contains("{stem}");
    let stats_stem = args
        .stats
        .as_ref()
        .and_then(|s| s.as_deref())
        .is_some_and(stem);
    let many = views.len() > 1 || args.cameras.is_some() || !args.more.is_empty();
    if many || frames::numbered(&args.output) || stem(&args.output) || stats_stem {
        return frames::render(args, given, &views);
    }
    let mut time = timeline::Timeline::new();
    time.mark("startup");
    let kind = OutputKind::of(&args.output)?;
    let stats_file = args.stats.as_ref().and_then(|s| s.as_deref());
    let outputs: Vec<&Path> = std::iter::once(args.output.as_path())
        .chain(stats_file)
        .collect();
    check_outputs(&outputs, &inputs(&args.scene))?;
    let gpu = open_gpu(&args.scene)?;
    time.mark("device");
    // Whole, or in pieces (asked for, or past the device): prepare_render.
    let alone = args.scene.tolerance.is_none();
    let (mut p, in_pieces) =
        prepare::prepare_render(&args.scene, &gpu, given, (args.device_memory, alone))?;
    check_outputs(&outputs, p.volume.files())?;
    time.mark("scene");
    time.split_last("read", p.read_ms);
    let log = gpu.message_log();
    let mut choice = None;
    let mut pieces = 1;
    let (frame, stats) = match in_pieces {
        Some(budget) => {
            let (frame, done) = crate::render::bricked::render(
                &gpu,
                (&p.volume, p.format),
                budget,
                (&p.scene, &p.camera),
                p.size,
            )
            .context(p.label.clone())?;
            pieces = done.pieces;
            (frame, done.stats)
        }
        None => {
            let Some(volume) = p.volume.in_memory() else {
                bail!("internal: {} left on disk for a whole render", p.label);
            };
            let mut renderer = Renderer::new(&gpu, volume, p.format).context(p.label.clone())?;
            time.mark("upload");
            choice = tolerance::apply(
                &args.scene,
                &mut renderer,
                (&p.scene, p.analytic()),
                (&p.camera, p.size),
            )?;
            if let Some(choice) = &choice {
                choice.patch(&mut p.resolved);
                p.scene = choice.scene.clone();
                time.mark("tolerance");
            }
            renderer.render(&p.scene, &p.camera, p.size.0, p.size.1)?
        }
    };
    time.mark("frame");
    drop(gpu);
    // Teardown reports (leaks) count too: nothing is written before this.
    Gpu::check_validation(&log)?;
    time.mark("teardown");
    // A PNG carries its resolved parameters (iTXt "voxray"): the image
    // says how to make it again.
    let background = args.scene.background.map(|c| c as f32);
    let image = match kind {
        OutputKind::Png => frame.encode_png(background, &[("voxray", &p.resolved.to_string())])?,
        _ => frame.encode(kind, background)?,
    };
    time.mark("encode");
    write_outputs(args, &image, time, |time| {
        stats_json(&stats, &p, time, (choice.as_ref(), pieces))
    })?;
    // Said once everything succeeded: a failure is one line.
    p.tell();
    if !args.scene.quiet {
        let cut = match pieces {
            1 => String::new(),
            n => format!(" in {n} pieces"),
        };
        eprintln!(
            "voxray: wrote {} ({}×{}, {}, {:.0} ms of rendering{cut})",
            args.output.display(),
            p.size.0,
            p.size.1,
            p.scene.mode.name(),
            stats.wall_ms
        );
    }
    Ok(())
}

/// Writes the image and the `--stats` report (to its file or, once the
/// image is in place, to stdout): the image is written (to a temporary,
/// flushed to disk) before the report is made, so the report counts it;
/// both are renamed into place together.
fn write_outputs(
    args: &RenderArgs,
    image: &[u8],
    mut time: timeline::Timeline,
    report: impl FnOnce(&timeline::Timeline) -> Result<String>,
) -> Result<()> {
    let mut staged = crate::output::Staged::default();
    staged.add(&args.output, image)?;
    time.mark("write");
    let text = report(&time)?;
    if let Some(Some(path)) = &args.stats {
        staged.add(path, text.as_bytes())?;
    }
    staged.commit()?;
    if let Some(None) = &args.stats {
        out!("{}", text.trim_end());
    }
    Ok(())
}

/// The frame's `--stats` JSON with the read time, every resolved
/// parameter, the process phases so far and what `--tolerance` chose.
fn stats_json(
    stats: &crate::render::FrameStats,
    p: &prepare::Prepared<crate::volume::Source>,
    time: &timeline::Timeline,
    (choice, pieces): (Option<&tolerance::Choice>, usize),
) -> Result<String> {
    let mut value = serde_json::to_value(stats)?;
    value["read_ms"] = json!(p.read_ms);
    // Rendered in pieces (--device-memory): times and samples are their
    // sums, memory the most one piece held.
    value["pieces"] = json!(pieces);
    // A volume left in its file was read a piece at a time.
    value["in_place"] = json!(matches!(p.volume, crate::volume::Source::Disk(_)));
    value["host_peak_bytes"] = json!(crate::input::peak_memory());
    value["resolved"] = p.resolved.clone();
    value["process"] = time.to_json();
    if let Some(choice) = choice {
        value["tolerance"] = serde_json::to_value(choice)?;
    }
    Ok(serde_json::to_string_pretty(&value)? + "\n")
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
        Some(path) => Ok(crate::output::write_atomically(
            path,
            (tf.to_json() + "\n").as_bytes(),
        )?),
        None => {
            out!("{}", tf.to_json());
            Ok(())
        }
    }
}

/// `voxray tf --list`: every preset, one line each.
fn list_presets() -> Result<()> {
    let presets = crate::render::transfer::preset_names();
    let width = presets.iter().map(|(n, _)| n.len()).max().unwrap_or(0);
    for (name, source) in presets {
        out!("{name:width$}  {source}");
    }
    Ok(())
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
