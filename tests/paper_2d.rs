//! `crossdem paper --quick --dim 2`, the study in 2D, run whole (400 disks, four pressures, the
//! alpha scan; ~15 s of CPU): Z without rattlers at the lowest pressure isostatic (within 0.1
//! of 4, frictionless disks at jamming), the affine K/mu near the 2D effective-medium value and
//! the affine K near 2D EMT at the measured Z and phi, both derived here from the Hertz-Mindlin
//! law; the report and the figures in N/m.

use crossdem::material::Material;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::process::Command;

/// The rows of a CSV file, each as column name -> value.
fn rows(path: &std::path::Path) -> Vec<HashMap<String, f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            head.iter()
                .zip(l.split(','))
                .map(|(h, v)| (h.to_string(), v.parse().unwrap()))
                .collect()
        })
        .collect()
}

/// 2D EMT derived from the network: in a disk packing of area A with N Z / 2 contacts of length
/// d = 2 r, the mean in-plane stress is p = (1/2A) sum f d = Z phi f / (2 pi r), and the affine
/// bulk modulus of central springs k_n is K = (1/4A) sum k_n d^2 = Z phi k_n / (2 pi); with
/// tangential springs k_t, mu = (1/8A) sum (k_n + k_t) d^2 = Z phi (k_n + k_t) / (4 pi). Hertz:
/// f = (4/3) E* sqrt(R*) delta^(3/2), k_n = 3 f / (2 delta); Mindlin: k_t / k_n = 4 G* / E*.
fn emt_k(m: &Material, z: f64, phi: f64, p: f64, r: f64) -> f64 {
    let f = 2.0 * PI * r * p / (z * phi);
    let delta = (3.0 * f / (4.0 * m.e_star() * (0.5 * r).sqrt())).powf(2.0 / 3.0);
    z * phi * (1.5 * f / delta) / (2.0 * PI)
}

#[test]
fn the_quick_2d_study_is_isostatic_at_low_pressure_and_near_2d_emt() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper2d");
    let o = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args(["paper", "--quick", "--dim", "2", "--out"])
        .arg(&out)
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let res = rows(&out.join("results.csv"));
    assert_eq!(res.len(), 4);
    let low = res.iter().min_by(|a, b| a["p"].total_cmp(&b["p"])).unwrap();
    assert!((low["p"] - 1.0).abs() < 0.01, "p {} N/m", low["p"]);
    assert!(
        (low["z_nr"] - 4.0).abs() < 0.1,
        "Z without rattlers {} at {} N/m",
        low["z_nr"],
        low["p"]
    );
    let m = Material::default();
    let nu = m.poisson;
    let kt_over_kn = 4.0 * m.shear_modulus / (2.0 * (2.0 - nu)) / m.e_star();
    let ratio = 2.0 / (1.0 + kt_over_kn);
    assert!((ratio - 2.0 * (2.0 - nu) / (4.0 - 3.0 * nu)).abs() < 1e-12);
    let r_mean = 0.5 * (0.14e-3 + 0.10e-3);
    for row in &res {
        let k_mu = row["k_over_mu_aff"];
        assert!(
            (k_mu / ratio - 1.0).abs() < 0.05,
            "affine K/mu {k_mu} at {} N/m vs 2D EMT {ratio}",
            row["p"]
        );
        let k = emt_k(&m, row["z"], row["phi"], row["p"], r_mean);
        assert!(
            (row["k_aff"] / k - 1.0).abs() < 0.1,
            "affine K {} vs 2D EMT {k} at {} N/m",
            row["k_aff"],
            row["p"]
        );
        assert!(row["v_p_rel"].is_nan(), "no sound speeds in 2D");
    }
    assert_eq!(rows(&out.join("alpha.csv")).len(), 3);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Headline numbers in 2D"), "{report}");
    assert!(report.contains("Not applicable in 2D"), "{report}");
    let svg = std::fs::read_to_string(out.join("z_2d.svg")).unwrap();
    assert!(svg.contains("N/m"), "the pressure axis is in N/m");
    assert!(out.join("report.html").exists());
}
