//! `--tolerance E`: the cheapest settings whose *estimated* error is at most
//! E, the RMSE of premultiplied RGB over black in display units (0–1), as
//! `voxray sweep` measures it.
//!
//! The estimate is made on the scene itself, on a sparse subset of its rays:
//! the same camera at a smaller image (about 128² rays; every one a ray of
//! the full image's family, so the RMSE over them estimates the full
//! image's). There each candidate is compared with a probe reference:
//! - a phantom with an analytic field (blob, sphere, slab, Marschner–Lobb):
//!   its analytic image (`render::analytic`), so the estimate includes the
//!   reconstruction error no setting removes;
//! - composite: post-classification at δ = 1/32 with every sample, the
//!   reference of `voxray sweep` (`--reference fine`);
//! - mip, minip, average, distance, iso: exact integration, which has no step
//!   error (float rounding: `tests/integration.rs`).
//!
//! Candidates: δ on a ladder √2 apart from 4 down to 1/16, post and preint
//! for composite (pre never converges), and exact integration for the other
//! modes; early termination at A = 1 − E/4, whose bound (1 − A)·max colour is
//! E/4. Each ladder is walked from its coarse end and stops at the first δ
//! that meets E (finer ones cost more). The choice is the candidate of least
//! cost (samples × a per-sample cost measured per method) among those whose
//! estimate is at most E / [`MARGIN`].

use anyhow::{bail, Result};
use serde::Serialize;

use crate::render::metrics::ImageError;
use crate::render::{analytic, Camera, Classification, Frame, Integration, Mode, Renderer, Scene};
use crate::volume::{Phantom, Volume};

/// Estimates must be this far inside E: the probe is a sample of the rays,
/// and its reference is not the truth.
pub const MARGIN: f64 = 1.1;

/// The step of the probe's fine reference: `sweep --reference fine`'s.
pub const REFERENCE_STEP: f64 = 1.0 / 32.0;

/// Rays in a probe, about (fewer when the image has fewer).
const PROBE_RAYS: f64 = 16384.0;

/// One setting tried on the probe.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// None under exact integration, which has no step.
    pub step: Option<f64>,
    pub classification: &'static str,
    pub integration: &'static str,
    /// The estimated RMSE of the full image.
    pub estimate: f64,
    /// Samples the probe took (cells, under exact integration).
    pub samples: u64,
    /// Samples × the method's cost per sample, relative to post.
    pub cost: f64,
    #[serde(skip)]
    scene: Scene,
}

/// What `--tolerance` chose, and why, for `--stats`.
#[derive(Debug, Clone, Serialize)]
pub struct Choice {
    pub tolerance: f64,
    pub estimate: f64,
    /// None under exact integration, which has no step.
    pub step: Option<f64>,
    /// Composite only, as the early exit.
    pub classification: Option<&'static str>,
    pub integration: &'static str,
    pub early_exit: Option<f64>,
    /// The probe image's size, and how many renders it took.
    pub probe: [u32; 2],
    pub renders: usize,
    /// Host ms of every probe render.
    pub probe_ms: f64,
    pub candidates: Vec<Candidate>,
    #[serde(skip)]
    pub scene: Scene,
}

/// The ladder of steps, coarse to fine: 4, 2√2, 2, …, 1/16.
pub fn ladder() -> Vec<f64> {
    (0..=12)
        .map(|k| 4.0 * 0.5f64.powf(k as f64 / 2.0))
        .collect()
}

/// Cost per sample relative to post (lavapipe, the chest CT with CT-Bone):
/// pre-integration's table lookups, its split at the table's edges and
/// curvature shift (unshaded, 384², δ = ½: 20.6–29.2 against 45.0 M
/// samples/s), and lit, its second table lookup and second lighting (384²:
/// 16.1–16.5 against 37.6–40.8 M/s; `docs/sweep_ct.csv`, 256²: 2.0–3.1×).
pub fn cost_per_sample(scene: &Scene) -> f64 {
    match (scene.integration, scene.classification) {
        (Integration::Exact, _) => EXACT_COST,
        (_, Classification::Preint) if scene.needs_gradients() => 2.8,
        (_, Classification::Preint) => 1.8,
        _ => 1.0,
    }
}

/// Cost of a cell under exact integration relative to a post sample,
/// per unit counted (`voxray bench … --integration exact` against `--steps
/// 0.5`, 256², three runs each): the chest CT's DRR 6.7–9.6 against
/// 5.1–6.0 ns (1.3–1.6×), the 48³ blob's MIP 9.2 against 5.4 ns (1.7×).
const EXACT_COST: f64 = 1.5;

/// One method's ladder, walked from its coarse end until a rung's
/// estimate reaches `target`, then the step between that rung and the last
/// one that missed where a power law through the two reaches it (the √2
/// ladder alone could cost up to 1.41×). A rung dearer than `budget` (the
/// best choice of the methods walked before) ends the walk: finer ones cost
/// more still. (Jumping ahead to the rung a power law predicts was tried:
/// it overshot on the MNI brain, 2–3× the cheapest cost, and landed a DRR
/// between rungs where the probe missed a one-pixel sliver: 4.7e-3 for 1e-3.)
fn walk(
    mut s: Scene,
    target: f64,
    budget: f64,
    probe: &mut impl FnMut(&Scene) -> Result<(Frame, u64)>,
    reference: &Frame,
) -> Result<Vec<Candidate>> {
    let mut out: Vec<Candidate> = Vec::new();
    let mut missed: Option<(f64, f64)> = None;
    for step in ladder() {
        s.step = step;
        let c = tried(&s, probe, reference)?;
        let (estimate, cost) = (c.estimate, c.cost);
        out.push(c);
        if cost > budget {
            break;
        }
        if estimate > target {
            missed = Some((step, estimate));
            continue;
        }
        // Aimed 5% inside the target: a power law between rungs is a guess.
        if let Some(between) = missed.and_then(|m| interpolate(m, (step, estimate), target / 1.05))
        {
            s.step = between;
            out.push(tried(&s, probe, reference)?);
        }
        break;
    }
    Ok(out)
}

/// Exact integration, where it costs at most [`EXACT_PREMIUM`]× `best`:
/// it has no error to estimate, and a probe does not see every ray (one
/// pixel of the chest CT's DRR, a chord shorter than a step, holds 4.7e-3
/// of RMSE at 192² for every δ ≥ ½; the probe's rays miss it).
fn prefer_exact(candidates: &[Candidate], best: &Candidate, e: f64) -> Candidate {
    candidates
        .iter()
        .find(|c| {
            c.scene.integration == Integration::Exact
                && c.estimate * MARGIN <= e
                && c.cost <= EXACT_PREMIUM * best.cost
        })
        .unwrap_or(best)
        .clone()
}

/// How much more exact integration may cost than the cheapest sampled choice.
const EXACT_PREMIUM: f64 = 1.5;

/// The least costly candidate estimated to meet `e`.
fn cheapest(candidates: &[Candidate], e: f64) -> Option<&Candidate> {
    candidates
        .iter()
        .filter(|c| c.estimate * MARGIN <= e)
        .min_by(|a, b| a.cost.total_cmp(&b.cost))
}

/// The step between `(coarse, its estimate)`, which missed `target`, and
/// `(fine, its estimate)`, which met it, where a power law through the two
/// reaches the target; None where the estimates do not fall with the step.
fn interpolate((coarse, e0): (f64, f64), (fine, e1): (f64, f64), target: f64) -> Option<f64> {
    if !(e1 > 0.0 && e0 > e1 && target < e0) {
        return None;
    }
    let t = (target / e0).ln() / (e1 / e0).ln();
    let step = coarse * (fine / coarse).powf(t);
    (step > fine * 1.02).then_some(step)
}

/// The probe size for a `w` × `h` image: its shape, about [`PROBE_RAYS`] rays.
fn probe_size(w: u32, h: u32) -> (u32, u32) {
    let scale = ((w as f64 * h as f64) / PROBE_RAYS).sqrt().max(1.0);
    let side = |n: u32| ((n as f64 / scale).round() as u32).max(1);
    (side(w), side(h))
}

/// A phantom with an analytic field, generated at `n`³ as `volume`: the
/// probe's reference is then its analytic image, so reconstruction error
/// (which no setting removes) is estimated too.
pub type Analytic<'a> = (Phantom, u32, &'a Volume);

/// Chooses the settings of `scene` for tolerance `e` (see the module doc).
pub fn choose(
    renderer: &mut Renderer,
    scene: &Scene,
    camera: &Camera,
    (w, h): (u32, u32),
    e: f64,
    analytic: Option<Analytic>,
) -> Result<Choice> {
    check(e)?;
    let (pw, ph) = probe_size(w, h);
    let started = std::time::Instant::now();
    let renders = std::cell::Cell::new(0);
    let mut probe = |s: &Scene| -> Result<(Frame, u64)> {
        renders.set(renders.get() + 1);
        let (frame, stats) = renderer.render(s, camera, pw, ph)?;
        Ok((frame, stats.samples))
    };
    let composite = scene.mode == Mode::Composite;
    let base = Scene {
        // The bound (1 − A)·max colour is E/4; only composite terminates.
        early_exit: if composite {
            1.0 - e / 4.0
        } else {
            scene.early_exit
        },
        integration: Integration::Sampled,
        ..scene.clone()
    };
    let exact = analytic.and_then(|(phantom, n, volume)| {
        analytic::render(phantom, n, volume, &base, camera, (pw, ph)).ok()
    });
    let (reference, mut candidates) = match exact {
        Some(pixels) => (Frame::from_f64(pw, ph, &pixels), Vec::new()),
        None => probe_reference(&base, &mut probe)?,
    };
    let reference_is_exact = !candidates.is_empty();
    for s in methods(&base) {
        if s.integration == Integration::Exact {
            // Unless it is the reference itself (a candidate already).
            if !reference_is_exact {
                candidates.push(tried(&s, &mut probe, &reference)?);
            }
            continue;
        }
        let budget = cheapest(&candidates, e).map_or(f64::INFINITY, |c| c.cost);
        candidates.extend(walk(s, e / MARGIN, budget, &mut probe, &reference)?);
    }
    let probe_ms = started.elapsed().as_secs_f64() * 1e3;
    let Some(best) = cheapest(&candidates, e).map(|best| prefer_exact(&candidates, best, e)) else {
        let least = candidates
            .iter()
            .map(|c| c.estimate)
            .fold(f64::INFINITY, f64::min);
        bail!(
            "--tolerance {e}: no setting is estimated to meet it (the least estimate is {least:.2e}, down to δ = {}); ask for more, or render with --step",
            ladder().last().copied().unwrap_or(0.0)
        );
    };
    Ok(Choice {
        tolerance: e,
        estimate: best.estimate,
        step: best.step,
        classification: composite.then_some(best.classification),
        integration: best.integration,
        early_exit: composite.then_some(best.scene.early_exit),
        probe: [pw, ph],
        renders: renders.get(),
        probe_ms,
        candidates,
        scene: best.scene,
    })
}

/// Refuses a tolerance that is not an RMSE in display units.
pub fn check(e: f64) -> Result<()> {
    if !(e.is_finite() && e > 0.0 && e < 1.0) {
        bail!("--tolerance {e}: an RMSE in display units, in (0, 1)");
    }
    Ok(())
}

/// The probe's reference image where no analytic one exists, and the
/// candidates it already is: exact integration where the scene allows it
/// (itself a candidate, of no error), else what `voxray sweep --reference
/// fine` measures against (post-classification at [`REFERENCE_STEP`],
/// every sample, no jitter, sampled along rays).
fn probe_reference(
    base: &Scene,
    probe: &mut impl FnMut(&Scene) -> Result<(Frame, u64)>,
) -> Result<(Frame, Vec<Candidate>)> {
    let exact = Scene {
        integration: Integration::Exact,
        ..base.clone()
    };
    if base.mode != Mode::Composite && exact.validate().is_ok() {
        let (frame, samples) = probe(&exact)?;
        let itself = candidate(&exact, &frame, samples, &frame)?;
        return Ok((frame, vec![itself]));
    }
    let fine = Scene {
        step: REFERENCE_STEP,
        classification: Classification::Post,
        early_exit: 1.0,
        jitter: None,
        sampling: crate::render::Sampling::Ray,
        ..base.clone()
    };
    Ok((probe(&fine)?.0, Vec::new()))
}

/// The methods a scene's ladders are walked with (valid ones only).
fn methods(base: &Scene) -> Vec<Scene> {
    let with = |classification, integration| Scene {
        classification,
        integration,
        ..base.clone()
    };
    let all = if base.mode == Mode::Composite {
        vec![
            with(Classification::Post, Integration::Sampled),
            with(Classification::Preint, Integration::Sampled),
        ]
    } else {
        vec![
            with(Classification::Post, Integration::Sampled),
            with(Classification::Post, Integration::Exact),
        ]
    };
    all.into_iter().filter(|s| s.validate().is_ok()).collect()
}

/// `s` rendered on the probe and estimated against `reference`.
fn tried(
    s: &Scene,
    probe: &mut impl FnMut(&Scene) -> Result<(Frame, u64)>,
    reference: &Frame,
) -> Result<Candidate> {
    let (frame, samples) = probe(s)?;
    candidate(s, &frame, samples, reference)
}

/// `s`'s probe `frame` (of `samples`) as a candidate against `reference`.
fn candidate(s: &Scene, frame: &Frame, samples: u64, reference: &Frame) -> Result<Candidate> {
    let exact = s.integration == Integration::Exact;
    Ok(Candidate {
        step: (!exact).then_some(s.step),
        classification: s.classification.name(),
        integration: s.integration.name(),
        estimate: ImageError::between(frame, reference)?.rmse,
        samples,
        cost: samples as f64 * cost_per_sample(s),
        scene: s.clone(),
    })
}

/// `--tolerance` for a prepared scene about to be rendered with `renderer`
/// seen by `camera` at `size` (of its first frame, when there are several):
/// the choice (its scene replaces the prepared one), or None without it.
pub(super) fn apply(
    args: &super::SceneArgs,
    renderer: &mut Renderer,
    (scene, analytic): (&Scene, Option<Analytic>),
    (camera, size): (&Camera, (u32, u32)),
) -> Result<Option<Choice>> {
    let Some(e) = args.tolerance else {
        return Ok(None);
    };
    let choice = choose(renderer, scene, camera, size, e, analytic)?;
    if !args.quiet {
        eprintln!(
            "voxray: --tolerance {e}: chose {} (estimated RMSE {:.2e}; {} probe renders at {}×{}, {:.0} ms)",
            choice.flags(),
            choice.estimate,
            choice.renders,
            choice.probe[0],
            choice.probe[1],
            choice.probe_ms
        );
    }
    Ok(Some(choice))
}

impl Choice {
    /// The choice as the options that give it.
    pub fn flags(&self) -> String {
        let mut out = match self.step {
            Some(step) => format!("--step {step}"),
            None => "--integration exact".into(),
        };
        if let Some(c) = self.classification {
            out += &format!(" --classification {c}");
        }
        if let Some(a) = self.early_exit {
            out += &format!(" --early-exit {a}");
        }
        out
    }

    /// `resolved` (the parameters `--stats` and a PNG record) as chosen.
    pub fn patch(&self, resolved: &mut serde_json::Value) {
        let s = &self.scene;
        resolved["step"] = s.step.into();
        resolved["early_exit"] = s.early_exit.into();
        resolved["classification"] = s.classification.name().into();
        resolved["integration"] = s.integration.name().into();
        resolved["tolerance"] = self.tolerance.into();
    }
}
