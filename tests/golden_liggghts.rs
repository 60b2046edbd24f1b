//! The committed LIGGGHTS run directories under `reference_inputs/<packing>/liggghts/` are what
//! `crossdem emit --code liggghts --packing reference_inputs/packings/<packing>.csv` writes with
//! the default flags, byte for byte. Set `CROSSDEM_BLESS=1` to rewrite them after an intended
//! change of the generator.

use crossdem::codes::liggghts::Liggghts;
use crossdem::codes::{ReferenceCode, TestSpec};
use crossdem::io::{Packing, PackingFile};
use crossdem::material::Material;
use std::path::Path;

fn check(canonical: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("reference_inputs");
    let csv = root.join("packings").join(format!("{canonical}.csv"));
    let p = Packing::read(&csv).unwrap_or_else(|e| panic!("canonical packing {canonical}: {e}"));
    let spec = TestSpec::for_packing(&p, Material::default(), 1.0, 0.3, None);
    let golden = root.join(canonical).join("liggghts");
    if std::env::var_os("CROSSDEM_BLESS").is_some() {
        Liggghts.emit(&p, &csv, &spec, &golden).unwrap();
    }
    let fresh = tempfile::tempdir().unwrap();
    Liggghts.emit(&p, &csv, &spec, fresh.path()).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(fresh.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut committed: Vec<String> = std::fs::read_dir(&golden)
        .unwrap_or_else(|e| panic!("{}: {e}", golden.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    committed.sort();
    assert_eq!(names, committed, "files of {}", golden.display());
    for name in &names {
        let a = std::fs::read(fresh.path().join(name)).unwrap();
        let b = std::fs::read(golden.join(name)).unwrap();
        assert!(
            a == b,
            "{}/{name} differs from what emit writes now (CROSSDEM_BLESS=1 to rewrite)",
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
