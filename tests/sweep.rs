//! `voxray bench` and `voxray sweep`: their tables, CSVs and charts, and the
//! error sources `sweep --sources` separates.

mod common;

use common::{validation_flag, voxray};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("sweep", name)
}

/// `voxray bench` times every step with and without skipping and writes
/// JSON rows whose sample counts agree with the skip-off baseline. (The
/// sphere's corner bricks lie wholly outside it: σ = 0 is above their max.)
#[test]
fn bench_reports_every_step_both_ways() {
    let json = scratch("bench.json");
    let mut args = vec![
        "bench",
        "--phantom",
        "sphere",
        "--phantom-size",
        "48",
        "--size",
        "24x24",
        "--mode",
        "iso",
        "--iso",
        "0",
        "--steps",
        "1,2",
        "--repeat",
        "2",
        "--json",
        json.to_str().unwrap(),
    ];
    args.extend(validation_flag());
    let o = voxray(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 4, "two steps × skip off/on");
    for pair in rows.chunks(2) {
        let (off, on) = (&pair[0], &pair[1]);
        assert_eq!(off["skip"], false);
        assert_eq!(on["skip"], true);
        assert_eq!(off["step"], on["step"]);
        assert_eq!(on["samples_without_skip"], off["samples"]);
        assert!(on["samples"].as_u64().unwrap() < off["samples"].as_u64().unwrap());
        assert!(on["median_ms"].as_f64().unwrap() > 0.0);
    }
    let table = String::from_utf8_lossy(&o.stdout);
    assert_eq!(table.lines().count(), 5, "header + 4 rows:\n{table}");
}

#[test]
fn sweep_writes_csv_and_chart() {
    let csv = scratch("sweep.csv");
    let chart = scratch("sweep.png");
    let tf = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/tf/narrow_peak.json");
    let mut args = vec![
        "sweep",
        "--phantom",
        "blob",
        "--phantom-size",
        "32",
        "--tf",
        tf,
        "--shading",
        "off",
        "--size",
        "48x48",
        "--steps",
        "0.5,2",
        "--methods",
        "post,preint,pre,jitter",
        "--repeat",
        "1",
        "-o",
        csv.to_str().unwrap(),
    ];
    let font = Path::new("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf").exists();
    if font || std::env::var_os("CI").is_some() {
        args.extend(["--chart", chart.to_str().unwrap()]);
    } else {
        eprintln!("note: no DejaVu font; the chart is not drawn (outside CI only)");
    }
    args.extend(validation_flag());
    let o = voxray(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("method,step,ms,samples,rmse,max_abs,psnr,ssim")
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), 8, "4 methods × 2 steps");
    let rmse = |method: &str, step: &str| -> f64 {
        let row = rows
            .iter()
            .find(|r| r[0] == method && r[1] == step)
            .unwrap_or_else(|| panic!("no row {method} {step}"));
        for field in &row[2..] {
            assert!(field.parse::<f64>().is_ok_and(f64::is_finite), "{row:?}");
        }
        row[4].parse().unwrap()
    };
    // The narrow peak: post loses it as the step grows, preint does not.
    assert!(rmse("post", "2") > rmse("post", "0.5"));
    assert!(rmse("preint", "2") * 3.0 < rmse("post", "2"));
    if args.contains(&"--chart") {
        let img = image::open(&chart).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (1200, 520));
        // Curves are drawn in colour on white: some pixels are saturated.
        let coloured = img
            .pixels()
            .filter(|p| p.0.iter().max().unwrap() - p.0.iter().min().unwrap() > 100)
            .count();
        assert!(coloured > 500, "only {coloured} coloured pixels");
    }
}

/// `voxray sweep … --sources` with `args` (its CSV output added): the rows
/// as (source, step, RMSE).
fn sources_rows(args: &[&str], csv: &std::path::Path) -> Vec<(String, String, f64)> {
    let mut all = vec!["sweep", "--sources", "-q", "-o", csv.to_str().unwrap()];
    all.extend_from_slice(args);
    let run = voxray(&all);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    std::fs::read_to_string(csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].to_string(), f[1].to_string(), f[2].parse().unwrap())
        })
        .collect()
}

/// `sweep --sources` separates what the step costs from what early
/// termination, R16 texels and reconstruction add: at --early-exit 0.99 the
/// blob's termination error (its bound, 1 − A, is 10× the default's) is
/// larger than the default's by more than 5×, the step's error falls with
/// δ, and the reconstruction is one step-independent row.
#[test]
fn sweep_sources_separates_the_errors() {
    let rows = |early_exit: &str| {
        let csv = scratch(&format!("sources_{early_exit}.csv"));
        let args = [
            "--phantom",
            "blob",
            "--phantom-size",
            "32",
            "--size",
            "48x48",
            "--steps",
            "0.25,1,4",
            "--reference",
            "exact",
            "--early-exit",
            early_exit,
        ];
        sources_rows(&args, &csv)
    };
    let at = |rows: &[(String, String, f64)], source: &str, step: &str| {
        rows.iter()
            .find(|r| r.0 == source && r.1 == step)
            .unwrap_or_else(|| panic!("no {source} at {step}: {rows:?}"))
            .2
    };
    let coarse = rows("0.99");
    let default = rows("0.999");
    assert!(at(&coarse, "early-exit", "1") > 5.0 * at(&default, "early-exit", "1"));
    assert!(at(&default, "step", "0.25") < at(&default, "step", "1"));
    assert!(at(&default, "step", "1") < at(&default, "step", "4"));
    assert!(at(&default, "reconstruction", "") > 0.0);
    assert!(
        at(&default, "r16", "1") < 1e-4,
        "R16 holds a smooth blob to 1/65535"
    );
}

/// The tables and the gradient texture are sources of their own. A TF peak
/// 0.1 wide baked into 16 entries (a step of 1/15) loses its shape: its
/// `tf-table` row (16 against 64 entries) is at least 100× the default's
/// (4096 against 16384; measured 5.6e-2 against 6.9e-6); pre-integration's
/// table at 16 entries per axis likewise (8.7e-3 against 6.4e-5 at 256).
/// `gradient-f16` is a row only where the scene reads RGBA16F gradients:
/// shaded (measured 1.25e-5 on this blob), not `--gradients texture-f32`,
/// not unshaded.
#[test]
fn sweep_sources_separates_tables_and_gradients() {
    let tf = scratch("peak.json");
    std::fs::write(
        &tf,
        r#"{"points": [{"value": 0, "rgba": [0,0,0,0]}, {"value": 0.45, "rgba": [0,0,0,0]}, {"value": 0.5, "rgba": [1,0.8,0.5,0.6]}, {"value": 0.55, "rgba": [0,0,0,0]}, {"value": 1, "rgba": [0,0,0,0]}]}"#,
    )
    .unwrap();
    let rows = |name: &str, extra: &[&str]| {
        let csv = scratch(&format!("tables_{name}.csv"));
        let mut args = vec![
            "--phantom",
            "blob",
            "--phantom-size",
            "32",
            "--size",
            "48x48",
            "--steps",
            "1",
            "--reference",
            "exact",
            "--tf",
            tf.to_str().unwrap(),
        ];
        args.extend(extra);
        sources_rows(&args, &csv)
    };
    let at = |rows: &[(String, String, f64)], source: &str| {
        rows.iter().find(|r| r.0 == source).map(|r| r.2)
    };
    let default = rows("default", &[]);
    let coarse = rows("coarse", &["--tf-entries", "16"]);
    assert!(at(&coarse, "tf-table").unwrap() > 100.0 * at(&default, "tf-table").unwrap());
    assert!(
        at(&default, "preint-table").is_none(),
        "post has no pre-integration table"
    );
    let preint = rows("preint", &["--classification", "preint"]);
    let coarse = rows(
        "preint16",
        &["--classification", "preint", "--preint-entries", "16"],
    );
    assert!(at(&coarse, "preint-table").unwrap() > 100.0 * at(&preint, "preint-table").unwrap());
    assert!(at(&default, "gradient-f16").unwrap() > 1e-6);
    for extra in [["--gradients", "texture-f32"], ["--shading", "off"]] {
        let none = rows(extra[1], &extra);
        assert!(at(&none, "gradient-f16").is_none(), "{extra:?}: {none:?}");
    }
}
