//! `--tolerance E` against the truth. For each scene (phantoms against
//! their analytic image, shared volumes against a converged one) and each
//! E in {1e-2, 3e-3, 1e-3, 3e-4}: the chosen settings' true RMSE is at most
//! E in ≥ 95% of the (scene, E) pairs, and their cost is at most 1.5× that
//! of the cheapest setting of the sweep's ladder (the same steps √2 apart,
//! post and pre-integrated, or exact integration; the default early exit)
//! that meets E. Cost is samples × the method's measured cost per sample
//! (`tolerance::cost_per_sample`): a timed test would be noise here. A pair
//! where no ladder setting meets E is not counted; one where the choice is
//! refused ("no setting is estimated to meet it") counts as a miss.

mod common;

use std::path::Path;

use voxray::cli::tolerance;
use voxray::render::{
    analytic, Camera, Classification, Frame, Integration, Mode, Renderer, Scene, TransferFunction,
};
use voxray::volume::{Phantom, ReadOptions, Volume};

const SIZE: (u32, u32) = (192, 192);
const TOLERANCES: [f64; 4] = [1e-2, 3e-3, 1e-3, 3e-4];

struct Case {
    name: &'static str,
    volume: Volume,
    phantom: Option<(Phantom, u32)>,
    scene: Scene,
}

fn camera() -> Camera {
    Camera {
        azimuth: 30.0,
        elevation: 20.0,
        zoom: 1.3,
        ..Camera::default()
    }
}

fn cases() -> Vec<Case> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let blob = Phantom::Blob.generate(48).unwrap();
    let peak = TransferFunction::load(&root.join("docs/tf/narrow_peak.json")).unwrap();
    let head = Phantom::Head.generate(64).unwrap();
    let head_tf = TransferFunction::preset("head", (0.0, 1.0)).unwrap();
    let mut out = vec![
        Case {
            name: "blob, narrow peak",
            volume: blob.clone(),
            phantom: Some((Phantom::Blob, 48)),
            scene: common::scene(Mode::Composite, peak, 0.5, 0.0, false),
        },
        Case {
            name: "blob, mip",
            volume: blob,
            phantom: Some((Phantom::Blob, 48)),
            scene: common::scene(Mode::Mip, TransferFunction::gray(0.0, 1.0), 0.5, 0.0, false),
        },
        Case {
            name: "head 64³, shaded",
            volume: head,
            phantom: None,
            scene: common::scene(Mode::Composite, head_tf, 0.5, 0.0, true),
        },
    ];
    let data = root.join("../shared/data");
    if !data.is_dir() {
        eprintln!("note: {} is absent: phantoms only", data.display());
        return out;
    }
    let read = |p: &str| Volume::read(&data.join(p), &ReadOptions::default()).unwrap();
    let ct = read("ct_lung1_pyradiomics/lung1_image.nrrd")
        .downsample(2)
        .unwrap();
    let mr = read("mri_mni152_2009a/mni_icbm152_t1_tal_nlin_sym_09a_converted.nii.gz");
    let preset = |n: &str| TransferFunction::preset(n, (0.0, 1.0)).unwrap();
    out.extend([
        Case {
            name: "chest CT, CT-Bone, shaded",
            volume: ct.clone(),
            phantom: None,
            scene: common::scene(Mode::Composite, preset("ct-bone"), 0.5, 0.0, true),
        },
        Case {
            name: "chest CT, DRR",
            volume: ct,
            phantom: None,
            scene: common::scene(
                Mode::Average,
                TransferFunction::gray(-1000.0, 200.0),
                0.5,
                0.0,
                false,
            ),
        },
        Case {
            name: "MNI brain, MR-Default, shaded",
            volume: mr,
            phantom: None,
            scene: common::scene(Mode::Composite, preset("mr-default"), 0.5, 0.0, true),
        },
    ]);
    out
}

/// The truth: the analytic image of a phantom, else the scene converged
/// (post at δ = 1/32, every sample: sweep's fine reference).
fn truth(case: &Case, renderer: &mut Renderer, camera: &Camera) -> Frame {
    if let Some((phantom, n)) = case.phantom {
        let pixels = analytic::render(phantom, n, &case.volume, &case.scene, camera, SIZE).unwrap();
        return Frame::from_f64(SIZE.0, SIZE.1, &pixels);
    }
    // The fine reference of `voxray sweep` (the issue's), for every mode.
    let scene = Scene {
        step: tolerance::REFERENCE_STEP,
        early_exit: 1.0,
        classification: Classification::Post,
        ..case.scene.clone()
    };
    renderer.render(&scene, camera, SIZE.0, SIZE.1).unwrap().0
}

/// The ladder's settings: (scene, cost, true RMSE).
fn ladder(case: &Case, renderer: &mut Renderer, camera: &Camera, truth: &Frame) -> Vec<(f64, f64)> {
    let mut scenes = Vec::new();
    let methods: &[(Classification, Integration)] = if case.scene.mode == Mode::Composite {
        &[
            (Classification::Post, Integration::Sampled),
            (Classification::Preint, Integration::Sampled),
        ]
    } else {
        &[
            (Classification::Post, Integration::Sampled),
            (Classification::Post, Integration::Exact),
        ]
    };
    for &(classification, integration) in methods {
        let steps: Vec<f64> = if integration == Integration::Exact {
            vec![0.5]
        } else {
            tolerance::ladder()
        };
        for step in steps {
            scenes.push(Scene {
                step,
                classification,
                integration,
                ..case.scene.clone()
            });
        }
    }
    scenes
        .iter()
        .map(|s| {
            let (frame, stats) = renderer.render(s, camera, SIZE.0, SIZE.1).unwrap();
            let rmse = voxray::render::metrics::ImageError::between(&frame, truth)
                .unwrap()
                .rmse;
            (stats.samples as f64 * tolerance::cost_per_sample(s), rmse)
        })
        .collect()
}

#[test]
fn tolerances_are_met_at_near_the_least_cost() {
    let (gpu, log) = common::gpu();
    let camera = camera();
    let (mut counted, mut met, mut cheap) = (0, 0, 0);
    let mut report = Vec::new();
    for case in cases() {
        let mut renderer = Renderer::new(&gpu, &case.volume, None).unwrap();
        let truth = truth(&case, &mut renderer, &camera);
        let ladder = ladder(&case, &mut renderer, &camera, &truth);
        for e in TOLERANCES {
            let cheapest = ladder
                .iter()
                .filter(|(_, rmse)| *rmse <= e)
                .map(|(cost, _)| *cost)
                .fold(f64::INFINITY, f64::min);
            if !cheapest.is_finite() {
                report.push(format!(
                    "{}, E {e:e}: no ladder setting meets it",
                    case.name
                ));
                continue;
            }
            counted += 1;
            let analytic = case.phantom.map(|(p, n)| (p, n, &case.volume));
            let chosen = tolerance::choose(&mut renderer, &case.scene, &camera, SIZE, e, analytic);
            if let (Err(why), Some(_)) = (&chosen, std::env::var_os("TOLERANCE_DEBUG")) {
                eprintln!("{}: {why}", case.name);
            }
            let Ok(choice) = chosen else {
                report.push(format!("{}, E {e:e}: refused", case.name));
                continue;
            };
            let (frame, stats) = renderer
                .render(&choice.scene, &camera, SIZE.0, SIZE.1)
                .unwrap();
            let rmse = voxray::render::metrics::ImageError::between(&frame, &truth)
                .unwrap()
                .rmse;
            let ratio = stats.samples as f64 * tolerance::cost_per_sample(&choice.scene) / cheapest;
            if std::env::var_os("TOLERANCE_DEBUG").is_some() {
                for c in &choice.candidates {
                    eprintln!(
                        "  {} {:?}: estimate {:.2e}",
                        c.classification, c.step, c.estimate
                    );
                }
                for (i, (cost, rmse)) in ladder.iter().enumerate() {
                    eprintln!("  ladder {i}: cost {cost:.3e} rmse {rmse:.2e}");
                }
            }
            met += usize::from(rmse <= e);
            cheap += usize::from(ratio <= 1.5);
            report.push(format!(
                "{}, E {e:e}: {}: estimate {:.2e}, true {rmse:.2e}, cost {ratio:.2}× the cheapest",
                case.name,
                choice.flags(),
                choice.estimate
            ));
        }
    }
    drop(gpu);
    common::assert_clean(&log);
    let report = report.join("\n");
    eprintln!("{report}");
    assert!(counted >= 8, "only {counted} pairs counted:\n{report}");
    assert!(
        met as f64 >= 0.95 * counted as f64,
        "E met in {met} of {counted}:\n{report}"
    );
    assert!(
        cheap as f64 >= 0.95 * counted as f64,
        "within 1.5× the cheapest cost in {cheap} of {counted}:\n{report}"
    );
}

/// A 16³ blob at 32², quiet: the command-line tests' scene.
const BLOB: [&str; 7] = [
    "--phantom",
    "blob",
    "--phantom-size",
    "16",
    "--size",
    "32x32",
    "-q",
];

#[test]
fn the_choice_is_reported_and_what_it_chooses_is_refused() {
    let out = common::scratch_in("tolerance", "blob.png");
    let stats = common::scratch_in("tolerance", "blob.json");
    let mut base = vec!["render"];
    base.extend(BLOB);
    let mut args = base.clone();
    args.extend(["--tolerance", "3e-3", "-o", out.to_str().unwrap()]);
    args.extend(["--stats", stats.to_str().unwrap()]);
    let run = common::voxray(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    let choice = &report["tolerance"];
    let estimate = choice["estimate"].as_f64().unwrap();
    assert!(estimate * tolerance::MARGIN <= 3e-3, "{choice}");
    // The frame is the chosen one: its step and early exit.
    assert_eq!(report["step"], choice["step"], "{report}");
    assert_eq!(choice["early_exit"].as_f64(), Some(1.0 - 3e-3 / 4.0));
    let candidates = choice["candidates"].as_array().unwrap();
    assert!(candidates
        .iter()
        .any(|c| c["estimate"].as_f64().unwrap() == estimate));
    for (extra, why) in [
        (
            &["--tolerance", "1e-3", "--step", "0.5"][..],
            "--step has no effect here: --tolerance chooses it",
        ),
        (
            &["--tolerance", "1e-3", "--classification", "post"],
            "--classification has no effect here",
        ),
        (
            &["--tolerance", "0"],
            "--tolerance 0: an RMSE in display units, in (0, 1)",
        ),
        (
            &["--tolerance", "1e-9"],
            "no setting is estimated to meet it",
        ),
    ] {
        let mut args = base.clone();
        args.extend(extra);
        args.extend(["-o", out.to_str().unwrap()]);
        let run = common::voxray(&args);
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(
            !run.status.success() && err.contains(why),
            "{extra:?}: {err}"
        );
    }
}

#[test]
fn sweep_and_bench_take_the_choice() {
    let csv = common::scratch_in("tolerance", "sweep.csv");
    let scene: Vec<&str> = BLOB.into_iter().chain(["--repeat", "1"]).collect();
    let mut args = vec!["sweep"];
    args.extend(&scene);
    args.extend([
        "--steps",
        "0.5,2",
        "--methods",
        "post",
        "--tolerance",
        "3e-3",
    ]);
    args.extend(["-o", csv.to_str().unwrap()]);
    let run = common::voxray(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let row: Vec<&str> = text
        .lines()
        .find(|l| l.starts_with("tolerance,"))
        .unwrap_or_else(|| panic!("no tolerance row:\n{text}"))
        .split(',')
        .collect();
    // method,step,ms,samples,rmse,…: the choice meets E against the sweep's reference.
    let rmse: f64 = row[4].parse().unwrap();
    assert!(rmse <= 3e-3, "{text}");
    let json = common::scratch_in("tolerance", "bench.json");
    let mut args = vec!["bench"];
    args.extend(&scene);
    args.extend(["--tolerance", "3e-3", "--json", json.to_str().unwrap()]);
    let run = common::voxray(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let rows: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2, "one step, skip off and on: {rows:?}");
    assert_eq!(
        rows[0]["step"].as_f64(),
        row[1].parse().ok(),
        "the sweep's choice"
    );
    // An orbit takes one choice for all its frames.
    let frames = common::scratch_in("tolerance", "orbit_%d.png");
    // Not quiet: the choice is said once.
    let mut args = vec!["render"];
    args.extend(&BLOB[..6]);
    args.extend([
        "--orbit",
        "2",
        "--tolerance",
        "3e-3",
        "-o",
        frames.to_str().unwrap(),
    ]);
    let run = common::voxray(&args);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert_eq!(err.matches("--tolerance 0.003: chose").count(), 1, "{err}");
}
