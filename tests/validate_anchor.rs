//! `crossdem validate` against the linear limit, with the real LAMMPS (CI installs it): on the
//! 250-grain demonstration packing (prepared frictionless at 100 kPa), alpha = 0 is near jamming:
//! the moduli at the test strain are secants, and the relaxed shear moduli of crossdem and LAMMPS
//! agree with each other but sit off the exact linear ones by more than their linearity error and
//! residual allow. The report must say `consistent, biased` in its first line, with the number,
//! and exit 1. With alpha = 1 the same packing is within tolerance of the linear limit: pass.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn validate(out: &Path, extra: &[&str]) -> (Option<i32>, String, Value) {
    let o = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args([
            "validate",
            "--codes",
            "lammps",
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&o.stderr);
    let report = std::fs::read_to_string(out.join("report.json"))
        .unwrap_or_else(|e| panic!("no report.json ({e}): {stdout}\n{stderr}"));
    (
        o.status.code(),
        stdout,
        serde_json::from_str(&report).unwrap(),
    )
}

#[test]
fn near_jamming_the_codes_agree_but_are_biased_and_alpha_one_passes() {
    let dir = tempfile::tempdir().unwrap();
    let a0 = dir.path().join("alpha0");
    let (code, stdout, report) = validate(&a0, &["--alpha", "0"]);
    let first = stdout.lines().next().unwrap_or_default();
    assert!(
        first.starts_with("crossdem compare: consistent, biased"),
        "{stdout}"
    );
    assert_eq!(code, Some(1), "{stdout}");
    assert_ne!(report["verdict"], "fail", "the codes agree with each other");
    assert_eq!(report["overall"], "consistent, biased");
    let md = std::fs::read_to_string(a0.join("report.md")).unwrap();
    let head: String = md.lines().take(3).collect::<Vec<_>>().join("\n");
    assert!(head.contains("consistent, biased"), "{head}");
    // every code's every modulus is held against the linear limit, with its split
    let checks = report["anchor"]["checks"].as_array().unwrap();
    assert_eq!(checks.len(), 2 * 2 * 4);
    let biased: Vec<&Value> = checks
        .iter()
        .filter(|c| c["verdict"] == "marginal" || c["verdict"] == "fail")
        .collect();
    assert!(!biased.is_empty());
    for c in &biased {
        assert!(
            c["quantity"].as_str().unwrap().starts_with("relaxed."),
            "{c}"
        );
        assert!(c["split"]["linearity"].as_f64().is_some(), "{c}");
    }

    let packing = a0.join("prepare/packing.csv");
    let a1 = dir.path().join("alpha1");
    let (code, stdout, report) = validate(
        &a1,
        &["--alpha", "1", "--packing", packing.to_str().unwrap()],
    );
    assert_eq!(code, Some(0), "{stdout}");
    assert_eq!(report["overall"], "pass", "{stdout}");
    assert!(stdout.starts_with("crossdem compare: pass"), "{stdout}");
}
