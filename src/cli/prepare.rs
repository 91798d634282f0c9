//! From the command line to a scene ready to render: the device opened,
//! the volume read (refused from its header when the device cannot hold
//! it), defaults resolved.

use std::path::Path;

use crate::render::texels::gradient_texels;
use crate::render::{Camera, Classification, Gpu, Scene, TexelFormat};
use crate::vk::Limits;
use crate::volume::histogram::Histogram;
use crate::volume::{
    Alone, Phantom, RawLayout, ReadOptions, Share, SizeLimit, Source, Volume, Voxels,
};
use anyhow::{bail, Context, Result};

use super::defaults::Over;
pub(super) use super::record::camera_json;
use super::resolve::{camera, resolve};
use super::{OnOff, ReadArgs, SceneArgs};

pub(super) fn read_options(read: &ReadArgs) -> Result<ReadOptions> {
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
        in_place: false,
    })
}

pub(super) fn read_volume(
    path: &Path,
    read: &ReadArgs,
    limit: Option<SizeLimit>,
) -> Result<Volume> {
    match open_volume(path, read, limit, None)? {
        Source::Memory(volume) => Ok(volume),
        Source::Disk(_) => bail!("internal: a volume left on disk"),
    }
}

/// The volume at `path`, its voxels left in the file when `in_place` (its
/// scan shared by its processes) and the file allows (`volume::open`).
fn open_volume(
    path: &Path,
    read: &ReadArgs,
    limit: Option<SizeLimit>,
    in_place: Option<&dyn Share>,
) -> Result<Source> {
    let options = ReadOptions {
        limit,
        in_place: in_place.is_some(),
        ..read_options(read)?
    };
    let share = in_place.unwrap_or(&Alone);
    let mut volume = crate::volume::open_shared(path, &options, share)?;
    if let (Some(spacing), None) = (read.spacing, options.layout) {
        match &mut volume {
            Source::Memory(v) => v.spacing = spacing,
            Source::Disk(s) => s.placement.spacing = spacing,
        }
    }
    Ok(volume)
}

/// What the device (and the host) can hold of this scene's volume, known
/// before it is read.
fn size_limit(args: &SceneArgs, device: &Limits) -> SizeLimit {
    let sampled = Scene::samples_gradients(
        args.mode,
        args.shading == OnOff::On,
        args.gradient_opacity.is_some(),
        args.tf2d.is_some(),
    );
    let gradient_bytes = gradient_texels(args.gradients)
        .filter(|_| sampled)
        .map_or(0, |(_, bytes)| bytes);
    let classified = match args.classification {
        Some(Classification::Pre) => {
            crate::render::passes::classify::classified_volume([1; 3]).bytes()
        }
        _ => 0,
    };
    let beside = [gradient_bytes, classified];
    crate::render::texels::size_limit(device, args.format, beside).within(host_limit(args))
}

/// What the host can hold while reading, and the downsampling asked for.
fn host_limit(args: &SceneArgs) -> SizeLimit {
    let host_voxels = crate::input::available_memory().map_or(u64::MAX, |bytes| {
        bytes / crate::volume::HOST_BYTES_PER_VOXEL
    });
    SizeLimit {
        host_voxels,
        ..SizeLimit::downsample(args.downsample)
    }
}

/// The scene's volume (left in its file when `in_place` and it can be)
/// or phantom.
fn load(
    args: &SceneArgs,
    limit: SizeLimit,
    in_place: Option<&dyn Share>,
) -> Result<(Source, Option<(Phantom, u32)>)> {
    if let Some(path) = &args.volume {
        if args.phantom.is_some() {
            bail!("give either a VOLUME file or --phantom, not both");
        }
        let in_place = in_place.filter(|_| args.downsample == 1);
        return Ok((open_volume(path, &args.read, Some(limit), in_place)?, None));
    }
    let phantom = args.phantom.unwrap_or(Phantom::Head);
    let n = args.phantom_size.unwrap_or(phantom.default_size());
    let label = format!("--phantom {} --phantom-size {n}", phantom.name());
    limit.check([n; 3]).context(label)?;
    Ok((Source::Memory(phantom.generate(n)?), Some((phantom, n))))
}

/// A scene ready to render: everything a user can get wrong is checked
/// here, before the GPU does any work. The volume is in memory, or, for a
/// render in pieces, may be left in its file (a [`Source`]).
pub struct Prepared<V = Volume> {
    pub volume: V,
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

impl<V> Prepared<V> {
    /// Prints the notes on stderr, one line each.
    pub fn tell(&self) {
        for note in &self.notes {
            eprintln!("voxray: {note}");
        }
    }

    /// The same scene over `f(volume, label)`.
    fn try_map_volume<W>(self, f: impl FnOnce(V, &str) -> Result<W>) -> Result<Prepared<W>> {
        Ok(Prepared {
            volume: f(self.volume, &self.label)?,
            label: self.label,
            scene: self.scene,
            camera: self.camera,
            size: self.size,
            format: self.format,
            read_ms: self.read_ms,
            phantom: self.phantom,
            resolved: self.resolved,
            notes: self.notes,
        })
    }
}

impl Prepared {
    /// The phantom and its volume, for `--tolerance`'s analytic reference.
    pub fn analytic(&self) -> Option<(Phantom, u32, &Volume)> {
        self.phantom.map(|(p, n)| (p, n, &self.volume))
    }
}

impl Prepared<Source> {
    /// The phantom and its volume (always in memory), for `--tolerance`.
    pub fn analytic(&self) -> Option<(Phantom, u32, &Volume)> {
        let volume = self.volume.in_memory();
        self.phantom.zip(volume).map(|((p, n), v)| (p, n, v))
    }
}

/// The reader's warnings of `volume` on stderr (`info`, `tf`).
pub(super) fn warn(volume: &Volume) {
    warnings(&volume.warnings).for_each(|w| eprintln!("voxray: {w}"));
}

/// The reader's warnings as notes.
fn warnings(said: &[String]) -> impl Iterator<Item = String> + '_ {
    said.iter().map(|w| format!("warning: {w}"))
}

/// The device a scene renders on, with validation when asked.
pub fn open_gpu(args: &SceneArgs) -> Result<Gpu> {
    let validate = args.validate || std::env::var("VOXRAY_VALIDATE").is_ok_and(|v| v == "1");
    Ok(Gpu::new(validate, args.device.as_deref())?)
}

/// Reads the volume (refused from its header when `gpu` cannot hold it)
/// and resolves the scene.
pub fn prepare(args: &SceneArgs, gpu: &Gpu, given: &super::Given) -> Result<Prepared> {
    prepare_within(args, given, size_limit(args, &gpu.limits()))
}

/// `prepare` for a render in pieces by one process (`--device-memory`, or a
/// volume past the device): only the host limits the volume, each piece is
/// fitted to the device (render::bricked), and a file that allows it stays
/// on disk, each piece read from its box.
pub fn prepare_in_pieces(args: &SceneArgs, given: &super::Given) -> Result<Prepared<Source>> {
    prepare_shared(args, given, &Alone)
}

/// [`prepare_in_pieces`] by processes (mpirun's ranks) that share out the
/// passes over a volume left in its file: its scan, histogram and content
/// box, each rank its part.
pub fn prepare_shared(
    args: &SceneArgs,
    given: &super::Given,
    share: &dyn Share,
) -> Result<Prepared<Source>> {
    prepare_source(args, given, host_limit(args), Some(share))
}

/// `prepare` for `voxray render`, which renders in pieces (render::bricked)
/// when `budget` (`--device-memory`) asks, or when the device (or the host)
/// cannot hold the volume and the scene can go in pieces (`alone`: no
/// `--tolerance`, which chooses on a whole volume): then with no budget but
/// the device's. Otherwise the device's limit refuses the volume from its
/// header, as `prepare`. Returns the budget of a render in pieces.
pub fn prepare_render(
    args: &SceneArgs,
    gpu: &Gpu,
    given: &super::Given,
    (budget, alone): (Option<u64>, bool),
) -> Result<(Prepared<Source>, Option<u64>)> {
    if let Some(budget) = budget {
        return Ok((prepare_in_pieces(args, given)?, Some(budget)));
    }
    let cannot = crate::render::bricked::refusal(args.shadows, args.integration, args.sampling);
    let whole = prepare_source(args, given, size_limit(args, &gpu.limits()), None);
    let refused = |e: &anyhow::Error| {
        let limit = e.downcast_ref::<crate::error::Error>();
        matches!(limit, Some(crate::error::Error::DeviceLimit { .. }))
    };
    match whole {
        Err(e) if refused(&e) && alone && cannot.is_none() => {
            let mut p = prepare_in_pieces(args, given)?;
            if !args.quiet {
                p.notes.push(format!("{e:#}; rendering it in pieces"));
            }
            Ok((p, Some(u64::MAX)))
        }
        // Why pieces do not serve either.
        Err(e) if refused(&e) && cannot.is_some() => {
            let what = cannot.unwrap_or_default();
            Err(e.context(format!("the volume cannot go in pieces with {what}")))
        }
        whole => whole.map(|p| (p, None)),
    }
}

/// `prepare` for `sweep --sources`, whose renders hold the volume as R32F
/// beside an RGBA32F gradient texture: that limit, checked before the read.
pub fn prepare_exact(args: &SceneArgs, gpu: &Gpu, given: &super::Given) -> Result<Prepared> {
    let exact = SceneArgs {
        format: Some(TexelFormat::R32F),
        gradients: args.gradients.exact(),
        ..args.clone()
    };
    prepare_within(args, given, size_limit(&exact, &gpu.limits()))
}

/// The scene over its volume in memory, within `limit`.
fn prepare_within(args: &SceneArgs, given: &super::Given, limit: SizeLimit) -> Result<Prepared> {
    let p = prepare_source(args, given, limit, None)?;
    p.try_map_volume(|volume, label| match volume {
        Source::Memory(volume) => Ok(volume),
        Source::Disk(_) => bail!("internal: {label} was left on disk"),
    })
}

/// The scene over its volume within `limit`, the voxels left in the file
/// when `in_place` (the passes over them shared by its processes) and the
/// file allows.
fn prepare_source(
    args: &SceneArgs,
    given: &super::Given,
    limit: SizeLimit,
    in_place: Option<&dyn Share>,
) -> Result<Prepared<Source>> {
    camera(args)?;
    let started = std::time::Instant::now();
    let (volume, phantom) = load(args, limit, in_place)?;
    let share = in_place.unwrap_or(&Alone);
    let read_dims = volume.dims();
    let volume = match volume {
        Source::Memory(v) => Source::Memory(v.downsample(args.downsample)?),
        disk => disk,
    };
    let read_ms = started.elapsed().as_secs_f64() * 1e3;
    let histogram = Histogram::of_voxels(&volume, share)?;
    let over = Over {
        volume: &volume,
        share,
        histogram: &histogram,
        phantom: phantom.map(|(p, _)| p),
        tf: None,
    };
    let r = resolve(args, given, &over)?;
    let label = match &args.volume {
        Some(path) => path.display().to_string(),
        None => format!("phantom {}", args.phantom.unwrap_or(Phantom::Head).name()),
    };
    let mut notes: Vec<String> = warnings(volume.warnings()).collect();
    if read_dims.iter().any(|&d| d < args.downsample) {
        notes.push(format!(
            "warning: --downsample {} is more than a side of {read_dims:?} holds: {:?} remain",
            args.downsample,
            volume.dims()
        ));
    }
    notes.extend(r.chosen);
    Ok(Prepared {
        resolved: r.resolved,
        notes,
        volume,
        label,
        scene: r.scene,
        camera: r.camera,
        size: r.size,
        format: args.format,
        read_ms,
        phantom,
    })
}
