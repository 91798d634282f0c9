//! `mpirun -np R voxray render …` (the `mpi` feature): sort-last across
//! ranks. Every rank reads the volume and cuts it the same way
//! (render::bricked::Cut, more pieces than the device needs when R asks
//! for them), marches its slab of pieces (sort_last::shares) on its own
//! device, and the partial images meet by direct send: rank b composites
//! band b of the image from every rank's partial (sort_last::composite),
//! and rank 0 gathers the bands and writes the image.

use std::time::Instant;

use anyhow::{bail, Context, Result};
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use serde_json::json;

use super::prepare::{prepare_shared, Prepared};
use super::{check_outputs, inputs, open_gpu, timeline, Given, RenderArgs};
use crate::render::bricked::{sort_last, Cut};
use crate::render::{Frame, FrameStats, Gpu, OutputKind};
use crate::volume::{Share, Source, Voxels};

/// Renders one frame across the ranks, rank 0 writing it; false when MPI
/// finds this process alone (render it as one). A rank that fails or
/// panics says so and aborts the job (the others would wait for it).
pub fn render(args: &RenderArgs, given: &Given) -> Result<bool> {
    let Some(universe) = mpi::initialize() else {
        bail!("MPI was started already");
    };
    let world = universe.world();
    if world.size() < 2 {
        return Ok(false);
    }
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        render_rank(args, given, &world)
    }));
    match run {
        Ok(Ok(())) => Ok(true),
        Ok(Err(e)) => {
            eprintln!("voxray: error: rank {}: {e:#}", world.rank());
            world.abort(1)
        }
        Err(_) => world.abort(2),
    }
}

fn render_rank(args: &RenderArgs, given: &Given, world: &SimpleCommunicator) -> Result<()> {
    if args.orbit.is_some() || args.cameras.is_some() || !args.more.is_empty() {
        bail!("under mpirun, one frame of one volume a call (no --orbit, --cameras, more volumes) for now");
    }
    if args.scene.tolerance.is_some() {
        bail!("under mpirun, --tolerance does not apply (it chooses on a whole volume)");
    }
    let mut time = timeline::Timeline::new();
    OutputKind::of(&args.output)?;
    let stats_file = args.stats.as_ref().and_then(|s| s.as_deref());
    let outputs: Vec<&std::path::Path> = std::iter::once(args.output.as_path())
        .chain(stats_file)
        .collect();
    check_outputs(&outputs, &inputs(&args.scene))?;
    let scene = super::SceneArgs {
        device: device_of(args),
        ..args.scene.clone()
    };
    let gpu = open_gpu(&scene)?;
    time.mark("device");
    let p = prepare_shared(&args.scene, given, &Ranks(world))?;
    time.mark("scene");
    let (image, stats, ranks) = frame(world, &gpu, &p, args.device_memory)?;
    time.mark("frame");
    let log = gpu.message_log();
    drop(gpu);
    Gpu::check_validation(&log)?;
    match image {
        Some(image) => write(args, &p, (image, stats, ranks), time),
        None => Ok(()), // rank 0 writes
    }
}

/// This rank's share of the frame of `p`, marched and met with the
/// others': the image (rank 0), the statistics (samples summed over the
/// ranks) and what `--stats` says of the ranks.
fn frame(
    world: &SimpleCommunicator,
    gpu: &Gpu,
    p: &Prepared<Source>,
    budget: Option<u64>,
) -> Result<(Option<Frame>, FrameStats, serde_json::Value)> {
    let (rank, ranks) = (world.rank() as usize, world.size() as usize);
    let started = Instant::now();
    // Every rank cuts for the least device of them all: the same pieces.
    let limits = least_limits(world, gpu.limits());
    let (mut cut, axis, shares) = share(limits, p, budget.unwrap_or(u64::MAX), ranks)?;
    cut.states = true;
    let mine = &shares[rank];
    let mut slot = None;
    let whole = match cut.needs_ranges() {
        true => Some(all_ranges(world, cut.ranges(&mut slot, gpu, mine)?)),
        false => None,
    };
    let (partial, mut stats) = cut.march(&mut slot, gpu, &cut.order(mine), whole)?;
    drop(slot);
    let mut samples = 0u64;
    world.all_reduce_into(&stats.samples, &mut samples, SystemOperation::sum());
    stats.samples = samples;
    let render_ms = ms(started);
    let started = Instant::now();
    let (image, sent) = direct_send(world, &partial, (&cut, &cut.meet(axis)))?;
    let peak = crate::input::peak_memory().unwrap_or(0);
    let mut peaks = vec![0u64; ranks];
    world.all_gather_into(&peak, &mut peaks[..]);
    let said = json!({
        "ranks": ranks,
        "slab_axis": axis,
        "pieces_per_rank": shares.iter().map(Vec::len).collect::<Vec<_>>(),
        "render_ms_rank0": render_ms,
        "composite_ms_rank0": ms(started),
        "bytes_sent_per_rank": sent,
        "host_peak_bytes_per_rank": peaks,
        "note": "samples are every rank's; times, bricks and memory rank 0's",
    });
    Ok((image, stats, said))
}

/// Rank 0: the image and its `--stats` report written, then the notes.
fn write(
    args: &RenderArgs,
    p: &Prepared<Source>,
    (image, stats, ranks): (Frame, FrameStats, serde_json::Value),
    mut time: timeline::Timeline,
) -> Result<()> {
    let background = args.scene.background.map(|c| c as f32);
    let bytes = match OutputKind::of(&args.output)? {
        OutputKind::Png => image.encode_png(background, &[("voxray", &p.resolved.to_string())])?,
        kind => image.encode(kind, background)?,
    };
    time.mark("encode");
    let count = ranks["ranks"].as_u64().unwrap_or(0);
    let report = |time: &timeline::Timeline| {
        let mut value = serde_json::to_value(&stats)?;
        value["read_ms"] = json!(p.read_ms);
        let per_rank = ranks["pieces_per_rank"].as_array();
        let pieces = per_rank.map_or(0, |v| v.iter().filter_map(|n| n.as_u64()).sum::<u64>());
        value["pieces"] = json!(pieces);
        value["in_place"] = json!(matches!(p.volume, Source::Disk(_)));
        value["ranks"] = ranks.clone();
        value["resolved"] = p.resolved.clone();
        value["process"] = time.to_json();
        Ok(serde_json::to_string_pretty(&value)? + "\n")
    };
    super::write_outputs(args, &bytes, time, report)?;
    tell(args, p, count as usize);
    Ok(())
}

fn tell(args: &RenderArgs, p: &Prepared<Source>, ranks: usize) {
    p.tell();
    if !args.scene.quiet {
        eprintln!(
            "voxray: wrote {} ({}×{}, {}, across {ranks} ranks)",
            args.output.display(),
            p.size.0,
            p.size.1,
            p.scene.mode.name()
        );
    }
}

/// This rank's device: `--device` when given, else with several GPUs on
/// the node, the local rank's among them, round robin (None: the default).
fn device_of(args: &RenderArgs) -> Option<String> {
    if args.scene.device.is_some() {
        return args.scene.device.clone();
    }
    let local = [
        "OMPI_COMM_WORLD_LOCAL_RANK",
        "SLURM_LOCALID",
        "MPI_LOCALRANKID",
    ]
    .iter()
    .find_map(|v| std::env::var(v).ok()?.parse::<usize>().ok())?;
    let gpus: Vec<usize> = Gpu::devices()
        .ok()?
        .into_iter()
        .filter(|d| d.kind.contains("GPU"))
        .map(|d| d.index)
        .collect();
    (gpus.len() > 1).then(|| gpus[local % gpus.len()].to_string())
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

/// The cut of `p`'s volume whose pieces give every one of `ranks` a slab:
/// the pieces that fit `budget` on a device of `limits`, halved until an
/// axis has a layer a rank.
fn share<'a>(
    limits: crate::vk::Limits,
    p: &'a Prepared<Source>,
    budget: u64,
    ranks: usize,
) -> Result<(Cut<'a>, usize, Vec<Vec<usize>>)> {
    let mut budget = budget.min(p.volume.voxels().saturating_mul(64));
    let mut layers = 0;
    loop {
        let view = (&p.scene, &p.camera);
        let cut = match Cut::within(limits, (&p.volume, p.format), budget, view, p.size) {
            Ok(cut) => cut,
            Err(_) if layers > 0 => bail!(
                "{}: {ranks} ranks are more than the {layers} layers of pieces its bricks make \
                 along any axis: use fewer ranks, or smaller --brick",
                p.label
            ),
            Err(e) => return Err(e).context(p.label.clone()),
        };
        if let Some((axis, shares)) = sort_last::shares(&cut.pieces, ranks) {
            return Ok((cut, axis, shares));
        }
        layers = sort_last::layers(&cut.pieces)
            .into_iter()
            .max()
            .unwrap_or(0);
        budget /= 2;
    }
}

/// The least of every rank's device limits that a cut depends on.
fn least_limits(world: &SimpleCommunicator, mut limits: crate::vk::Limits) -> crate::vk::Limits {
    let own = [
        limits.device_local_heap_bytes,
        limits.max_allocation_bytes,
        u64::from(limits.max_image_dimension_3d),
    ];
    let mut least = [0u64; 3];
    world.all_reduce_into(&own[..], &mut least[..], SystemOperation::min());
    limits.device_local_heap_bytes = least[0];
    limits.max_allocation_bytes = least[1];
    limits.max_image_dimension_3d = u32::try_from(least[2]).unwrap_or(u32::MAX);
    limits
}

/// The ranks sharing the passes over a volume left in its file (its scan,
/// histogram and content box): each its part, reduced across the world.
struct Ranks<'a>(&'a SimpleCommunicator);

impl Share for Ranks<'_> {
    fn rank(&self) -> (usize, usize) {
        (self.0.rank() as usize, self.0.size() as usize)
    }

    fn min(&self, values: &mut [f64]) {
        let mine = values.to_vec();
        self.0
            .all_reduce_into(&mine[..], values, SystemOperation::min());
    }

    fn max(&self, values: &mut [f64]) {
        let mine = values.to_vec();
        self.0
            .all_reduce_into(&mine[..], values, SystemOperation::max());
    }

    fn sum(&self, values: &mut [u64]) {
        let mine = values.to_vec();
        self.0
            .all_reduce_into(&mine[..], values, SystemOperation::sum());
    }
}

/// Every rank's brick ranges of its own bricks ([+max, −max] elsewhere)
/// made the whole volume's: the least low and the greatest high of each.
fn all_ranges(world: &SimpleCommunicator, own: Vec<[f32; 2]>) -> Vec<[f32; 2]> {
    let lo: Vec<f32> = own.iter().map(|r| r[0]).collect();
    let hi: Vec<f32> = own.iter().map(|r| r[1]).collect();
    let (mut all_lo, mut all_hi) = (vec![0.0f32; lo.len()], vec![0.0f32; hi.len()]);
    world.all_reduce_into(&lo[..], &mut all_lo[..], SystemOperation::min());
    world.all_reduce_into(&hi[..], &mut all_hi[..], SystemOperation::max());
    all_lo
        .into_iter()
        .zip(all_hi)
        .map(|(l, h)| [l, h])
        .collect()
}

/// Direct send: band b of the image (⌈H / R⌉ rows) goes from every rank to
/// rank b, which composites it; rank 0 gathers the bands. Returns the
/// image (rank 0) and the bytes this rank sent.
fn direct_send(
    world: &SimpleCommunicator,
    partial: &Frame,
    (cut, meet): (&Cut, &sort_last::Meet),
) -> Result<(Option<Frame>, u64)> {
    let (rank, ranks) = (world.rank() as usize, world.size() as usize);
    let (w, h) = (partial.width as usize, partial.height as usize);
    let band = h.div_ceil(ranks);
    let block = band * w; // pixels a band holds, the last padded
    let rows = |b: usize| (b * band).min(h)..((b + 1) * band).min(h);
    let mut send = vec![[0.0f32; 4]; block * ranks];
    for b in 0..ranks {
        let r = rows(b);
        let n = r.len() * w;
        send[b * block..b * block + n]
            .copy_from_slice(&partial.pixels[r.start * w..r.start * w + n]);
    }
    let mut recv = vec![[0.0f32; 4]; block * ranks];
    let as_floats = |p: &[[f32; 4]]| bytemuck::cast_slice::<[f32; 4], f32>(p).to_vec();
    let mut flat = vec![0.0f32; block * ranks * 4];
    world.all_to_all_into(&as_floats(&send)[..], &mut flat[..]);
    recv.copy_from_slice(bytemuck::cast_slice(&flat));
    let mine = rows(rank);
    let n = mine.len() * w;
    let partials: Vec<&[[f32; 4]]> = (0..ranks)
        .map(|s| &recv[s * block..s * block + n])
        .collect();
    let range = mine.start as u32..mine.end as u32;
    let geometry = (&cut.frame, w as u32, h as u32);
    let mut done = sort_last::composite(meet, &partials, geometry, range)?;
    done.resize(block, [0.0; 4]);
    let root = world.process_at_rank(0);
    let band_bytes = (block * 16) as u64;
    let sent = band_bytes * (ranks as u64 - 1) + if rank == 0 { 0 } else { band_bytes };
    if rank != 0 {
        root.gather_into(&as_floats(&done)[..]);
        return Ok((None, sent));
    }
    let mut all = vec![0.0f32; block * ranks * 4];
    root.gather_into_root(&as_floats(&done)[..], &mut all[..]);
    all.truncate(w * h * 4);
    let pixels = bytemuck::cast_slice::<f32, [f32; 4]>(&all).to_vec();
    let (width, height) = (partial.width, partial.height);
    Ok((
        Some(Frame {
            width,
            height,
            pixels,
        }),
        sent,
    ))
}
