//! `voxray sweep`: accuracy against speed. Every method at every step is
//! rendered, timed (median GPU ms of its passes over `--repeat` renders) and
//! compared with a reference image; rows go to a CSV and, with `--chart`,
//! to a plot of error against time and error against step.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Context, Result};

use super::bench::median;
use super::{open_gpu, prepare, sweep_chart, Reference, SweepArgs};
use crate::render::metrics::ImageError;
use crate::render::{Classification, Frame, Gpu, Integration, Renderer, Sampling, Scene, Shadows};

/// A step as the table prints it; "-" for exact integration, which has none.
pub fn step_text(step: Option<f64>) -> String {
    step.map_or("-".into(), |s| s.to_string())
}

/// One way of marching a scene, as the sweep names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Classification(Classification),
    /// Post-classification with per-pixel jittered sample phases (seed 1).
    Jitter,
    /// Post-classification sampled on view-aligned or axis-aligned planes.
    Sampling(Sampling),
    /// Iso/distance without bisection: the hit is the first sample inside.
    NoRefine,
    /// Composite with shadow rays or the shadow volume.
    Shadows(Shadows),
    /// MIP, MinIP, average, iso, distance integrated per cell in closed form:
    /// one point, at no step.
    Exact,
    /// What `--tolerance` chose (not a `--methods` name: one point).
    Tolerance,
}

impl Method {
    /// Every method, in the order `--help` lists them.
    const ALL: [Method; 10] = [
        Method::Classification(Classification::Post),
        Method::Classification(Classification::Pre),
        Method::Classification(Classification::Preint),
        Method::Jitter,
        Method::Sampling(Sampling::ViewSlices),
        Method::Sampling(Sampling::ObjectSlices),
        Method::NoRefine,
        Method::Shadows(Shadows::Ray),
        Method::Shadows(Shadows::Volume),
        Method::Exact,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Classification(c) => c.name(),
            Method::Jitter => "jitter",
            Method::Sampling(s) => s.name(),
            Method::NoRefine => "norefine",
            Method::Shadows(Shadows::Ray) => "shadow-ray",
            Method::Shadows(_) => "shadow-volume",
            Method::Exact => "exact",
            Method::Tolerance => "tolerance",
        }
    }

    fn apply(self, scene: &Scene, step: f64) -> Scene {
        let mut out = Scene {
            step,
            classification: Classification::Post,
            jitter: None,
            sampling: Sampling::Ray,
            integration: Integration::Sampled,
            ..scene.clone()
        };
        match self {
            Method::Classification(c) => out.classification = c,
            Method::Jitter => out.jitter = Some(1),
            Method::Sampling(s) => out.sampling = s,
            Method::NoRefine => out.refine = Some(0),
            Method::Shadows(s) => out.shadows = s,
            Method::Exact => out.integration = Integration::Exact,
            // Not a `--methods` name: the tolerance row's scene is chosen (`run`).
            Method::Tolerance => {}
        }
        out
    }

    /// The steps this method is timed at: exact integration has none.
    fn steps(self, steps: &[f64]) -> Vec<Option<f64>> {
        match self {
            Method::Exact => vec![None],
            _ => steps.iter().copied().map(Some).collect(),
        }
    }
}

impl clap::ValueEnum for Method {
    fn value_variants<'a>() -> &'a [Self] {
        &Method::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        let value = clap::builder::PossibleValue::new(self.name());
        Some(match self {
            // `ray` and `refine` were the post method's names for sampling and iso sweeps.
            Method::Classification(Classification::Post) => value.aliases(["ray", "refine"]),
            _ => value,
        })
    }
}

/// What a sweep starts from: its outputs checked (against the inputs named,
/// then the files read), the device and the prepared scene (`exact`: within
/// what `--sources`' exact renders hold, `prepare_exact`).
pub(super) fn start(
    args: &SweepArgs,
    given: &super::Given,
    exact: bool,
) -> Result<(Gpu, super::prepare::Prepared)> {
    if args.scene.integration == Integration::Voxels {
        bail!(
            "sweep measures the trilinear field's methods against its reference; \
             --integration voxels integrates another field (nearest-neighbour boxes)"
        );
    }
    let outputs: Vec<&Path> = std::iter::once(args.output.as_path())
        .chain(args.chart.as_deref())
        .collect();
    super::check_outputs(&outputs, &super::inputs(&args.scene))?;
    let gpu = open_gpu(&args.scene)?;
    let p = if exact {
        super::prepare::prepare_exact(&args.scene, &gpu, given)?
    } else {
        prepare(&args.scene, &gpu, given)?
    };
    super::check_outputs(&outputs, &p.volume.files)?;
    p.tell();
    Ok((gpu, p))
}

/// The image the sweep measures against (`--reference`) for `scene`: the
/// prepared one, or `--sources` its every source exact.
pub(super) fn reference_frame(
    args: &SweepArgs,
    (p, scene): (&super::prepare::Prepared, &Scene),
    renderer: &mut Renderer,
    bar: &indicatif::ProgressBar,
) -> Result<Frame> {
    let (w, h) = p.size;
    Ok(match args.reference {
        Reference::Exact => {
            let Some((phantom, n)) = p.phantom else {
                bail!("--reference exact needs an analytic phantom (--phantom blob|sphere|slab|marschner-lobb); use fine");
            };
            bar.set_message("exact reference (CPU, f64)");
            let pixels =
                crate::render::analytic::render(phantom, n, &p.volume, scene, &p.camera, (w, h))?;
            Frame::from_f64(w, h, &pixels)
        }
        Reference::Cells => {
            if scene.mode == crate::render::Mode::Composite {
                bail!("--reference cells integrates mip, minip, average, distance and iso exactly; composite has fine and exact");
            }
            bar.set_message("exact integration");
            let scene = Method::Exact.apply(scene, scene.step);
            scene.validate()?;
            renderer.render(&scene, &p.camera, w, h)?.0
        }
        Reference::Fine => {
            let step = args.reference_step;
            bar.set_message(format!("reference at step {step}"));
            let mut scene = Method::Classification(Classification::Post).apply(scene, step);
            // A reference takes every sample: early termination is an error source of its own.
            scene.early_exit = 1.0;
            // Shadow methods are measured against shadow rays.
            if args.methods.iter().any(|m| matches!(m, Method::Shadows(_))) {
                scene.shadows = Shadows::Ray;
            }
            renderer.render(&scene, &p.camera, w, h)?.0
        }
    })
}

/// One method at one step (none for exact integration).
#[derive(Debug, Clone)]
pub struct Point {
    pub method: Method,
    pub step: Option<f64>,
    /// Median GPU ms of the frame's passes (classification + march).
    pub ms: f64,
    pub samples: u64,
    pub error: ImageError,
}

/// `scene`, the sweep's `(method, step)`, rendered once (a warm-up,
/// measured) and timed `repeat` times.
fn measure(
    renderer: &mut Renderer,
    p: &super::prepare::Prepared,
    (scene, method, step): (&Scene, Method, Option<f64>),
    repeat: u32,
    reference: &Frame,
    bar: &indicatif::ProgressBar,
) -> Result<Point> {
    let (w, h) = p.size;
    let (frame, _) = renderer.render(scene, &p.camera, w, h)?; // warm-up
    bar.inc(1);
    let mut times = Vec::new();
    let mut samples = 0;
    for _ in 0..repeat {
        let (_, stats) = renderer.render(scene, &p.camera, w, h)?;
        times.push(stats.gpu.march_ms + stats.gpu.classification_ms);
        samples = stats.samples;
        bar.inc(1);
    }
    Ok(Point {
        method,
        step,
        ms: median(times),
        samples,
        error: ImageError::between(&frame, reference)?,
    })
}

pub fn run(args: &SweepArgs, given: &super::Given) -> Result<()> {
    if args.repeat == 0 || args.steps.is_empty() || args.methods.is_empty() {
        bail!("--repeat must be at least 1, and --steps and --methods must name something");
    }
    let methods = &args.methods;
    // A preint method uses the pre-integration table whatever the scene's classification.
    let given = match methods.contains(&Method::Classification(Classification::Preint)) {
        true => given.without("preint_entries"),
        false => given.clone(),
    };
    let (gpu, p) = start(args, &given, false)?;
    let runs: Vec<(Method, Option<f64>)> = methods
        .iter()
        .flat_map(|&m| m.steps(&args.steps).into_iter().map(move |s| (m, s)))
        .collect();
    for &(method, step) in &runs {
        method
            .apply(&p.scene, step.unwrap_or(p.scene.step))
            .validate()?;
    }
    let log = gpu.message_log();
    let mut renderer = Renderer::new(&gpu, &p.volume, p.format).context(p.label.clone())?;
    let renders = runs.len() as u64 * (args.repeat as u64 + 1) + 1;
    let bar = super::progress(renders, "renders");
    let reference = reference_frame(args, (&p, &p.scene), &mut renderer, &bar)?;
    bar.inc(1);

    let mut points = Vec::new();
    for (method, step) in runs {
        bar.set_message(format!("{} {}", method.name(), step_text(step)));
        let scene = method.apply(&p.scene, step.unwrap_or(p.scene.step));
        let run = (&scene, method, step);
        points.push(measure(
            &mut renderer,
            &p,
            run,
            args.repeat,
            &reference,
            &bar,
        )?);
    }
    let choice = bar.suspend(|| {
        super::tolerance::apply(
            &args.scene,
            &mut renderer,
            (&p.scene, p.analytic()),
            (&p.camera, p.size),
        )
    })?;
    if let Some(choice) = choice {
        bar.set_message("tolerance");
        let run = (&choice.scene, Method::Tolerance, choice.step);
        points.push(measure(
            &mut renderer,
            &p,
            run,
            args.repeat,
            &reference,
            &bar,
        )?);
    }
    bar.finish_and_clear();
    drop(renderer);
    drop(gpu);
    Gpu::check_validation(&log)?;

    let mut csv = String::from("method,step,ms,samples,rmse,max_abs,psnr,ssim\n");
    for q in &points {
        let e = q.error;
        let _ = writeln!(
            csv,
            "{},{},{:.4},{},{:.6e},{:.6e},{:.3},{:.6}",
            q.method.name(),
            q.step.map_or(String::new(), |s| s.to_string()),
            q.ms,
            q.samples,
            e.rmse,
            e.max_abs,
            e.psnr,
            e.ssim
        );
    }
    let chart = match &args.chart {
        Some(path) => Some((path, sweep_chart::draw(&points, &p.label)?)),
        None => None,
    };
    let mut files: Vec<(&Path, &[u8])> = vec![(&args.output, csv.as_bytes())];
    files.extend(
        chart
            .iter()
            .map(|(path, png)| (path.as_path(), png.as_slice())),
    );
    crate::output::write_all_atomically(&files)?;
    out!(
        "{:>8} {:>7} {:>10} {:>12} {:>10} {:>10} {:>8} {:>8}",
        "method",
        "step",
        "ms",
        "samples",
        "RMSE",
        "max err",
        "PSNR",
        "SSIM"
    );
    for q in &points {
        let e = q.error;
        out!(
            "{:>8} {:>7} {:>10.1} {:>12} {:>10.2e} {:>10.2e} {:>8.2} {:>8.4}",
            q.method.name(),
            step_text(q.step),
            q.ms,
            q.samples,
            e.rmse,
            e.max_abs,
            e.psnr,
            e.ssim
        );
    }
    Ok(())
}
