//! Shared by the fuzz targets: each writes the input to a scratch file named
//! for its format and reads it back. Errors are fine; panics, aborts, hangs
//! and runaway allocations are what the fuzzer looks for.

use std::path::PathBuf;

use voxray::volume::{ReadOptions, Volume};

/// A scratch path per process (libFuzzer may run several).
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxray-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    dir.join(name)
}

/// Writes `data` as `name` and reads it as a volume with default options.
pub fn read_as(name: &str, data: &[u8]) {
    let path = scratch(name);
    if std::fs::write(&path, data).is_ok() {
        let _ = Volume::read(&path, &ReadOptions::default());
    }
}

/// A raw-volume sidecar: the input is the JSON, beside a small raw file.
pub fn read_sidecar(data: &[u8]) {
    let _ = std::fs::write(scratch("v.raw"), [0u8; 96]);
    read_as("v.json", data);
}

/// The structured generator of `tests/structured.rs`, on libFuzzer's bytes.
#[path = "../../tests/common/headers.rs"]
mod headers;

/// Builds a case from `data` (formats, sizes, offsets, short data) and
/// panics where the reader does other than the case expects; slowness is
/// left to libFuzzer's own `-timeout`.
pub fn structured(data: &[u8]) {
    let case = headers::case(&mut headers::Choices(data));
    let dir = scratch("structured");
    let _ = std::fs::create_dir_all(&dir);
    match case.check(&dir) {
        Err(why) if !why.starts_with("took") => panic!("{}: {why}", case.what),
        _ => {}
    }
}
