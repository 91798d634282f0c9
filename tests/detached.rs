//! Data files that a header names: protected as inputs (no output may
//! overwrite one), and with `--confine-data` kept inside the header's folder.

mod common;

use std::path::{Path, PathBuf};

use voxray::volume::{ReadOptions, Volume};

/// A folder `name` holding `data.nhdr` whose data file is `data_file`
/// (8 uint8 voxels, 2×2×2), and that data file where `at` says.
fn detached(name: &str, data_file: &str, at: &Path) -> PathBuf {
    let dir = common::scratch_in("detached", name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let header = format!(
        "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\ndata file: {data_file}\n"
    );
    std::fs::write(dir.join("data.nhdr"), header).unwrap();
    std::fs::write(at, [0u8, 1, 2, 3, 4, 5, 6, 7]).unwrap();
    dir.join("data.nhdr")
}

fn confined() -> ReadOptions {
    ReadOptions {
        confine_data: true,
        ..ReadOptions::default()
    }
}

#[test]
fn confine_data_keeps_data_files_in_the_header_folder() {
    let outside = common::scratch_in("detached", "outside.raw");
    let header = detached("out", "../outside.raw", &outside);
    // By default a header may name a file anywhere (NRRD allows it)…
    let v = Volume::read(&header, &ReadOptions::default()).unwrap();
    assert_eq!(v.data, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    assert_eq!(v.files.len(), 2, "header and data file: {:?}", v.files);
    // …with --confine-data only inside its own folder, links followed.
    let err = Volume::read(&header, &confined()).unwrap_err().to_string();
    assert!(
        err.contains("--confine-data") && err.contains("../outside.raw"),
        "{err}"
    );
    let dir = header.parent().unwrap();
    std::os::unix::fs::symlink(&outside, dir.join("link.raw")).unwrap();
    std::fs::write(
        &header,
        std::fs::read_to_string(&header)
            .unwrap()
            .replace("../outside.raw", "link.raw"),
    )
    .unwrap();
    let err = Volume::read(&header, &confined()).unwrap_err().to_string();
    assert!(err.contains("--confine-data"), "a link out: {err}");
    let inside = detached(
        "in",
        "inside.raw",
        &common::scratch_in("detached", "in").join("inside.raw"),
    );
    assert!(Volume::read(&inside, &confined()).is_ok());
    let absolute = detached(
        "abs",
        "/etc/passwd",
        &common::scratch_in("detached", "unused.raw"),
    );
    let err = Volume::read(&absolute, &confined())
        .unwrap_err()
        .to_string();
    assert!(err.contains("/etc/passwd"), "{err}");
}

/// An output onto a header's data file is refused before anything is
/// written, and the data file is left as it was.
#[test]
fn an_output_may_not_overwrite_a_data_file() {
    let dir = common::scratch_in("detached", "png");
    let header = detached("png", "voxels.png", &dir.join("voxels.png"));
    let data = header.with_file_name("voxels.png");
    let before = std::fs::read(&data).unwrap();
    let run = common::voxray(&[
        "render",
        header.to_str().unwrap(),
        "--size",
        "8x8",
        "-o",
        data.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(err.contains("would overwrite the input"), "{err}");
    assert_eq!(std::fs::read(&data).unwrap(), before);
}
