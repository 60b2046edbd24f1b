//! The golden check of emitted run directories: `crossdem emit --code CODE --packing
//! reference_inputs/packings/NAME.csv` with the default flags must write, byte for byte, the
//! committed `reference_inputs/NAME/CODE/` (emission is deterministic: no timestamps, no absolute
//! paths; `run.sh` names the program found on PATH, so the `CROSSDEM_*` executables are unset). After an intended change of an emitter, run the golden tests with `CROSSDEM_BLESS=1`
//! to rewrite the committed directories, and review the diff.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The environment variable that makes the check rewrite the committed directories.
pub const BLESS: &str = "CROSSDEM_BLESS";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn files(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

/// Emit `code`'s run directory for the canonical packing `name` into `out`.
fn emit(code: &str, name: &str, out: &Path) {
    let status = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .current_dir(root())
        .env_remove("CROSSDEM_LMP")
        .env_remove("CROSSDEM_LIGGGHTS")
        .env_remove("CROSSDEM_YADE")
        .args(["emit", "--code", code, "--packing"])
        .arg(format!("reference_inputs/packings/{name}.csv"))
        .arg("--out")
        .arg(out)
        .status()
        .unwrap();
    assert!(
        status.success(),
        "crossdem emit --code {code} failed for {name}"
    );
}

/// Replace the files of `golden` by those of `fresh`.
fn bless(fresh: &Path, golden: &Path) {
    std::fs::create_dir_all(golden).unwrap();
    for f in files(golden) {
        std::fs::remove_file(golden.join(f)).unwrap();
    }
    for f in files(fresh) {
        std::fs::copy(fresh.join(&f), golden.join(&f)).unwrap();
    }
}

/// Check (or with `CROSSDEM_BLESS=1`, rewrite) `reference_inputs/NAME/CODE/` against what
/// `crossdem emit` writes now.
pub fn check_run_directory(code: &str, name: &str) {
    let golden = root().join("reference_inputs").join(name).join(code);
    let out = tempfile::tempdir().unwrap();
    emit(code, name, out.path());
    if std::env::var_os(BLESS).is_some_and(|v| v == "1") {
        bless(out.path(), &golden);
    }
    assert_eq!(
        files(out.path()),
        files(&golden),
        "the emitted file set differs from {}",
        golden.display()
    );
    for f in files(&golden) {
        let want = std::fs::read(golden.join(&f)).unwrap();
        let got = std::fs::read(out.path().join(&f)).unwrap();
        assert!(
            want == got,
            "{}/{f} differs from what `crossdem emit --code {code}` writes now \
             ({BLESS}=1 rewrites it after an intended change)",
            golden.display()
        );
    }
}
