//! Writing outputs so that a failure never leaves a partial file or
//! clobbers an existing one: the bytes go to a temporary file beside the
//! target, which is renamed over it only once complete and flushed to disk.
//! A target that is not a regular file (`/dev/stdout`, a FIFO, `/dev/full`)
//! is written in place, and its errors reported.
#![forbid(unsafe_code)]

use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

fn failed(path: &Path, what: &str, e: std::io::Error) -> Error {
    Error::Output {
        path: path.to_path_buf(),
        message: format!("{what}: {}", io_message(&e)),
    }
}

/// An OS error's text once, without Rust's " (os error N)" suffix.
pub fn io_message(e: &std::io::Error) -> String {
    let text = e.to_string();
    match text.find(" (os error") {
        Some(i) => text[..i].to_string(),
        None => text,
    }
}

/// Refuses, before any work, an output whose folder does not exist or is
/// not a folder, or that names a folder.
pub fn check_target(path: &Path) -> Result<()> {
    let refuse = |message: &str| Error::Output {
        path: path.to_path_buf(),
        message: message.to_string(),
    };
    if path.is_dir() {
        return Err(refuse("is a folder"));
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match fs::metadata(parent) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(refuse(&format!(
            "its folder {} is not a folder",
            parent.display()
        ))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(refuse(&format!(
            "its folder {} does not exist",
            parent.display()
        ))),
        Err(e) => Err(failed(path, &format!("its folder {}", parent.display()), e)),
    }
}

/// Whether two paths name the same file (the same target once resolved).
pub fn same_file(a: &Path, b: &Path) -> bool {
    let resolve = |p: &Path| -> PathBuf {
        if let Ok(c) = fs::canonicalize(p) {
            return c;
        }
        // Not there yet: its folder resolved, and its name.
        let parent = p.parent().filter(|q| !q.as_os_str().is_empty());
        let dir = parent.map_or_else(|| fs::canonicalize("."), fs::canonicalize);
        match (dir, p.file_name()) {
            (Ok(d), Some(n)) => d.join(n),
            _ => p.to_path_buf(),
        }
    };
    resolve(a) == resolve(b)
}

/// Where an output goes: a symbolic link's target (the link stays a link).
fn target(path: &Path) -> PathBuf {
    match fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => fs::canonicalize(path).unwrap_or(path.into()),
        _ => path.to_path_buf(),
    }
}

/// Writes `bytes` to `path` whole or not at all (see the module).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    write_all_atomically(&[(path, bytes)])
}

/// Writes several outputs all or none (see [`Staged`]).
pub fn write_all_atomically(outputs: &[(&Path, &[u8])]) -> Result<()> {
    let mut staged = Staged::default();
    for (path, bytes) in outputs {
        staged.add(path, bytes)?;
    }
    staged.commit()
}

/// Outputs written all or none: [`Staged::add`] writes each regular file's
/// temporary beside it (so the cost of writing is paid there), and
/// [`Staged::commit`] writes the outputs that are not regular files in
/// place, then renames every temporary into place. Dropped uncommitted, or
/// after a failure, it removes its temporaries. (Only a rename failing
/// after another succeeded, which writing the temporaries beside their
/// targets makes unlikely, can leave some outputs replaced and not others.)
#[derive(Default)]
#[must_use = "dropped uncommitted, the outputs are discarded"]
pub struct Staged {
    /// (temporary, target) of each regular file.
    temps: Vec<(PathBuf, PathBuf)>,
    /// Targets written in place at commit, with their bytes.
    special: Vec<(PathBuf, Vec<u8>)>,
}

impl Staged {
    pub fn add(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        let path = target(path);
        if fs::metadata(&path).map_or(true, |m| m.is_file()) {
            let temp = write_temp(&path, bytes)?;
            self.temps.push((temp, path));
        } else {
            self.special.push((path, bytes.to_vec()));
        }
        Ok(())
    }

    pub fn commit(mut self) -> Result<()> {
        for (path, bytes) in std::mem::take(&mut self.special) {
            write_in_place(&path, &bytes)?;
        }
        let temps = std::mem::take(&mut self.temps);
        for (i, (temp, path)) in temps.iter().enumerate() {
            if let Err(e) = fs::rename(temp, path) {
                self.temps = temps[i..].to_vec();
                return Err(failed(path, "replacing", e));
            }
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        for (temp, _) in &self.temps {
            let _ = fs::remove_file(temp);
        }
    }
}

/// `bytes` in a new temporary file beside `path`, flushed to disk; on
/// failure nothing is left.
fn write_temp(path: &Path, bytes: &[u8]) -> Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    // At most 200 bytes of the name, so the temporary name stays under 255.
    let name: String = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned())
        .chars()
        .scan(0, |bytes, c| {
            *bytes += c.len_utf8();
            (*bytes <= 200).then_some(c)
        })
        .collect();
    let temp = path.with_file_name(format!(
        ".{name}.{}.{}.tmp",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    // create_new: a file of that name that is not ours is never touched.
    let mut file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&temp)
        .map_err(|e| failed(path, "writing", e))?;
    match file.write_all(bytes).and_then(|()| file.sync_all()) {
        Ok(()) => Ok(temp),
        Err(e) => {
            let _ = fs::remove_file(&temp);
            Err(failed(path, "writing", e))
        }
    }
}

fn write_in_place(path: &Path, bytes: &[u8]) -> Result<()> {
    OpenOptions::new()
        .write(true)
        .open(path)
        .and_then(|mut f| {
            f.write_all(bytes)?;
            f.flush()
        })
        .map_err(|e| failed(path, "writing", e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn io_messages_say_it_once() {
        let e = std::io::Error::from_raw_os_error(2);
        assert_eq!(io_message(&e), "No such file or directory");
    }
}
