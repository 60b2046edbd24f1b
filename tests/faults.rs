//! Planted faults caught on the real programs (CI installs lammps and yade): `validate --plant
//! FAULT` gives one reference code one known mistake, and the report must fail it and name the
//! right cause from the catalogue, in report.json and on the explanation page. The LAMMPS faults
//! share one demonstration packing (250 grains, 100 kPa, alpha 1), prepared once; crossdem's result
//! and the linear limit are reused between them (same fingerprint); `lever-arm`, which no code's
//! input can express, is planted in a second crossdem run on the same packing. YADE's ratcheting
//! gets a packing at 10 MPa, where its effect is large.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// `--packing out/packing.csv` when a test put one there, else nothing (the demonstration packing).
fn packing_of(out: &Path) -> Vec<String> {
    let p = out.join("packing.csv");
    match p.exists() {
        true => vec!["--packing".into(), p.to_str().unwrap().into()],
        false => Vec::new(),
    }
}

/// Run `validate --plant fault --codes code` in `out` (`--codes none` for the fault planted in a
/// second crossdem run): exit code, report.json, explain.md.
fn plant(out: &Path, code: &str, fault: &str) -> (Option<i32>, Value, String) {
    let codes = if code == "crossdem-planted" {
        "none"
    } else {
        code
    };
    let o = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args(["validate", "--codes", codes, "--plant", fault])
        .args(packing_of(out))
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    let (stdout, stderr) = (text(&o.stdout), text(&o.stderr));
    let report = std::fs::read_to_string(out.join("report.json"))
        .unwrap_or_else(|e| panic!("{fault}: no report ({e}): {stdout}\n{stderr}"));
    let explain = std::fs::read_to_string(out.join("explain.md")).unwrap();
    (
        o.status.code(),
        serde_json::from_str(&report).unwrap(),
        explain,
    )
}

/// Assert the report of `fault` in `out`: exit 1, the verdict, never an overall pass, the cause
/// named for `code` in report.json and explain.md, the fault named in report.md.
fn assert_caught(out: &Path, (code, fault, verdict, cause): (&str, &str, &str, &str)) {
    let (exit, report, explain) = plant(out, code, fault);
    assert_eq!(exit, Some(1), "{fault}: {report}");
    assert_eq!(report["verdict"], verdict, "{fault}");
    assert_ne!(report["overall"], "pass", "{fault}");
    let causes: Vec<&str> = report["causes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["run"] == code)
        .map(|c| c["id"].as_str().unwrap())
        .collect();
    assert!(causes.contains(&cause), "{fault}: causes {causes:?}");
    assert!(explain.contains(cause), "{fault}: explain.md lacks {cause}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains(&format!("--plant {fault}")), "{fault}");
}

#[test]
fn every_planted_lammps_fault_is_caught_with_its_cause() {
    let dir = tempfile::tempdir().unwrap();
    // (code, fault, the verdict it must get, the catalogue cause it must name)
    let cases = [
        ("lammps", "lammps-remap-x", "fail", "tangential-not-loaded"),
        ("lammps", "lammps-pxy", "fail", "unsymmetrised-stress"),
        ("lammps", "poisson-0.3", "fail", "poisson-ratio"),
        // the residual 1e-4 against the requested 1e-8, however little the moduli moved
        (
            "lammps",
            "loose-relaxation",
            "fail",
            "relaxation-not-converged",
        ),
        // LAMMPS stops with "Lost atoms": no result, the cause from its log
        ("lammps", "double-step", "fail", "unstable-time-step"),
        // no contact at all: LAMMPS stops dividing by the zero contact force
        ("lammps", "radii-as-diameters", "fail", "grain-size"),
        // no code's input can express it: planted in a second crossdem run (the engine's law
        // with the lever arm r), judged against the true crossdem and the linear limit
        ("crossdem-planted", "lever-arm", "fail", "lever-arm"),
    ];
    for case in cases {
        assert_caught(dir.path(), case);
    }
}

/// YADE's ratcheting factor 1 + delta/2R grows with the overlap: on 100 grains at 10 MPa (overlaps
/// about 20x those at 100 kPa) it moves mu by 0.2 % to 0.3 %, tens of tolerances.
#[test]
fn yade_ratcheting_at_10_mpa_fails_with_its_cause() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("tight.toml");
    std::fs::write(&config, "[prepare]\ntol_imbalance = 1e-10\n").unwrap();
    let prepared = dir.path().join("prepared");
    let ok = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args([
            "prepare",
            "--n",
            "100",
            "--pressure",
            "1e7",
            "--method",
            "fire",
        ])
        .args(["--config", config.to_str().unwrap()])
        .args(["--out", prepared.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(ok.success());
    let out = dir.path().join("validate");
    std::fs::create_dir_all(&out).unwrap();
    for file in ["packing.csv", "packing.json"] {
        std::fs::copy(prepared.join(file), out.join(file)).unwrap();
    }
    assert_caught(
        &out,
        (
            "yade",
            "yade-ratcheting",
            "fail",
            "yade-granular-ratcheting",
        ),
    );
}
