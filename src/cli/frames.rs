//! Many frames in one call: an orbit (`--orbit N`), a camera path
//! (`--cameras FILE`), several volumes (`-o out/{stem}.png`). One device;
//! each volume read and uploaded once, its scene resolved once, then a frame
//! per camera. The frames of a volume go to one animated PNG, or to numbered
//! files when `-o` holds a `%d` (`frames/%03d.png`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget};
use serde_json::json;

use super::cameras::View;
use super::prepare::prepare_render;
use super::{check_outputs, host, open_gpu, Given, RenderArgs, SceneArgs};
use crate::render::bricked::Held;
use crate::render::{encode_rgb_png, Frame, FrameStats, Gpu, OutputKind};
use crate::volume::{Source, Voxels};

/// How long an animated PNG shows each frame.
pub const FRAME_MS: u16 = 100;

/// The widest frame number a pattern may ask for (`%09d`).
const MAX_WIDTH: usize = 9;

/// Where the first `%d` or `%0Nd` sits in `pattern`: its byte range and width.
fn frame_field(pattern: &str) -> Option<(std::ops::Range<usize>, usize)> {
    pattern.match_indices('%').find_map(|(start, _)| {
        let rest = &pattern[start + 1..];
        let digits = rest.bytes().take_while(u8::is_ascii_digit).count();
        let width = rest[..digits].parse().unwrap_or(0);
        (rest.as_bytes().get(digits) == Some(&b'd') && width <= MAX_WIDTH)
            .then_some((start..start + digits + 2, width))
    })
}

/// Whether `-o` names a file per frame.
pub fn numbered(output: &Path) -> bool {
    frame_field(&output.to_string_lossy()).is_some()
}

/// `pattern` for frame `index` (every `%d` of it) of the volume `stem`
/// (`{stem}`, put in last: a stem's own `%` is not a field).
fn output_path(pattern: &Path, stem: &str, index: usize) -> PathBuf {
    let mut text = pattern.to_string_lossy().into_owned();
    while let Some((range, width)) = frame_field(&text) {
        text.replace_range(range, &format!("{index:0width$}"));
    }
    PathBuf::from(text.replace("{stem}", stem))
}

/// A volume's name in `{stem}`: its file name less its extensions (a
/// folder's name; the phantom's).
fn stem(scene: &SceneArgs) -> String {
    match &scene.volume {
        Some(path) => crate::volume::file_stem(path),
        None => scene
            .phantom
            .unwrap_or(crate::volume::Phantom::Head)
            .name()
            .into(),
    }
}

/// One volume's work: its scene options, image files and `--stats` file.
struct Job {
    scene: SceneArgs,
    images: Vec<PathBuf>,
    stats: Option<PathBuf>,
}

/// Refuses outputs that cannot hold the frames of `volumes` volumes.
fn check_patterns(args: &RenderArgs, volumes: usize, frames: usize) -> Result<()> {
    if volumes > 1 && !args.output.to_string_lossy().contains("{stem}") {
        bail!(
            "several volumes need {{stem}} in -o (out/{{stem}}.png): each would overwrite the last"
        );
    }
    let kind = OutputKind::of(&args.output)?;
    if frames > 1 && !numbered(&args.output) && kind == OutputKind::Exr {
        bail!("an EXR holds one frame: put %03d in -o (frames/%03d.exr) for a file per frame");
    }
    let stats_file = args.stats.as_ref().and_then(|s| s.as_deref());
    let per_volume = stats_file.is_some_and(|s| s.to_string_lossy().contains("{stem}"));
    if volumes > 1 && args.stats.is_some() && !per_volume {
        bail!("--stats with several volumes takes FILE with {{stem}} (out/{{stem}}.json)");
    }
    Ok(())
}

/// Every volume's files and every camera, checked before any work.
fn jobs(args: &RenderArgs, views: &[View]) -> Result<Vec<Job>> {
    let volumes: Vec<Option<PathBuf>> = std::iter::once(args.scene.volume.clone())
        .chain(args.more.iter().cloned().map(Some))
        .collect();
    check_patterns(args, volumes.len(), views.len())?;
    for (i, view) in views.iter().enumerate() {
        super::resolve::camera(&view.apply(&args.scene)?).with_context(|| format!("camera {i}"))?;
    }
    let count = if numbered(&args.output) {
        views.len()
    } else {
        1
    };
    let stats_file = args.stats.as_ref().and_then(|s| s.as_deref());
    volumes
        .into_iter()
        .map(|volume| {
            let scene = SceneArgs {
                volume,
                ..args.scene.clone()
            };
            let stem = stem(&scene);
            let images: Vec<PathBuf> = (0..count)
                .map(|i| output_path(&args.output, &stem, i))
                .collect();
            images
                .iter()
                .try_for_each(|i| OutputKind::of(i).map(|_| ()))?;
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
    let jobs = jobs(args, views)?;
    let outputs: Vec<&Path> = jobs.iter().flat_map(Job::outputs).collect();
    let mut inputs: Vec<PathBuf> = jobs.iter().flat_map(|j| super::inputs(&j.scene)).collect();
    inputs.extend(args.cameras.iter().cloned());
    check_outputs(&outputs, &inputs)?;
    let gpu = open_gpu(&args.scene)?;
    let log = gpu.message_log();
    let bar = progress((jobs.len() * views.len()) as u64, args.scene.quiet);
    for job in &jobs {
        let alone = job.scene.tolerance.is_none();
        let (mut p, in_pieces) =
            prepare_render(&job.scene, &gpu, given, (args.device_memory, alone))?;
        check_outputs(&job.outputs().collect::<Vec<_>>(), p.volume.files())?;
        let held = Held::of(&gpu, &p.volume, p.format, in_pieces);
        let mut held = held.context(p.label.clone())?;
        let framed = frame_all(views, job, &p, numbered(&args.output))?;
        // One choice for every frame, made for the first frame's camera.
        let first = framed.first().map(|(camera, size, _)| (camera, *size));
        let choice = match (first, held.whole()) {
            (Some(view), Some(renderer)) => bar.suspend(|| {
                super::tolerance::apply(&job.scene, renderer, (&p.scene, p.analytic()), view)
            })?,
            _ => None,
        };
        if let Some(choice) = &choice {
            choice.patch(&mut p.resolved);
            p.scene = choice.scene.clone();
        }
        let mut out = Output::new(job, &p, choice.as_ref());
        for (camera, size, record) in framed {
            let view = (&p.scene, &camera);
            let done = held.render(&gpu, &p.volume, view, size);
            let (frame, stats, pieces) = done.context(p.label.clone())?;
            out.pieces = pieces;
            out.add(frame, stats, record)?;
            bar.inc(1);
        }
        drop(held);
        Gpu::check_validation(&log)?;
        let (report, ms) = out.finish()?;
        if let Some(None) = &args.stats {
            out!("{}", report.trim_end());
        }
        bar.suspend(|| p.tell());
        if !args.scene.quiet {
            bar.suspend(|| tell_written(job, views.len(), ms));
        }
    }
    bar.finish_and_clear();
    drop(gpu);
    // Teardown reports (leaks) count too.
    Gpu::check_validation(&log)?;
    Ok(())
}

/// A frame's camera, image size, and the camera as `--stats` records it.
type Framed = (crate::render::Camera, (u32, u32), serde_json::Value);

/// Every view's camera, image size and record, before the first frame: an
/// animated PNG's frames must share a size and fit in memory.
fn frame_all(
    views: &[View],
    job: &Job,
    p: &super::prepare::Prepared<Source>,
    per_frame: bool,
) -> Result<Vec<Framed>> {
    let framed = views
        .iter()
        .map(|view| {
            let seen = view.apply(&job.scene)?;
            let (camera, size) = host::frame(&seen, p.camera.target, p.volume.extent())?;
            let record = super::prepare::camera_json(&camera, seen.fit);
            Ok((camera, size, record))
        })
        .collect::<Result<Vec<_>>>()?;
    let first = framed.first().map_or((1, 1), |f| f.1);
    if !per_frame && framed.iter().any(|f| f.1 != first) {
        bail!("the frames of an animated PNG share one size: give --size WxH, or %03d in -o");
    }
    check_memory(first, views.len(), per_frame)?;
    Ok(framed)
}

fn tell_written(job: &Job, frames: usize, ms: f64) {
    let first = job
        .images
        .first()
        .map_or(String::new(), |f| f.display().to_string());
    let more = if job.images.len() > 1 { " …" } else { "" };
    let plural = if frames == 1 { "" } else { "s" };
    eprintln!("voxray: wrote {first}{more} ({frames} frame{plural}, {ms:.0} ms of rendering)");
}

/// Refuses an animated PNG whose 8-bit frames would not fit in half the
/// memory the host has (a file per frame holds none).
fn check_memory((w, h): (u32, u32), frames: usize, per_frame: bool) -> Result<()> {
    let bytes = w as u64 * h as u64 * 3 * frames as u64;
    let room = crate::input::available_memory().map_or(u64::MAX, |m| m / 2);
    if !per_frame && bytes > room {
        bail!(
            "{frames} frames of {w}x{h} take {:.1} GB for one animated PNG, over half the {:.1} GB free: put %03d in -o for a file per frame",
            bytes as f64 / 1e9,
            room as f64 * 2.0 / 1e9
        );
    }
    Ok(())
}

fn progress(total: u64, quiet: bool) -> ProgressBar {
    if quiet || total < 2 {
        return ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
    }
    super::progress(total, "frames")
}

impl Job {
    fn outputs(&self) -> impl Iterator<Item = &Path> {
        self.images.iter().chain(&self.stats).map(PathBuf::as_path)
    }
}

/// One volume's outputs as its frames come: a file per frame staged at
/// once, or the 8-bit frames of one animated PNG; each frame's statistics
/// and camera for `--stats`.
struct Output<'a> {
    job: &'a Job,
    p: &'a super::prepare::Prepared<Source>,
    staged: crate::output::Staged,
    rgb: Vec<Vec<u8>>,
    size: (u32, u32),
    frames: Vec<serde_json::Value>,
    first: Option<FrameStats>,
    ms: f64,
    /// What `--tolerance` chose, for the report.
    tolerance: Option<serde_json::Value>,
    /// How many pieces made each frame (1: the volume whole).
    pieces: usize,
}

impl<'a> Output<'a> {
    fn new(
        job: &'a Job,
        p: &'a super::prepare::Prepared<Source>,
        choice: Option<&super::tolerance::Choice>,
    ) -> Self {
        Output {
            tolerance: choice.and_then(|c| serde_json::to_value(c).ok()),
            job,
            p,
            staged: crate::output::Staged::default(),
            rgb: Vec::new(),
            size: (0, 0),
            frames: Vec::new(),
            first: None,
            ms: 0.0,
            pieces: 1,
        }
    }

    /// The resolved parameters with this frame's camera (or every camera).
    fn parameters(&self, camera: Option<&serde_json::Value>) -> String {
        let mut value = self.p.resolved.clone();
        match camera {
            Some(one) => value["camera"] = one.clone(),
            None => {
                value["cameras"] =
                    json!(self.frames.iter().map(|f| &f["camera"]).collect::<Vec<_>>())
            }
        }
        value.to_string()
    }

    fn add(&mut self, frame: Frame, stats: FrameStats, camera: serde_json::Value) -> Result<()> {
        let background = self.job.scene.background.map(|c| c as f32);
        let index = self.frames.len();
        if self.job.images.len() > 1 {
            let path = &self.job.images[index];
            let bytes = match OutputKind::of(path)? {
                OutputKind::Png => {
                    frame.encode_png(background, &[("voxray", &self.parameters(Some(&camera)))])?
                }
                kind => frame.encode(kind, background)?,
            };
            self.staged.add(path, &bytes)?;
        } else if OutputKind::of(&self.job.images[0])? == OutputKind::Png {
            self.size = (frame.width, frame.height);
            self.rgb.push(frame.rgb(background));
        } else {
            self.staged.add(
                &self.job.images[0],
                &frame.encode(OutputKind::Exr, background)?,
            )?;
        }
        self.ms += stats.wall_ms;
        let mut each = serde_json::to_value(&stats)?;
        each["camera"] = camera;
        self.frames.push(each);
        self.first.get_or_insert(stats);
        Ok(())
    }

    /// Writes the animated PNG, the `--stats` report; renames everything
    /// into place. Returns the report and the frames' rendering time.
    fn finish(mut self) -> Result<(String, f64)> {
        if !self.rgb.is_empty() {
            let camera = (self.frames.len() == 1).then(|| self.frames[0]["camera"].clone());
            let text = self.parameters(camera.as_ref());
            let bytes = encode_rgb_png(self.size, &self.rgb, &[("voxray", &text)], FRAME_MS)?;
            self.staged.add(&self.job.images[0], &bytes)?;
        }
        let Some(first) = &self.first else {
            bail!("no frame was rendered");
        };
        // A single render's fields (the first frame's), then every frame's.
        let mut value = serde_json::to_value(first)?;
        value["read_ms"] = json!(self.p.read_ms);
        value["resolved"] = self.p.resolved.clone();
        value["frames"] = json!(self.frames);
        value["pieces"] = json!(self.pieces);
        if let Some(choice) = &self.tolerance {
            value["tolerance"] = choice.clone();
        }
        let report = serde_json::to_string_pretty(&value)? + "\n";
        if let Some(path) = &self.job.stats {
            self.staged.add(path, report.as_bytes())?;
        }
        self.staged.commit()?;
        Ok((report, self.ms))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_numbers_fill_every_field_and_nothing_else() {
        let path = |p: &str, stem: &str| output_path(Path::new(p), stem, 7).display().to_string();
        assert_eq!(path("a_%03d_%d.png", "s"), "a_007_7.png");
        assert_eq!(path("50%_%03d.png", "s"), "50%_007.png");
        assert_eq!(path("out/{stem}_%02d.exr", "ct%1d"), "out/ct%1d_07.exr");
        assert!(
            !numbered(Path::new("wide_%10d.png")),
            "over {MAX_WIDTH} digits"
        );
        assert!(!numbered(Path::new("pct_%s.png")));
    }
}
