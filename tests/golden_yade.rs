//! The YADE run directories emitted for the canonical packings must not drift: re-emit each one
//! and compare every file byte for byte with `reference_inputs/<packing>/yade/`.
//!
//! After an intended change, regenerate with
//! `crossdem emit --code yade --packing reference_inputs/packings/NAME.csv --out reference_inputs/NAME/yade`.

use crossdem::codes::{yade::Yade, ReferenceCode, TestSpec};
use crossdem::io::{Packing, PackingFile};
use crossdem::material::Material;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("reference_inputs")
}

fn files(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

fn check(name: &str) {
    let packing_path = root().join("packings").join(format!("{name}.csv"));
    let packing = Packing::read(&packing_path).expect("canonical packing");
    let spec = TestSpec::for_packing(&packing, Material::default(), 1.0, 0.3, None);
    let out = tempfile::tempdir().unwrap();
    Yade.emit(&packing, &packing_path, &spec, out.path())
        .expect("emit");
    let golden = root().join(name).join("yade");
    assert_eq!(
        files(out.path()),
        files(&golden),
        "the files of the {name} run directory changed"
    );
    for f in files(&golden) {
        let want = std::fs::read(golden.join(&f)).unwrap();
        let got = std::fs::read(out.path().join(&f)).unwrap();
        assert!(
            want == got,
            "{name}/yade/{f} differs from the emitted one: regenerate it if the change is intended \
             (see the top of tests/golden_yade.rs)"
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
