//! Reads are bounded by what a file can be: a FIFO or device named as a
//! volume, TF or sidecar is refused at once (never blocks, never grows
//! memory), text files are capped, and a folder or a link loop is named as
//! what it is.

mod common;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use voxray::render::tf2d::TransferFunction2D;
use voxray::render::TransferFunction;
use voxray::volume::{ReadOptions, Volume};

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("unbounded", name)
}

fn quickly<T>(what: &str, f: impl FnOnce() -> voxray::Result<T>) -> String {
    let started = Instant::now();
    let result = f();
    assert!(
        started.elapsed() < Duration::from_secs(2),
        "{what}: too slow"
    );
    match result {
        Ok(_) => panic!("{what}: accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn devices_and_fifos_are_refused_at_once() {
    let zero = scratch("zero.json");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let err = quickly("a TF on /dev/zero", || TransferFunction::load(&zero));
    assert!(err.contains("not a regular file"), "{err}");
    let err = quickly("a 2D TF on /dev/zero", || TransferFunction2D::load(&zero));
    assert!(err.contains("not a regular file"), "{err}");
    let err = quickly("a sidecar on /dev/zero", || {
        Volume::read(&zero, &ReadOptions::default())
    });
    assert!(err.contains("not a regular file"), "{err}");
    let fifo = scratch("pipe.nrrd");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let err = quickly("a FIFO", || Volume::read(&fifo, &ReadOptions::default()));
        assert!(err.contains("not a regular file"), "{err}");
    } else {
        eprintln!("note: no mkfifo; the FIFO case is skipped");
    }
}

#[test]
fn text_files_are_capped() {
    let big = scratch("big.json");
    let file = std::fs::File::create(&big).unwrap();
    file.set_len(voxray::input::MAX_TEXT_BYTES + 1).unwrap(); // sparse
    let err = quickly("a 16 MiB TF", || TransferFunction::load(&big));
    assert!(err.contains("longer than"), "{err}");
}

#[test]
fn folders_and_link_loops_say_what_they_are() {
    let dir = scratch("folder.nrrd");
    std::fs::create_dir_all(&dir).unwrap();
    let err = quickly("a folder", || Volume::read(&dir, &ReadOptions::default()));
    assert!(err.contains("is a folder"), "{err}");
    let a = scratch("loop-a.nrrd");
    let b = scratch("loop-b.nrrd");
    std::os::unix::fs::symlink(&b, &a).unwrap();
    std::os::unix::fs::symlink(&a, &b).unwrap();
    let err = quickly("a link loop", || Volume::read(&a, &ReadOptions::default()));
    assert!(err.to_lowercase().contains("symbolic links"), "{err}");
    assert!(!err.contains("os error"), "{err}");
}
