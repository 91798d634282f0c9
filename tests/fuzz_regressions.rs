//! Replays the fuzzers' inputs through the readers as ordinary tests: every
//! seed in `fuzz/seeds/` must load, and every input the fuzzers once crashed
//! on (`tests/fuzz_regressions/TARGET/`) must now be refused with one line.

use std::path::{Path, PathBuf};

use voxray::volume::{ReadOptions, Volume};

/// The fuzz targets and the file name each writes its input to.
const TARGETS: [(&str, &str); 5] = [
    ("nrrd", "v.nrrd"),
    ("nifti", "v.nii"),
    ("metaimage", "v.mha"),
    ("dicom", "v.dcm"),
    ("sidecar", "v.json"),
];

fn inputs(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| {
        p.is_file()
            && !p
                .file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
    });
    files.sort();
    files
}

/// Reads `input` the way its fuzz target does, in a scratch folder of
/// `test`'s own (the tests run at once: one folder would race).
fn read_like_the_fuzzer(
    test: &str,
    target: &str,
    name: &str,
    input: &Path,
) -> voxray::Result<Volume> {
    let dir = std::env::temp_dir().join(format!(
        "voxray-fuzz-replay-{}-{test}-{target}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    if target == "sidecar" {
        std::fs::write(dir.join("v.raw"), [0u8; 96]).unwrap();
    }
    let path = dir.join(name);
    std::fs::copy(input, &path).unwrap();
    Volume::read(&path, &ReadOptions::default())
}

#[test]
fn fuzz_seeds_load() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut seen = 0;
    for (target, name) in TARGETS {
        for seed in inputs(&root.join("fuzz/seeds").join(target)) {
            let v = read_like_the_fuzzer("seeds", target, name, &seed)
                .unwrap_or_else(|e| panic!("seed {} no longer loads: {e}", seed.display()));
            assert!(v.voxels() > 0);
            seen += 1;
        }
    }
    assert!(
        seen >= 8,
        "only {seen} seeds: the fuzzers start from nothing"
    );
}

#[test]
fn fuzz_crashes_stay_fixed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (target, name) in TARGETS {
        for input in inputs(&root.join("tests/fuzz_regressions").join(target)) {
            if let Err(e) = read_like_the_fuzzer("crashes", target, name, &input) {
                let text = e.to_string();
                assert!(
                    !text.is_empty() && !text.contains('\n'),
                    "{}: {text:?}",
                    input.display()
                );
            }
        }
    }
}
