//! Running the crossdem binary from a test and reading what it wrote.

use serde_json::Value;
use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, Output};

/// The crossdem binary run with `args` to the end.
pub fn crossdem<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args(args)
        .output()
        .unwrap()
}

/// The stdout and stderr of `o` as text, once its exit status 0 is asserted (the message shows
/// both).
pub fn succeeded(o: &Output) -> (String, String) {
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    );
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{stderr}");
    (stdout, stderr)
}

/// A JSON file.
pub fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The codes a comparison ran (`report.json`'s `runs`), in its order.
pub fn codes_run(report: &Value) -> Vec<&str> {
    report["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["code"].as_str().unwrap())
        .collect()
}

/// The figures every paper study writes (as `.png` and `.svg`).
pub const PAPER_FIGURES: [&str; 7] = [
    "fig1a",
    "fig1b",
    "fig2",
    "fig3",
    "fig4a",
    "fig4b",
    "sound_speeds",
];
