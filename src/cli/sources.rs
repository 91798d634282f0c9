//! `voxray sweep --sources`: which error dominates at each step. At each δ
//! the scene is rendered with every other source exact — no early
//! termination, R32F values, an RGBA32F gradient texture, TF and
//! pre-integration tables four times as fine — and compared with the
//! reference: the step's own error. Each source is then put back alone and
//! compared with that image: the error it adds. Early termination at the
//! scene's `--early-exit` (composite), R16 texels against R32F, the
//! scene's table sizes, RGBA16F gradients (shaded or gradient-opacity
//! composite). With `--reference exact` (a phantom's analytic field) the
//! steps are measured against the trilinear image at `--reference-step`,
//! and that image against the analytic one is the reconstruction's error,
//! which no step removes. Nothing is timed (`--repeat` does not apply). One
//! renderer at a time holds the volume: R32F with RGBA32F gradients for the
//! steps and the sources it can put back, then R16, then R32F with RGBA16F
//! gradients; the size limit is the first's, checked before the read.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Context, Result};

use super::sweep::reference_frame;
use super::{sweep_chart, Reference, SweepArgs};
use crate::render::metrics::ImageError;
use crate::render::{
    Classification, Frame, Gpu, Gradients, Mode, Renderer, Scene, TableSizes, TexelFormat,
};

/// What one source adds at one step (None: a source no step changes).
#[derive(Debug, Clone)]
pub struct Contribution {
    pub source: &'static str,
    pub step: Option<f64>,
    pub error: ImageError,
}

/// The scene at `step` with every source but the step exact: no early
/// termination, RGBA32F gradients where it reads a texture, tables four
/// times as fine (within the device's 1D image limit).
fn all_exact(scene: &Scene, step: f64, max_1d: u32) -> Scene {
    let fine = TableSizes {
        tf: (4 * scene.tables.tf).min(TableSizes::MAX.tf).min(max_1d),
        preint: (4 * scene.tables.preint).min(TableSizes::MAX.preint),
    };
    Scene {
        step,
        early_exit: 1.0,
        gradients: scene.gradients.exact(),
        tables: fine,
        ..scene.clone()
    }
}

/// The sources put back one at a time into `all` (see the top of the
/// file) that the exact renderer measures: each one's name and scene, where
/// the user's scene has it.
fn put_back(scene: &Scene, all: &Scene) -> Vec<(&'static str, Scene)> {
    let mut out = Vec::new();
    let mut add = |source, changed: Scene| {
        if changed != *all {
            out.push((source, changed));
        }
    };
    if scene.mode == Mode::Composite {
        add(
            "early-exit",
            Scene {
                early_exit: scene.early_exit,
                ..all.clone()
            },
        );
    }
    if scene.tf2d.is_none() {
        let tables = TableSizes {
            tf: scene.tables.tf,
            ..all.tables
        };
        add(
            "tf-table",
            Scene {
                tables,
                ..all.clone()
            },
        );
    }
    if scene.classification == Classification::Preint {
        let tables = TableSizes {
            preint: scene.tables.preint,
            ..all.tables
        };
        add(
            "preint-table",
            Scene {
                tables,
                ..all.clone()
            },
        );
    }
    out
}

pub fn run(args: &SweepArgs, given: &super::Given) -> Result<()> {
    if args.steps.is_empty() {
        bail!("--steps must name a step");
    }
    if args.scene.integration.closed_form() {
        bail!(
            "--sources measures what sampling costs; --integration {} takes no samples",
            args.scene.integration.name()
        );
    }
    let (gpu, p) = super::sweep::start(args, given, true)?;
    let log = gpu.message_log();
    let max_1d = gpu.limits().max_image_dimension_1d;
    let exact = |step| all_exact(&p.scene, step, max_1d);
    // RGBA16F gradients where the scene reads them from a texture.
    let halves = p.scene.needs_gradient_texture() && p.scene.gradients == Gradients::Texture;
    let per_step = 2 + put_back(&p.scene, &exact(1.0)).len() + usize::from(halves);
    let bar = super::progress((args.steps.len() * per_step) as u64 + 2, "renders");
    // One renderer at a time: the device holds one copy of the volume.
    let renderer = |format| Renderer::new(&gpu, &p.volume, Some(format)).context(p.label.clone());
    let (mut rows, bases) = exact_pass(args, &p, renderer(TexelFormat::R32F)?, (&exact, &bar))?;
    let against_bases = |renderer: Renderer, source, change: &dyn Fn(Scene) -> Scene| {
        measure_against(renderer, (source, change), (&p, &bases), (&exact, &bar))
    };
    rows.extend(against_bases(renderer(TexelFormat::R16)?, "r16", &|s| s)?);
    if halves {
        let half = |s: Scene| Scene {
            gradients: Gradients::Texture,
            ..s
        };
        rows.extend(against_bases(
            renderer(TexelFormat::R32F)?,
            "gradient-f16",
            &half,
        )?);
    }
    bar.finish_and_clear();
    drop(gpu);
    Gpu::check_validation(&log)?;
    write(args, &rows, &p.label)?;
    print(&rows, &args.steps)
}

/// Each step and its base image (every source but the step exact).
type Bases = Vec<(f64, Frame)>;

/// The renders of the exact renderer: the reference (and, with `--reference
/// exact`, the reconstruction), and per step the base (the step's own
/// error) and the sources it puts back. Returns the rows and each step's base.
fn exact_pass(
    args: &SweepArgs,
    p: &super::prepare::Prepared,
    mut renderer: Renderer,
    (exact, bar): (&dyn Fn(f64) -> Scene, &indicatif::ProgressBar),
) -> Result<(Vec<Contribution>, Bases)> {
    let (w, h) = p.size;
    let mut reference = reference_frame(args, (p, &exact(p.scene.step)), &mut renderer, bar)?;
    bar.inc(1);
    let mut rows = Vec::new();
    if args.reference == Reference::Exact {
        // The analytic field's image against the trilinear one's limit: the
        // reconstruction; the steps are then measured against that limit.
        let fine = renderer
            .render(&exact(args.reference_step), &p.camera, w, h)?
            .0;
        rows.push(contribution("reconstruction", None, &fine, &reference)?);
        reference = fine;
    }
    bar.inc(1);
    let mut bases = Vec::new();
    for &step in &args.steps {
        bar.set_message(format!("step {step}"));
        let all = exact(step);
        all.validate()?;
        let base = renderer.render(&all, &p.camera, w, h)?.0;
        rows.push(contribution("step", Some(step), &base, &reference)?);
        bar.inc(1);
        for (source, scene) in put_back(&p.scene, &all) {
            let image = renderer.render(&scene, &p.camera, w, h)?.0;
            rows.push(contribution(source, Some(step), &image, &base)?);
            bar.inc(1);
        }
        bases.push((step, base));
    }
    Ok((rows, bases))
}

/// `source`: `renderer` at each step's exact scene, changed by `change`,
/// against that step's base.
fn measure_against(
    mut renderer: Renderer,
    (source, change): (&'static str, &dyn Fn(Scene) -> Scene),
    (p, bases): (&super::prepare::Prepared, &[(f64, Frame)]),
    (exact, bar): (&dyn Fn(f64) -> Scene, &indicatif::ProgressBar),
) -> Result<Vec<Contribution>> {
    let (w, h) = p.size;
    let mut rows = Vec::new();
    for (step, base) in bases {
        let image = renderer.render(&change(exact(*step)), &p.camera, w, h)?.0;
        rows.push(contribution(source, Some(*step), &image, base)?);
        bar.inc(1);
    }
    Ok(rows)
}

fn contribution(
    source: &'static str,
    step: Option<f64>,
    image: &Frame,
    against: &Frame,
) -> Result<Contribution> {
    Ok(Contribution {
        source,
        step,
        error: ImageError::between(image, against)?,
    })
}

fn write(args: &SweepArgs, rows: &[Contribution], label: &str) -> Result<()> {
    let mut csv = String::from("source,step,rmse,max_abs,psnr\n");
    for c in rows {
        let e = c.error;
        let step = c.step.map_or(String::new(), |s| s.to_string());
        let _ = writeln!(
            csv,
            "{},{step},{:.6e},{:.6e},{:.3}",
            c.source, e.rmse, e.max_abs, e.psnr
        );
    }
    let chart = match &args.chart {
        Some(path) => Some((path.as_path(), sweep_chart::draw_sources(rows, label)?)),
        None => None,
    };
    let mut files: Vec<(&Path, &[u8])> = vec![(&args.output, csv.as_bytes())];
    files.extend(chart.iter().map(|(path, png)| (*path, png.as_slice())));
    Ok(crate::output::write_all_atomically(&files)?)
}

/// A table of RMSE per step and source, and the source that dominates.
fn print(rows: &[Contribution], steps: &[f64]) -> Result<()> {
    let mut sources: Vec<&str> = Vec::new();
    for c in rows {
        if !sources.contains(&c.source) {
            sources.push(c.source);
        }
    }
    let mut head = format!("{:>7}", "step");
    for s in &sources {
        let _ = write!(head, " {s:>14}");
    }
    out!("{head} {:>14}", "dominant");
    for &step in steps {
        let mut line = format!("{step:>7}");
        let mut top = ("-", 0.0);
        for s in &sources {
            let found = rows
                .iter()
                .find(|c| c.source == *s && c.step.is_none_or(|t| t == step));
            match found {
                Some(c) => {
                    let _ = write!(line, " {:>14.2e}", c.error.rmse);
                    if c.error.rmse > top.1 {
                        top = (c.source, c.error.rmse);
                    }
                }
                None => {
                    let _ = write!(line, " {:>14}", "-");
                }
            }
        }
        out!("{line} {:>14}", top.0);
    }
    Ok(())
}
