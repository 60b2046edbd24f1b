//! `crossdem validate` end to end with the real reference codes (CI installs lammps, liggghts and
//! yade): no packing given, so it prepares 250 grains at 100 kPa, runs all four codes, compares and
//! writes the reports. Every code must have run (a missing program fails here rather than being
//! counted), every quantity must carry a tolerance with its reason and a verdict, and LIGGGHTS's
//! pure shear must be reported as not available with its reason, never as a number.

mod common;

use common::cli::{codes_run, crossdem, read_json, succeeded};

#[test]
fn validate_prepares_a_packing_and_all_four_codes_agree() {
    let out = tempfile::tempdir().unwrap();
    let o = crossdem(&["validate", "--out", out.path().to_str().unwrap()]);
    succeeded(&o);

    // the packing came from prepare, at the requested pressure
    let meta = read_json(&out.path().join("prepare/packing.json"));
    let p = meta["pressure"].as_f64().unwrap();
    assert!((p - 1e5).abs() < 1e-3 * 1e5, "prepared at {p} Pa");

    let report = read_json(&out.path().join("report.json"));
    assert_eq!(report["verdict"], "pass");
    let codes = codes_run(&report);
    for code in ["crossdem", "lammps", "liggghts", "yade"] {
        assert!(codes.contains(&code), "{code} did not run: {codes:?}");
    }
    let checks = report["checks"].as_array().unwrap();
    assert!(checks.len() > 200, "only {} checks", checks.len());
    for c in checks {
        let verdict = c["verdict"].as_str().unwrap();
        assert!(
            ["pass", "marginal", "not_available"].contains(&verdict),
            "{c}"
        );
        if verdict == "not_available" {
            assert_eq!(c["run"], "liggghts", "{c}");
            assert!(c["note"].as_str().unwrap().contains("triclinic"), "{c}");
        } else {
            let reason = c["tolerance"]["reason"].as_str().unwrap();
            assert!(!reason.is_empty(), "{c}");
        }
    }
    // the pure-shear modulus is compared for the three codes that can shear xy
    for code in ["lammps", "yade"] {
        assert!(
            checks.iter().any(|c| c["run"] == code
                && c["quantity"] == "relaxed.mu_pure_shear"
                && c["verdict"] == "pass"),
            "{code}: no passing relaxed.mu_pure_shear"
        );
    }
    for f in [
        "report.md",
        "report.html",
        "report.csv",
        "affine_relaxed.png",
        "reldiff.svg",
    ] {
        assert!(out.path().join(f).exists(), "{f} missing");
    }
}
