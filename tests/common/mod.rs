//! Shared by the CLI tests: run the built `twinpick` binary.

use std::process::Command;

/// Exit code, stdout and stderr of `twinpick ARGS`.
pub fn twinpick(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_twinpick"))
        .args(args)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
