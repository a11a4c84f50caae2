//! Shared by the tests: run the built `twinpick` binary; a shipped scenario and the shipped
//! classifier for the runs that call the library.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use twinpick::scenario::Scenario;
use twinpick_perception::classifier::{Classifier, ClassifierConfig};

/// `scenarios/NAME.toml` of the checkout.
pub fn scenario(name: &str) -> Scenario {
    let path: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(format!("{name}.toml"));
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The shipped classifier, on the CPU.
pub fn classifier() -> Classifier {
    Classifier::load(
        &twinpick::assets::shipped_model_dir(),
        &ClassifierConfig::default(),
        &burn::tensor::Device::flex(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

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

/// Whether `python3 -c IMPORTS` succeeds; where it does not, panics if `required_by` is set in
/// the environment (CI sets it, so a missing package fails there) and otherwise says the test
/// is skipped.
pub fn python_has(imports: &str, required_by: &str, install: &str) -> bool {
    let found = Command::new("python3")
        .args(["-c", imports])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        found || std::env::var_os(required_by).is_none(),
        "{required_by} is set but `{imports}` fails ({install})"
    );
    if !found {
        eprintln!("skipped: `{imports}` fails ({install})");
    }
    found
}
