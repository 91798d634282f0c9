//! Opening the files a user names: regular files only (a FIFO would block
//! forever, a device never end), and text read no further than a cap.
#![forbid(unsafe_code)]

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};
use crate::output::io_message;

/// The largest header, sidecar or TF file voxray reads (16 MiB).
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// Opens `path` for reading if it is a regular file (symbolic links followed).
pub fn open_regular(path: &Path) -> Result<File> {
    let meta = std::fs::metadata(path).map_err(|e| Error::volume(path, io_message(&e)))?;
    if meta.is_dir() {
        return Err(Error::volume(path, "is a folder, not a file"));
    }
    if !meta.is_file() {
        return Err(Error::volume(
            path,
            "not a regular file (a FIFO, socket or device): voxray reads files",
        ));
    }
    File::open(path).map_err(|e| Error::volume(path, io_message(&e)))
}

/// The text of a regular file of at most `cap` bytes.
pub fn read_text(path: &Path, cap: u64) -> Result<String> {
    let mut bytes = Vec::new();
    open_regular(path)?
        .take(cap + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::volume(path, io_message(&e)))?;
    if bytes.len() as u64 > cap {
        return Err(Error::volume(
            path,
            format!("longer than the {cap} bytes a text file may have here"),
        ));
    }
    String::from_utf8(bytes).map_err(|_| Error::volume(path, "not UTF-8 text"))
}

/// The most resident memory this process has held so far (`VmHWM` in
/// /proc/self/status), where the kernel says.
pub fn peak_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// The memory the kernel says a process can still take without swapping
/// (`MemAvailable` in /proc/meminfo), where it says.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}
