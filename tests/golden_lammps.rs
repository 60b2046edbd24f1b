//! The LAMMPS run directories emitted for the canonical packings must stay byte for byte the
//! committed ones in `reference_inputs/<packing>/lammps/` (emission is deterministic: no
//! timestamps, no absolute paths). After an intended change, rewrite them with
//! `crossdem emit --code lammps --packing reference_inputs/packings/NAME.csv --out
//! reference_inputs/NAME/lammps` and review the diff.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

fn files(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

fn check(name: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let packing = root.join(format!("reference_inputs/packings/{name}.csv"));
    let golden = root.join(format!("reference_inputs/{name}/lammps"));
    let out = tempfile::tempdir().unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .current_dir(root)
        .args(["emit", "--code", "lammps", "--packing"])
        .arg(format!("reference_inputs/packings/{name}.csv"))
        .arg("--out")
        .arg(out.path())
        .status()
        .unwrap();
    assert!(status.success(), "emit failed for {}", packing.display());
    let (got, want) = (files(out.path()), files(&golden));
    assert_eq!(
        got,
        want,
        "emitted file set differs from {}",
        golden.display()
    );
    for f in &want {
        let a = std::fs::read(out.path().join(f)).unwrap();
        let b = std::fs::read(golden.join(f)).unwrap();
        assert!(
            a == b,
            "{f} differs from the golden copy in {}",
            golden.display()
        );
    }
}

#[test]
fn fcc_run_directory_is_unchanged() {
    check("fcc");
}

#[test]
fn random500_run_directory_is_unchanged() {
    check("random500");
}
