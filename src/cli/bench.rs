//! `voxray bench`: each step with and without skipping, timed N times after a
//! warm-up, as a table and (with --json) a JSON array.

use anyhow::{bail, Context, Result};
use serde::Serialize;

use super::{open_gpu, prepare, BenchArgs};
use crate::render::{Gpu, Renderer, Scene};

#[derive(Debug, Serialize)]
struct Row {
    device: String,
    mode: &'static str,
    image: [u32; 2],
    /// None under `--integration exact` or `voxels`, which have no step.
    step: Option<f64>,
    skip: bool,
    brick: [u32; 3],
    repeat: u32,
    median_ms: f64,
    min_ms: f64,
    /// Median wall time of a whole `render` call: host work, submission,
    /// the march and the image's readback.
    median_wall_ms: f64,
    samples: u64,
    samples_per_second: f64,
    /// Samples the same frame takes without skipping.
    samples_without_skip: u64,
    bricks_visited: u64,
    bricks_skipped: u64,
    /// Median time without skipping over median time of this row.
    speedup: f64,
}

pub(super) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

pub fn run(args: &BenchArgs, given: &super::Given) -> Result<()> {
    if args.repeat == 0 || args.steps.is_empty() {
        bail!("--repeat must be at least 1 and --steps must name a step");
    }
    if let Some(path) = &args.json {
        super::check_outputs(&[path], &super::inputs(&args.scene))?;
    }
    let gpu = open_gpu(&args.scene)?;
    let mut p = prepare(&args.scene, &gpu, given)?;
    if let Some(path) = &args.json {
        super::check_outputs(&[path], &p.volume.files)?;
    }
    p.tell();
    let log = gpu.message_log();
    let mut renderer = Renderer::new(&gpu, &p.volume, p.format).context(p.label.clone())?;
    if args.scene.tolerance.is_some() && given.has("steps") {
        bail!("--steps has no effect here: --tolerance chooses the step");
    }
    if let Some(choice) = super::tolerance::apply(
        &args.scene,
        &mut renderer,
        (&p.scene, p.analytic()),
        (&p.camera, p.size),
    )? {
        p.scene = choice.scene;
    }
    let steps: Vec<Option<f64>> = if p.scene.integration.closed_form() {
        if given.has("steps") {
            bail!(
                "--steps has no effect here: --integration {} has no step",
                p.scene.integration.name()
            );
        }
        vec![None]
    } else if args.scene.tolerance.is_some() {
        vec![Some(p.scene.step)]
    } else {
        args.steps.iter().copied().map(Some).collect()
    };
    for &step in &steps {
        Scene {
            step: step.unwrap_or(p.scene.step),
            ..p.scene.clone()
        }
        .validate()?;
    }
    let (w, h) = p.size;
    let total = steps.len() as u64 * 2 * (args.repeat as u64 + 1);
    let bar = super::progress(total, "renders");
    let mut rows = Vec::new();
    for &step in &steps {
        let mut pair = Vec::new();
        for skip in [false, true] {
            let scene = Scene {
                step: step.unwrap_or(p.scene.step),
                skip,
                ..p.scene.clone()
            };
            bar.set_message(format!(
                "step {} skip {}",
                super::sweep::step_text(step),
                if skip { "on" } else { "off" }
            ));
            renderer.render(&scene, &p.camera, w, h)?; // warm-up: pipelines, gradient, bricks
            bar.inc(1);
            let mut times = Vec::new();
            let mut walls = Vec::new();
            let mut last = None;
            for _ in 0..args.repeat {
                let (_, stats) = renderer.render(&scene, &p.camera, w, h)?;
                times.push(stats.gpu.march_ms);
                walls.push(stats.wall_ms);
                last = Some(stats);
                bar.inc(1);
            }
            let stats = last.context("no timed render")?;
            let min_ms = times.iter().copied().fold(f64::INFINITY, f64::min);
            pair.push((skip, median(times), min_ms, median(walls), stats));
        }
        let (base_ms, base_samples) = (pair[0].1, pair[0].4.samples);
        for (skip, median_ms, min_ms, median_wall_ms, s) in pair {
            rows.push(Row {
                device: s.device.clone(),
                mode: s.mode,
                image: s.image,
                step,
                skip,
                brick: s.brick,
                repeat: args.repeat,
                median_ms,
                min_ms,
                median_wall_ms,
                samples: s.samples,
                samples_per_second: s.samples as f64 / (median_ms / 1e3),
                samples_without_skip: base_samples,
                bricks_visited: s.bricks_visited,
                bricks_skipped: s.bricks_skipped,
                speedup: base_ms / median_ms,
            });
        }
    }
    bar.finish_and_clear();
    drop(renderer);
    drop(gpu);
    Gpu::check_validation(&log)?;

    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&rows)? + "\n";
        crate::output::write_atomically(path, text.as_bytes())?;
    }
    out!(
        "{:>6} {:>4} {:>10} {:>10} {:>8} {:>12} {:>10} {:>9} {:>12} {:>12} {:>8}",
        "step",
        "skip",
        "median ms",
        "min ms",
        "wall ms",
        "samples",
        "Msamp/s",
        "of full",
        "walk steps",
        "jumps",
        "speedup"
    );
    for r in &rows {
        out!(
            "{:>6} {:>4} {:>10.1} {:>10.1} {:>8.1} {:>12} {:>10.1} {:>8.1}% {:>12} {:>12} {:>7.2}x",
            super::sweep::step_text(r.step),
            if r.skip { "on" } else { "off" },
            r.median_ms,
            r.min_ms,
            r.median_wall_ms,
            r.samples,
            r.samples_per_second / 1e6,
            100.0 * r.samples as f64 / r.samples_without_skip.max(1) as f64,
            r.bricks_visited,
            r.bricks_skipped,
            r.speedup
        );
    }
    Ok(())
}
