//! Regression mode in CI: crossdem's fresh results on the canonical packings against the golden
//! results committed in `reference_inputs/golden/` (made by `crossdem moduli --packing
//! reference_inputs/packings/NAME.csv --out reference_inputs/golden/NAME.json`), judged with the
//! comparison's derived tolerances. A change of the engine that moves a modulus beyond its
//! tolerance fails here; regenerate the golden file deliberately when the change is intended.

mod common;

use common::cli::{crossdem, succeeded};
use std::process::Command;

fn check(name: &str) {
    let golden = format!("reference_inputs/golden/{name}.json");
    let out = tempfile::tempdir().unwrap();
    let out_dir = out.path().to_str().unwrap();
    succeeded(&crossdem(&[
        "validate",
        "--against",
        &golden,
        "--out",
        out_dir,
    ]));
    assert!(out.path().join("report.md").exists());
}

#[test]
fn fcc_matches_its_golden_result() {
    check("fcc");
}

#[test]
fn random500_matches_its_golden_result() {
    check("random500");
}

#[test]
fn a_drifted_golden_result_fails() {
    // plant a 3 % drift in the golden shear modulus: the check must fail with exit code 1
    let text = std::fs::read_to_string("reference_inputs/golden/fcc.json").unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let d = &mut v["tests"]["pure_shear"]["relaxed_dstress"];
    for (i, j) in [(0, 1), (1, 0)] {
        let x = d[i][j].as_f64().unwrap();
        d[i][j] = serde_json::json!(x * 1.03);
    }
    let mu = v["moduli"]["relaxed"]["mu_pure_shear"].as_f64().unwrap();
    v["moduli"]["relaxed"]["mu_pure_shear"] = serde_json::json!(mu * 1.03);
    let dir = tempfile::tempdir().unwrap();
    let golden = dir.path().join("golden.json");
    std::fs::write(&golden, serde_json::to_string(&v).unwrap()).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args([
            "validate",
            "--against",
            golden.to_str().unwrap(),
            "--out",
            dir.path().join("out").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
