//! A reader that goes away (`voxray info vol | head -1`) is a quiet exit 0,
//! never a panic: every command that prints, with its standard output
//! closed before it writes.

use std::process::{Command, Stdio};

fn closed_stdout(args: &[&str]) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_voxray"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the voxray binary runs");
    drop(child.stdout.take()); // the reader is gone before voxray writes
    let out = child.wait_with_output().expect("voxray exits");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_pipe_is_a_quiet_exit() {
    let raw = std::env::temp_dir().join(format!("voxray-pipe-{}.raw", std::process::id()));
    std::fs::write(&raw, [7u8; 64]).unwrap();
    let raw = raw.to_str().unwrap();
    for args in [
        vec!["info", raw, "--dims", "4,4,4", "--dtype", "u8"],
        vec!["tf", "ct-bone"],
        vec!["tf", "gray", "--window", "0,1"],
    ] {
        let (code, stderr) = closed_stdout(&args);
        assert_eq!(code, Some(0), "voxray {args:?}: {stderr}");
        assert!(stderr.is_empty(), "voxray {args:?} said: {stderr}");
    }
}
