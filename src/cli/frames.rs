//! Many frames in one call: an orbit (`--orbit N`), a camera path
//! (`--cameras FILE`), several volumes (`-o out/{stem}.png`). One device;
//! each volume read and uploaded once, its scene resolved once, then a frame
//! per camera. The frames of a volume go to one animated PNG, or to numbered
//! files when `-o` holds a `%d` (`frames/%03d.png`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Deserialize;
use serde_json::json;

use super::{check_outputs, host, open_gpu, prepare, Given, RenderArgs, SceneArgs};
use crate::render::{encode_png_frames, Frame, FrameStats, Gpu, OutputKind, Renderer, ViewAxis};

/// How long an animated PNG shows each frame.
pub const FRAME_MS: u16 = 100;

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
    /// `args` seen by this camera (checked when the frame is framed).
    pub fn apply(&self, args: &SceneArgs) -> Result<SceneArgs> {
        let mut a = args.clone();
        let set = |to: &mut f64, from: Option<f64>| *to = from.unwrap_or(*to);
        set(&mut a.azimuth, self.azimuth);
        set(&mut a.elevation, self.elevation);
        set(&mut a.zoom, self.zoom);
        set(&mut a.fov, self.fov);
        set(&mut a.roll, self.roll);
        a.ortho = self.ortho.unwrap_or(a.ortho);
        if let Some(name) = &self.view {
            let axis = ViewAxis::parse(name)
                .with_context(|| format!("camera view '{name}' is not an axis view"))?;
            a.view = Some(axis);
        }
        a.camera_position = self.camera_position.or(a.camera_position);
        a.focal_point = self.focal_point.or(a.focal_point);
        a.up = self.up.or(a.up);
        if a.view.is_some() && (a.camera_position.is_some() || a.focal_point.is_some()) {
            bail!("a camera gives both a view and a position or focal point");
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

/// Where `%d` or `%0Nd` sits in `pattern`: its byte range and width.
fn frame_field(pattern: &str) -> Option<(std::ops::Range<usize>, usize)> {
    let start = pattern.find('%')?;
    let rest = &pattern[start + 1..];
    let digits = rest.bytes().take_while(u8::is_ascii_digit).count();
    if rest.as_bytes().get(digits) != Some(&b'd') {
        return None;
    }
    let width = rest[..digits].parse().unwrap_or(0);
    Some((start..start + digits + 2, width))
}

/// Whether `-o` names a file per frame.
pub fn numbered(output: &Path) -> bool {
    frame_field(&output.to_string_lossy()).is_some()
}

/// `pattern` for the volume `stem` (`{stem}`) and frame `index` (`%d`).
fn output_path(pattern: &Path, stem: &str, index: usize) -> PathBuf {
    let text = pattern.to_string_lossy().replace("{stem}", stem);
    match frame_field(&text) {
        Some((range, width)) => {
            let number = format!("{index:0width$}");
            PathBuf::from(format!(
                "{}{number}{}",
                &text[..range.start],
                &text[range.end..]
            ))
        }
        None => PathBuf::from(text),
    }
}

/// A volume's name in `{stem}`: its file name less its extensions (a
/// folder's name; the phantom's).
fn stem(scene: &SceneArgs) -> String {
    let Some(path) = &scene.volume else {
        return scene
            .phantom
            .unwrap_or(crate::volume::Phantom::Head)
            .name()
            .into();
    };
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    let name = name.unwrap_or_else(|| "volume".into());
    let lower = name.to_lowercase();
    let cut = [
        ".nii.gz", ".nrrd", ".nhdr", ".nii", ".hdr", ".mha", ".mhd", ".dcm", ".json", ".raw",
    ]
    .iter()
    .find(|e| lower.ends_with(*e))
    .map_or(name.len(), |e| name.len() - e.len());
    name[..cut].to_string()
}

/// One volume's work: its scene options, image files and `--stats` file.
struct Job {
    scene: SceneArgs,
    images: Vec<PathBuf>,
    stats: Option<PathBuf>,
}

/// Every volume's files, checked against each other before any work.
fn jobs(args: &RenderArgs, frames: usize) -> Result<Vec<Job>> {
    let volumes: Vec<Option<PathBuf>> = std::iter::once(args.scene.volume.clone())
        .chain(args.more.iter().cloned().map(Some))
        .collect();
    let output = args.output.to_string_lossy();
    if volumes.len() > 1 && !output.contains("{stem}") {
        bail!(
            "several volumes need {{stem}} in -o (out/{{stem}}.png): each would overwrite the last"
        );
    }
    let per_frame = numbered(&args.output);
    if frames > 1 && !per_frame && OutputKind::of(&args.output)? == OutputKind::Exr {
        bail!("an EXR holds one frame: put %03d in -o (frames/%03d.exr) for a file per frame");
    }
    let stats_file = args.stats.as_ref().and_then(|s| s.as_deref());
    let per_volume = stats_file.is_some_and(|s| s.to_string_lossy().contains("{stem}"));
    if volumes.len() > 1 && args.stats.is_some() && !per_volume {
        bail!("--stats with several volumes takes FILE with {{stem}} (out/{{stem}}.json)");
    }
    let count = if per_frame { frames } else { 1 };
    volumes
        .into_iter()
        .map(|volume| {
            let scene = SceneArgs {
                volume,
                ..args.scene.clone()
            };
            let stem = stem(&scene);
            let images = (0..count)
                .map(|i| output_path(&args.output, &stem, i))
                .collect();
            let stats = stats_file.map(|s| output_path(s, &stem, 0));
            Ok(Job {
                scene,
                images,
                stats,
            })
        })
        .collect()
}

/// Renders every volume's frames and writes them (module help).
pub fn render(args: &RenderArgs, given: &Given, views: &[View]) -> Result<()> {
    let jobs = jobs(args, views.len())?;
    let outputs: Vec<&Path> = jobs
        .iter()
        .flat_map(|j| j.images.iter().chain(&j.stats))
        .map(PathBuf::as_path)
        .collect();
    let mut inputs: Vec<PathBuf> = jobs.iter().flat_map(|j| super::inputs(&j.scene)).collect();
    inputs.extend(args.cameras.iter().cloned());
    check_outputs(&outputs, &inputs)?;
    let gpu = open_gpu(&args.scene)?;
    let log = gpu.message_log();
    let bar = progress((jobs.len() * views.len()) as u64, args.scene.quiet);
    for job in &jobs {
        let p = prepare(&job.scene, &gpu, given)?;
        let mine: Vec<&Path> = job
            .images
            .iter()
            .chain(&job.stats)
            .map(PathBuf::as_path)
            .collect();
        check_outputs(&mine, &p.volume.files)?;
        let mut renderer = Renderer::new(&gpu, &p.volume, p.format).context(p.label.clone())?;
        let mut frames = Vec::with_capacity(views.len());
        for view in views {
            let seen = view.apply(&job.scene)?;
            let (camera, (w, h)) = host::frame(&seen, p.camera.target, p.volume.extent())?;
            let (frame, stats) = renderer.render(&p.scene, &camera, w, h)?;
            let recorded = super::prepare::camera_json(&camera, seen.fit);
            frames.push(Rendered {
                frame,
                stats,
                camera: recorded,
            });
            bar.inc(1);
        }
        drop(renderer);
        Gpu::check_validation(&log)?;
        let report = write(job, &p, &frames)?;
        if let Some(None) = &args.stats {
            out!("{}", report.trim_end());
        }
        bar.suspend(|| p.tell());
        if !args.scene.quiet {
            let ms: f64 = frames.iter().map(|f| f.stats.wall_ms).sum();
            let first = job
                .images
                .first()
                .map_or(String::new(), |f| f.display().to_string());
            bar.suspend(|| {
                eprintln!(
                    "voxray: wrote {first}{} ({} frame{}, {:.0} ms of rendering)",
                    if job.images.len() > 1 { " …" } else { "" },
                    frames.len(),
                    if frames.len() == 1 { "" } else { "s" },
                    ms
                )
            });
        }
    }
    bar.finish_and_clear();
    Ok(())
}

fn progress(total: u64, quiet: bool) -> ProgressBar {
    if quiet || total < 2 {
        return ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
    }
    ProgressBar::new(total).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames, {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    )
}

/// A frame with its statistics and the camera that saw it.
struct Rendered {
    frame: Frame,
    stats: FrameStats,
    camera: serde_json::Value,
}

/// The resolved parameters with `cameras` for `camera`: what a PNG carries.
fn parameters(p: &super::prepare::Prepared, cameras: &[&serde_json::Value]) -> String {
    let mut value = p.resolved.clone();
    match cameras {
        [one] => value["camera"] = (*one).clone(),
        many => value["cameras"] = json!(many),
    }
    value.to_string()
}

/// One volume's images and its `--stats` report, staged and renamed into
/// place together; returns the report.
fn write(job: &Job, p: &super::prepare::Prepared, frames: &[Rendered]) -> Result<String> {
    let background = job.scene.background.map(|c| c as f32);
    let mut staged = crate::output::Staged::default();
    if job.images.len() == frames.len() && frames.len() > 1 {
        for (path, f) in job.images.iter().zip(frames) {
            let text = parameters(p, &[&f.camera]);
            let bytes = match OutputKind::of(path)? {
                OutputKind::Png => f.frame.encode_png(background, &[("voxray", &text)])?,
                kind => f.frame.encode(kind, background)?,
            };
            staged.add(path, &bytes)?;
        }
    } else if let Some(path) = job.images.first() {
        let refs: Vec<&Frame> = frames.iter().map(|f| &f.frame).collect();
        let cameras: Vec<&serde_json::Value> = frames.iter().map(|f| &f.camera).collect();
        let text = parameters(p, &cameras);
        let bytes = match OutputKind::of(path)? {
            OutputKind::Png => {
                encode_png_frames(&refs, background, &[("voxray", &text)], FRAME_MS)?
            }
            kind => refs[0].encode(kind, background)?,
        };
        staged.add(path, &bytes)?;
    }
    let report = stats(p, frames)?;
    if let Some(path) = &job.stats {
        staged.add(path, report.as_bytes())?;
    }
    staged.commit()?;
    Ok(report)
}

/// The `--stats` report of one volume's frames: the first frame's fields
/// (as a single render reports them), the read time, the resolved scene,
/// and every frame's own statistics and camera.
fn stats(p: &super::prepare::Prepared, frames: &[Rendered]) -> Result<String> {
    let Some(first) = frames.first() else {
        bail!("no frame was rendered");
    };
    let mut value = serde_json::to_value(&first.stats)?;
    value["read_ms"] = json!(p.read_ms);
    value["resolved"] = p.resolved.clone();
    let each: Result<Vec<serde_json::Value>> = frames
        .iter()
        .map(|f| {
            let mut v = serde_json::to_value(&f.stats)?;
            v["camera"] = f.camera.clone();
            Ok(v)
        })
        .collect();
    value["frames"] = json!(each?);
    Ok(serde_json::to_string_pretty(&value)? + "\n")
}
