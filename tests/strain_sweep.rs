//! `crossdem strain-sweep` end to end with the real LAMMPS (CI installs it) on the 108-grain FCC
//! packing at three strains: a row for every code and strain, crossdem's relaxed moduli at the
//! smallest strain on the exact linear limit (`--relax exact`, an independent solver), distinct
//! tick labels in the figures, and a recommended strain that is one of the strains and has no
//! contact event.

mod common;

use common::cli::succeeded;
use crossdem::compare::figure::svg_texts;
use crossdem::compare::ticks::is_exponent_notation;
use std::process::Command;

const STRAINS: [&str; 3] = ["1e-8", "1e-7", "1e-6"];

#[test]
fn strain_sweep_table_figures_and_recommended_strain() {
    let out = tempfile::tempdir().unwrap();
    let packing = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/reference_inputs/packings/fcc.csv"
    );
    let o = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args(["strain-sweep", "--packing", packing, "--codes", "lammps"])
        .args(["--strains", &STRAINS.join(","), "--out"])
        .arg(out.path())
        .output()
        .unwrap();
    let (stdout, _) = succeeded(&o);
    assert!(stdout.contains("Recommended strain"), "{stdout}");

    let csv = std::fs::read_to_string(out.path().join("strain_sweep.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let strains: Vec<f64> = STRAINS.iter().map(|s| s.parse().unwrap()).collect();
    let row = |code: &str, e: f64| {
        rows.iter()
            .find(|r| r[0] == code && (r[1].parse::<f64>().unwrap() - e).abs() < 1e-3 * e)
            .unwrap_or_else(|| panic!("no row {code} at {e}:\n{csv}"))
    };
    for code in ["crossdem", "lammps"] {
        for &e in &strains {
            row(code, e);
        }
    }
    // physics anchor: at the smallest strain crossdem's relaxed moduli are the linear ones
    let linear = rows.iter().find(|r| r[0] == "linear").expect("linear row");
    let small = row("crossdem", strains[0]);
    for k in 2..5 {
        let (v, l): (f64, f64) = (small[k].parse().unwrap(), linear[k].parse().unwrap());
        assert!(
            ((v - l) / l).abs() < 1e-3,
            "column {k}: {v} against the linear {l}"
        );
    }

    // the figures: every text distinct (tick labels included), none in exponent notation
    for q in ["K", "mu_pure_shear", "mu_biaxial"] {
        let svg =
            std::fs::read_to_string(out.path().join(format!("strain_sweep_{q}.svg"))).unwrap();
        let texts = svg_texts(&svg);
        assert!(texts.len() >= 10, "{q}: {texts:?}");
        let mut d = texts.clone();
        d.sort();
        d.dedup();
        assert_eq!(d.len(), texts.len(), "{q}: repeated labels {texts:?}");
        assert!(!texts.iter().any(|t| is_exponent_notation(t)), "{texts:?}");
        assert!(out.path().join(format!("strain_sweep_{q}.png")).exists());
    }

    // the recommended strain: one of the strains, with no contact event in crossdem
    let md = std::fs::read_to_string(out.path().join("strain_sweep.md")).unwrap();
    let rec: f64 = md
        .split("Recommended strain: ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no recommended strain in\n{md}"));
    assert!(strains.contains(&rec), "{rec} not among {strains:?}");
    let r = row("crossdem", rec);
    assert_eq!(
        &r[8..11],
        &["0", "0", "0"],
        "events at the recommended strain: {r:?}"
    );
}
