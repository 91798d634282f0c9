//! Reads are bounded by what a file can be: a FIFO or device named as a
//! volume, TF or sidecar is refused at once (never blocks, never grows
//! memory), text files are capped, a folder or a link loop is named as
//! what it is, and a DICOM header is walked (every length checked against
//! the file) before a parser allocates anything for it.

mod common;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use common::dicom::Dicom;
use dicom_dictionary_std::tags;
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

/// Writes a slice at z whose Series Description's VR `LO` became A4 4F.
fn damaged_slice(path: &std::path::Path, z: f64) {
    Dicom::slice(z, "1.2.3").write(path);
    let mut bytes = std::fs::read(path).unwrap();
    let tag = tags::SERIES_DESCRIPTION;
    let header = [tag.0.to_le_bytes(), tag.1.to_le_bytes()].concat();
    let at = bytes
        .windows(6)
        .position(|w| w[..4] == header[..] && &w[4..] == b"LO")
        .expect("a Series Description");
    bytes[at + 4] = 0xA4;
    std::fs::write(path, bytes).unwrap();
}

/// A DICOM whose Series Description's VR `LO` became the byte A4 and `O`:
/// dicom-rs read a 4-byte length there and spent 30 s and 2.4 GB on a
/// 84 KB file; the walk refuses it at once, naming the element. In a
/// folder the damaged slice is left out with a warning that says why.
#[test]
fn a_dicom_element_of_no_vr_is_refused_at_once() {
    let path = scratch("vr.dcm");
    damaged_slice(&path, 0.0);
    let err = quickly("a VR of A4 4F", || {
        Volume::read(&path, &ReadOptions::default())
    });
    let said = "element (0008,103E) has VR bytes A4 4F, not a DICOM VR";
    assert!(err.contains(said), "{err}");
    let dir = scratch("series");
    std::fs::create_dir_all(&dir).unwrap();
    Dicom::slice(0.0, "1.2.3").write(&dir.join("1.dcm"));
    Dicom::slice(1.0, "1.2.3").write(&dir.join("2.dcm"));
    damaged_slice(&dir.join("3.dcm"), 2.0);
    let v = Volume::read(&dir, &ReadOptions::default()).unwrap();
    assert_eq!(v.dims[2], 2);
    assert!(
        v.warnings.len() == 1 && v.warnings[0].contains("3.dcm") && v.warnings[0].contains(said),
        "{:?}",
        v.warnings
    );
}
