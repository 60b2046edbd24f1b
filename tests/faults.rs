//! Planted faults caught on the real programs (CI installs lammps and yade): `validate --plant
//! FAULT` gives one reference code one known mistake, and the report must not pass it and must
//! name the right cause from the catalogue, in report.json and on the explanation page. One
//! demonstration packing (250 grains, 100 kPa, alpha 1) is prepared once and shared; crossdem's
//! result and the linear limit are reused between the faults (same fingerprint).

use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// Run `validate --plant fault --codes code` in `out`: exit code, report.json, explain.md.
fn plant(out: &Path, code: &str, fault: &str) -> (Option<i32>, Value, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args(["validate", "--codes", code, "--plant", fault])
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

#[test]
fn every_planted_fault_is_caught_with_its_cause() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    // (code, fault, the verdict it must get, the catalogue cause it must name)
    let cases = [
        ("lammps", "lammps-remap-x", "fail", "tangential-not-loaded"),
        ("lammps", "lammps-pxy", "fail", "unsymmetrised-stress"),
        ("lammps", "poisson-0.3", "fail", "poisson-ratio"),
        // at 100 kPa YADE's ratcheting moves mu by 1e-4: marginal, never a plain pass
        (
            "yade",
            "yade-ratcheting",
            "marginal",
            "yade-granular-ratcheting",
        ),
    ];
    for (code, fault, verdict, cause) in cases {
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
}
