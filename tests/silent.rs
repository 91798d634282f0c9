//! No silent flags: an option the user typed that the scene would ignore is
//! refused in one line naming why (defaults never are), and a
//! `--downsample` larger than a side is rendered with a warning.

mod common;

const SMALL: [&str; 6] = ["--phantom", "blob", "--phantom-size", "8", "--size", "8x8"];

fn run(extra: &[&str]) -> (Option<i32>, String) {
    let out = common::scratch_in("silent", "x.png");
    let mut args = vec!["render", "-o", out.to_str().unwrap()];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(extra);
    let o = common::voxray(&args);
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn ignored_options_are_refused() {
    let tf2d = common::scratch_in("silent", "t.json");
    std::fs::write(
        &tf2d,
        r#"{"gradient_range": [0, 1], "bands": [{"gradient": 0, "points": [{"value": 0, "rgba": [1, 1, 1, 1]}]}]}"#,
    )
    .unwrap();
    let cases: [(&[&str], &str); 11] = [
        (
            &["--mode", "iso", "--window", "200,1000"],
            "--window has no effect",
        ),
        (
            &["--tf", "gray", "--tf2d", tf2d.to_str().unwrap()],
            "--tf has no effect",
        ),
        (&["--mode", "mip", "--iso", "100"], "--iso has no effect"),
        (
            &["--mode", "mip", "--shading", "off"],
            "--shading has no effect",
        ),
        (
            &["--shading", "off", "--ambient", "0.3"],
            "--ambient has no effect",
        ),
        (
            &["--shading", "off", "--light", "1,0,0"],
            "--light has no effect",
        ),
        (
            &["--mode", "average", "--early-exit", "0.5"],
            "--early-exit has no effect",
        ),
        (
            &["--mode", "mip", "--gradient-opacity", "0,1"],
            "--gradient-opacity has no effect",
        ),
        (&["--ortho", "--fov", "20"], "--fov has no effect"),
        (
            &["--shading", "off", "--gradients", "on-the-fly"],
            "--gradients has no effect",
        ),
        (
            &["--classification", "post", "--preint-entries", "512"],
            "--preint-entries has no effect",
        ),
    ];
    for (extra, message) in cases {
        let (code, err) = run(extra);
        assert_eq!(code, Some(1), "{extra:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{extra:?}: one line: {err}");
        assert!(err.contains(message), "{extra:?}: {err}");
    }
    // The same options where they do something pass.
    for extra in [
        &["--mode", "mip", "--window", "0,1"][..],
        &["--mode", "iso", "--iso", "0.5"],
        &["--ambient", "0.3", "--light", "1,0,0"],
        &["--mode", "average"],
        &[
            "--classification",
            "preint",
            "--preint-entries",
            "64",
            "--tf-entries",
            "512",
        ],
        // Shadows dim unshaded composite by the ambient share, along the light.
        &[
            "--shading",
            "off",
            "--shadows",
            "ray",
            "--ambient",
            "0.3",
            "--light",
            "1,0,0",
        ],
    ] {
        let (code, err) = run(extra);
        assert_eq!(code, Some(0), "{extra:?}: {err}");
    }
}

#[test]
fn bench_refuses_a_step_beside_steps() {
    let o = common::voxray(&[
        "bench",
        "--phantom",
        "blob",
        "--step",
        "1",
        "--steps",
        "0.5",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("'--step <STEP>' cannot be used with '--steps <STEPS>'"),
        "{err}"
    );
}

#[test]
fn a_downsample_past_a_side_is_a_warning() {
    let (code, err) = run(&["--downsample", "10"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains(
            "warning: --downsample 10 is more than a side of [8, 8, 8] holds: [1, 1, 1] remain"
        ),
        "{err}"
    );
}

/// A sweep whose methods include preint uses `--preint-entries` whatever
/// the scene's own classification; one without refuses it.
#[test]
fn sweep_methods_count_as_using_the_preint_table() {
    let csv = common::scratch_in("silent", "sweep.csv");
    let run = |methods: &str| {
        let mut args = vec!["sweep", "-q", "-o", csv.to_str().unwrap(), "--steps", "1"];
        args.extend_from_slice(&SMALL);
        args.extend_from_slice(&["--classification", "post", "--preint-entries", "64"]);
        args.extend_from_slice(&["--methods", methods]);
        common::voxray(&args)
    };
    let used = run("post,preint");
    assert!(
        used.status.success(),
        "{}",
        String::from_utf8_lossy(&used.stderr)
    );
    let unused = run("post");
    assert_eq!(unused.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&unused.stderr).contains("--preint-entries has no effect"));
}
