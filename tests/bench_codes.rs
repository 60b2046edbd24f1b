//! `crossdem bench` side by side with every installed reference code on a small prepared packing
//! (N = 300 at 1 MPa, 20 + 20 steps): the CSV's columns, one row per (code, stage, procs,
//! threads), the same final state in every code (the identical scene), and the `prepare` stage's
//! packings (crossdem's and LAMMPS') at the target pressure and imbalance. No timing assertions.

mod common;

use common::cli::{crossdem, succeeded};
use crossdem::codes::bench::{all, BenchCode, Stage};
use crossdem::codes::is_installed;
use std::collections::HashMap;

type Table = Vec<HashMap<String, String>>;

fn read_csv(path: &std::path::Path) -> (Vec<String>, Table) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect()
        })
        .collect();
    (header, rows)
}

fn num(row: &HashMap<String, String>, k: &str) -> f64 {
    row[k].parse().unwrap_or(f64::NAN)
}

/// Relative difference of `a` from `b`.
fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn every_code_runs_the_identical_scene() {
    let out = tempfile::tempdir().unwrap();
    let out_dir = out.path().to_str().unwrap();
    let args = ["bench", "--n", "300", "--steps", "20", "--threads", "2"];
    let stepped = ["--stages", "frictional,frictionless,affine_relax"];
    succeeded(&crossdem(
        &[&args[..], &stepped, &["--out", out_dir]].concat(),
    ));

    let (header, rows) = read_csv(&out.path().join("bench.csv"));
    assert_eq!(
        header.join(","),
        "code,stage,n,threads,procs,steps,wall_s,particle_steps_per_s,peak_rss_bytes"
    );
    let mut expected = Vec::new();
    let stages = [Stage::Frictional, Stage::Frictionless, Stage::AffineRelax];
    for stage in stages.map(|s| s.name()) {
        for t in 1..=2 {
            expected.push(("crossdem".to_string(), stage, 1, t));
        }
    }
    let codes: Vec<&dyn BenchCode> = all().into_iter().filter(|c| is_installed(*c)).collect();
    let installed: Vec<&str> = codes.iter().map(|c| c.name()).collect();
    for stage in stages {
        for code in codes.iter().filter(|c| c.supports(stage)).map(|c| c.name()) {
            let stage = stage.name();
            let cfgs: &[(usize, usize)] = if code == "yade" {
                &[(1, 1), (1, 2)]
            } else {
                &[(1, 1), (2, 1)]
            };
            for &(p, t) in cfgs {
                expected.push((code.to_string(), stage, p, t));
            }
        }
    }
    let mut got: Vec<(String, &str, usize, usize)> = rows
        .iter()
        .map(|r| {
            assert_eq!(r["n"], "300");
            assert!(num(r, "particle_steps_per_s") > 0.0 && num(r, "wall_s") > 0.0);
            let stage = Stage::from_name(&r["stage"])
                .unwrap_or_else(|| panic!("unknown stage {}", r["stage"]))
                .name();
            (
                r["code"].clone(),
                stage,
                r["procs"].parse().unwrap(),
                r["threads"].parse().unwrap(),
            )
        })
        .collect();
    got.sort();
    expected.sort();
    assert_eq!(got, expected);

    // The final states: the change of pressure the motion made and the kinetic energy.
    let (_, states) = read_csv(&out.path().join("bench_state.csv"));
    let find = |code: &str, stage: &str| -> Vec<&HashMap<String, String>> {
        states
            .iter()
            .filter(|s| s["code"] == code && s["stage"] == stage)
            .collect()
    };
    let x = |stage: &str| find("crossdem", stage)[0];
    for stage in ["frictional", "frictionless"] {
        let (dp, ke) = (num(x(stage), "pressure_change"), num(x(stage), "kinetic"));
        assert!(dp.abs() > 1.0 && ke > 0.0, "{stage}: the motion is trivial");
        let p0 = num(x(stage), "pressure") - dp;
        for code in std::iter::once("crossdem").chain(installed.iter().copied()) {
            // Frictionless, every code has the same law to the last digits: relative to the
            // pressure change. Frictional, LIGGGHTS keeps the total tangential displacement (not
            // the increment) and LAMMPS' lever arm is r (not r - delta/2); YADE leapfrogs the
            // spins from a first tangential increment on the step that creates each contact
            // (1 % in KE). Those shift tangential contact forces, which scale with the pressure,
            // while the net pressure change of 40 steps is a sum of changes of both signs that can
            // come out near zero (4.3 Pa on one packing, -10.9 Pa on another): so frictional
            // pressure changes are judged in units of p0. Measured differences: LAMMPS 1.7e-8
            // and 4.9e-8 p0, LIGGGHTS 6.3e-8 and 7.6e-8 p0, YADE 1.2e-6 and 6.0e-6 p0.
            let (tol_dp, scale_dp, tol_ke) = match (stage, code) {
                ("frictionless", _) => (1e-4, dp.abs(), 1e-5),
                (_, "yade") => (2e-5, p0, 0.03),
                _ => (5e-7, p0, 1e-3),
            };
            for s in find(code, stage) {
                let (edp, eke) = (
                    (num(s, "pressure_change") - dp).abs() / scale_dp,
                    rel(num(s, "kinetic"), ke),
                );
                assert!(
                    edp < tol_dp && eke < tol_ke,
                    "{code} {stage} p{} t{}: pressure change off by {edp:.2e} of {scale_dp:.3e} \
                     Pa, KE by {eke:.2e}",
                    s["procs"],
                    s["threads"]
                );
            }
        }
    }
    // affine_relax: each code relaxes its own way to the same static state.
    let dp = num(x("affine_relax"), "pressure_change");
    assert!(dp > 0.0, "uniaxial compression raises the pressure");
    for s in states.iter().filter(|s| s["stage"] == "affine_relax") {
        let e = rel(num(s, "pressure_change"), dp);
        assert!(
            e < 1e-4,
            "{} affine_relax: pressure change off by {e:.2e}",
            s["code"]
        );
        assert!(num(s, "imbalance") < 1e-8, "{} did not relax", s["code"]);
    }

    prepare_reaches_the_target(out.path(), &codes);
}

/// The `prepare` stage, run on its own with one thread and one process (the stage is the same
/// loop as the others; a 2-process LAMMPS run of it takes minutes on a loaded machine) in the
/// folder of the run above, whose cached packing it reuses: from the same gas to a static
/// packing at the target pressure (the bench's 1 MPa) within the preparation's tolerances (1e-3
/// relative, imbalance 1e-6), in crossdem and in every code that has the stage; crossdem's is the
/// bench's own packing again, bit for bit.
fn prepare_reaches_the_target(out: &std::path::Path, codes: &[&dyn BenchCode]) {
    let args = [
        "bench",
        "--n",
        "300",
        "--threads",
        "1",
        "--stages",
        "prepare",
    ];
    succeeded(&crossdem(
        &[&args[..], &["--out", out.to_str().unwrap()]].concat(),
    ));
    let (_, rows) = read_csv(&out.join("bench.csv"));
    let mut got: Vec<&str> = rows.iter().map(|r| r["code"].as_str()).collect();
    let mut expected: Vec<&str> = std::iter::once("crossdem")
        .chain(
            codes
                .iter()
                .filter(|c| c.supports(Stage::Prepare))
                .map(|c| c.name()),
        )
        .collect();
    got.sort();
    expected.sort();
    assert_eq!(got, expected, "one prepare row per code that has the stage");
    for r in &rows {
        assert_eq!((r["stage"].as_str(), r["n"].as_str()), ("prepare", "300"));
        // from phi 0.3: crossdem's box-FIRE jams the gas in thousands of steps, LAMMPS's damped
        // compression at 200 1/s takes tens of thousands
        let least = if r["code"] == "crossdem" { 1e3 } else { 1e4 };
        assert!(
            num(r, "steps") > least,
            "{} prepare: {} steps",
            r["code"],
            r["steps"]
        );
        assert!(num(r, "wall_s") > 0.0 && num(r, "particle_steps_per_s") > 0.0);
    }
    let (_, states) = read_csv(&out.join("bench_state.csv"));
    for s in &states {
        let (p, imbalance) = (num(s, "pressure"), num(s, "imbalance"));
        assert!(
            rel(p, 1e6) < 1e-3 && imbalance < 1e-6,
            "{} prepare: p = {p} Pa, imbalance {imbalance:.2e}",
            s["code"]
        );
        if s["code"] == "crossdem" {
            assert_eq!(
                num(s, "pressure_change"),
                0.0,
                "crossdem's prepare is the bench's packing"
            );
        }
    }
}
