//! The hard cases of `crossdem stress-test`, each checked against an analytic answer or an
//! independent computation: the exact linear response (stiffness matrix) near jamming, at high
//! pressure and at alpha = 0; a brute-force O(N^2) contact search for wide size distributions; the
//! FCC crystal's known contact openings for the strain search; energy conservation of an elastic
//! gas; the time-step guard; and the command's table itself.

mod common;

use common::cli::{crossdem, succeeded};
use crossdem::compare::ModuliResult;
use crossdem::harness::paper::mu_iso;
use crossdem::harness::stress_test::cases::{
    alpha_zero_moduli, prepared, settings, sized_packing, Sizes,
};
use crossdem::harness::stress_test::dynamics::{list_after_motion, undamped_run};
use crossdem::io::Packing;
use crossdem::lattice::fcc;
use crossdem::material::Material;
use crossdem::physics::timestep::check_step;
use crossdem::protocol::elastic_gas::{run_gas, GasSettings};
use crossdem::protocol::jam::relax_frictionless;
use crossdem::protocol::moduli::{run_moduli, RelaxChoice, TestKind};
use crossdem::protocol::strain_search::{contact_events, run_moduli_auto_strain};
use crossdem::space::{brute_force, Cell};
use nalgebra::Vector3;
use std::path::Path;
use std::process::Command;

/// Relaxed (K, mu_iso) of a result.
fn relaxed(r: &ModuliResult) -> (f64, f64) {
    let m = &r.moduli.relaxed;
    (
        m.k.unwrap(),
        mu_iso(m.mu_pure_shear.unwrap(), m.mu_biaxial.unwrap()),
    )
}

/// Relaxed K and mu by dynamics (strain search on) and by the exact linear solve at the strain
/// the search chose: the largest relative difference.
fn dynamics_against_exact(p: &Packing, path: &Path, alpha: f64) -> f64 {
    let s = settings(p, alpha, 1e-10);
    let (run, search) = run_moduli_auto_strain(p, path, &s).unwrap();
    assert!(
        search.clean,
        "contacts change at every strain: {:?}",
        search.tried
    );
    let mut ex = s.clone();
    ex.relax = RelaxChoice::Exact;
    ex.spec.strain = search.chosen;
    let exact = run_moduli(p, path, &ex).unwrap();
    let ((k, mu), (ke, mue)) = (relaxed(&run.result), relaxed(&exact.result));
    assert!(k > 0.0 && mu > 0.0, "K {k:e} mu {mu:e}");
    ((k - ke) / ke).abs().max(((mu - mue) / mue).abs())
}

#[test]
fn near_jamming_and_high_pressure_moduli_match_the_exact_linear_response() {
    let dir = tempfile::tempdir().unwrap();
    for (pressure, overlap) in [(1e3, (3e-6, 3e-5)), (1e8, (5e-3, 5e-2))] {
        let (p, path, _) = prepared(dir.path(), 250, pressure).unwrap();
        let sv = crossdem::measure::survey::survey(&p, &Material::default(), 1.0);
        // Hertz: delta/d ~ (p / E*)^(2/3): 1e-5 at 1 kPa, 1e-2 at 100 MPa
        assert!(
            (overlap.0..overlap.1).contains(&sv.mean_overlap_ratio),
            "p {pressure:e}: delta/d {:e}",
            sv.mean_overlap_ratio
        );
        let d = dynamics_against_exact(&p, &path, 1.0);
        assert!(
            d < 1e-3,
            "p {pressure:e}: dynamics differ from exact by {d:e}"
        );
    }
}

#[test]
fn alpha_zero_shear_modulus_is_tiny_and_within_its_uncertainty_of_the_exact_solve() {
    let dir = tempfile::tempdir().unwrap();
    let (p, path, _) = prepared(dir.path(), 250, 1e4).unwrap();
    let ([ps, b], r) = alpha_zero_moduli(&p, &path).unwrap();
    let mut ex = settings(&p, 0.0, 1e-10);
    ex.relax = RelaxChoice::Exact;
    ex.spec.strain = r.strain;
    let exact = run_moduli(&p, &path, &ex).unwrap().result.moduli.relaxed;
    for (u, mu_exact) in [
        (ps, exact.mu_pure_shear.unwrap()),
        (b, exact.mu_biaxial.unwrap()),
    ] {
        let aff = r.moduli.affine.mu_pure_shear.unwrap();
        assert!(
            u.mu > 0.0 && u.mu < 0.1 * aff,
            "mu {:e}, affine {aff:e}",
            u.mu
        );
        assert!(u.total() < 0.5 * u.mu, "{u:?}");
        // the stated uncertainty covers the distance to the exact answer (1e-6 relative slack
        // for the exact solve's own round-off)
        assert!(
            (u.mu - mu_exact).abs() <= u.total() + 1e-6 * mu_exact,
            "mu {:e} +- {:e} vs exact {mu_exact:e}",
            u.mu,
            u.total()
        );
    }
}

#[test]
fn brute_force_forces_are_hertz_for_two_spheres_across_the_boundary() {
    let cell = Cell::orthorhombic([1e-3; 3]).unwrap();
    let (r, delta) = (1e-4, 1e-7);
    let pos = [
        Vector3::new(0.5e-4, 5e-4, 5e-4),
        Vector3::new(1e-3 + 0.5e-4 - 2.0 * r + delta, 5e-4, 5e-4),
    ];
    let e_star = Material::default().e_star();
    let f = brute_force::hertz_forces(&pos, &[r, r], &cell, e_star);
    let expect = 4.0 / 3.0 * e_star * (r / 2.0).sqrt() * delta.powf(1.5);
    // grain 1 sits to the left of grain 0 through the boundary: grain 0 is pushed to +x
    assert!(
        (f[0].x / expect - 1.0).abs() < 1e-6,
        "{} vs {expect}",
        f[0].x
    );
    assert!((f[0] + f[1]).norm() < 1e-12 * expect);
}

#[test]
fn wide_size_distributions_keep_the_cell_list_equal_to_brute_force() {
    let m = Material::default();
    for sizes in [Sizes::Ratio3, Sizes::Uniform] {
        let (p, out) =
            relax_frictionless(&sized_packing(sizes, 400, 0.68, 3), &m, 1e-8, 400_000).unwrap();
        assert!(out.converged, "{sizes:?}: {out:?}");
        let lc = list_after_motion(&p, &m, &TestKind::Uniaxial.strain(1e-2), 20_000);
        assert!(
            lc.builds >= 1,
            "{sizes:?}: the list was never rebuilt: {lc:?}"
        );
        assert!(lc.brute_contacts > 2 * p.len(), "{sizes:?}: {lc:?}");
        assert_eq!(lc.mismatched, 0, "{sizes:?}: {lc:?}");
        assert!(lc.force_error < 1e-9, "{sizes:?}: {lc:?}");
    }
}

#[test]
fn fcc_contacts_open_where_the_lattice_says_and_the_search_halves_past_them() {
    // FCC at overlap ratio o = 1e-4: a contact along n opens when -n.eps.n > o; relaxed = affine.
    // Uniaxial opens the 8 directions with n_x^2 = 1/2 at |e| > 2o (4 contacts per grain), pure
    // shear the 2 directions (1, +-1, 0) at |e| > o (1 per grain), biaxial the 4 directions with
    // |n_x^2 - n_y^2| = 1/2 at |e| > 2o (2 per grain); the +-2e runs count too.
    let p = fcc(3, 1e-4, 1e-4);
    let path = Path::new("<fcc>");
    let n = p.len();
    let mut s = settings(&p, 0.0, 1e-10);
    s.spec.strain = 3e-4;
    let r = run_moduli(&p, path, &s).unwrap().result;
    let opened = |t: &Option<crossdem::compare::TestResult>| {
        t.as_ref().unwrap().extra["contacts_opened"]
            .as_u64()
            .unwrap() as usize
    };
    assert_eq!(opened(&r.tests.uniaxial), 4 * n);
    assert_eq!(opened(&r.tests.pure_shear), n);
    assert_eq!(opened(&r.tests.biaxial), 2 * n);
    assert_eq!(contact_events(&r), 7 * n);
    let (_, search) = run_moduli_auto_strain(&p, path, &s).unwrap();
    let strains: Vec<f64> = search.tried.iter().map(|t| t.0).collect();
    // 2e must fall below o = 1e-4 for pure shear: 3e-4, 1.5e-4, 7.5e-5 still open, 3.75e-5 not
    assert_eq!(strains, [3e-4, 1.5e-4, 7.5e-5, 3.75e-5]);
    assert_eq!(search.tried[2].1, n, "pure shear alone at 2e = 1.5e-4");
    assert!(search.clean && search.chosen == 3.75e-5);
}

#[test]
fn the_elastic_gas_conserves_energy_to_1e_6_over_a_million_steps() {
    let gas = |steps_per_contact: f64, steps: u64| {
        let s = GasSettings {
            n: 64,
            phi: 0.2,
            speed: 1.0,
            steps_per_contact,
            steps,
            seed: 2,
        };
        run_gas(&s, &Material::default()).unwrap()
    };
    let g = gas(400.0, 1_000_000);
    assert!(g.collisions >= 100, "{g:?}");
    assert!(g.max_drift < 1e-6, "{g:?}");
    // the measurement can see an error: ten times the step, and the dt^2.5 error is 300x larger
    let coarse = gas(40.0, 100_000);
    assert!(
        coarse.collisions >= 10 && coarse.max_drift > 1e-6,
        "{coarse:?}"
    );
}

#[test]
fn steps_above_the_stable_limit_are_refused_and_a_blow_up_names_step_and_grain() {
    assert!(check_step(0.9, 1.0).is_ok());
    let why = check_step(1.1, 1.0).unwrap_err().to_string();
    assert!(why.contains("1.10 x the stable limit"), "{why}");
    assert!(check_step(f64::NAN, 1.0).is_err());
    let dir = tempfile::tempdir().unwrap();
    let (p, _, _) = prepared(dir.path(), 250, 1e4).unwrap();
    let m = Material::default();
    let calm = undamped_run(&p, &m, 0.9, 5_000);
    assert!(
        calm.blowup.is_none() && calm.max_energy_error < 1e-3,
        "{calm:?}"
    );
    let wild = undamped_run(&p, &m, 20.0, 2_000);
    let b = wild.blowup.expect("20x the limit must blow up");
    assert!(b.contains("at step") && b.contains("grain id"), "{b}");
    assert!(wild.steps <= 2_000);
}

#[test]
fn the_stress_test_command_gives_every_case_a_verdict_in_three_tables() {
    let dir = tempfile::tempdir().unwrap();
    let out = crossdem(&["stress-test", "--out", dir.path().to_str().unwrap()]);
    succeeded(&out);
    let text = std::fs::read_to_string(dir.path().join("stress_test.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 13);
    for c in cases {
        let (name, verdict) = (c["case"].as_str().unwrap(), c["verdict"].as_str().unwrap());
        let above_limit = name == "dt_1.1x_critical" || name == "dt_2x_critical";
        if above_limit {
            assert_eq!(verdict, "refused", "{c}");
            assert!(
                c["reason"].as_str().unwrap().contains("stable limit"),
                "{c}"
            );
        } else {
            assert_eq!(verdict, "pass", "{c}");
        }
        assert!(c["wall_s"].as_f64().unwrap() >= 0.0);
        assert!(!c["accuracy"].as_str().unwrap().is_empty(), "{c}");
    }
    let md = std::fs::read_to_string(dir.path().join("stress_test.md")).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("stress_test.csv")).unwrap();
    assert_eq!(md.lines().count(), 2 + cases.len());
    assert_eq!(csv.lines().count(), 1 + cases.len());
    for t in [&text, &md, &csv] {
        assert!(!t.contains("NaN") && !t.contains("inf "), "{t}");
    }
}

/// FIRE's largest step follows the stable limit of the current stiffest contact, which falls as
/// a relaxation stiffens the contacts. The cap holds the step at twice that limit at each check
/// (every 10 steps), and the limit can fall a little between checks: measured up to 2.04 x at
/// N = 300 and 2.07 x at N = 1000 with the cap, against 2.61 x and 2.91 x with the largest step
/// fixed at each relaxation's start (which at N = 1e5 reached 3.4 x and rebuilt the neighbour
/// list every step). The preparation's heartbeat reports the largest ratio per scaling step.
#[test]
fn fire_preparation_keeps_its_step_near_the_current_stable_limit() {
    let out = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args(["prepare", "--n", "300", "--pressure", "1e6"])
        .args(["--method", "fire", "--out"])
        .arg(out.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "prepare failed:\n{err}");
    let ratios: Vec<f64> = err
        .split("FIRE step up to ")
        .skip(1)
        .map(|s| s.split(' ').next().unwrap().parse().unwrap())
        .collect();
    assert!(ratios.len() >= 3, "too few scaling steps reported:\n{err}");
    let worst = ratios.iter().cloned().fold(0.0, f64::max);
    assert!(
        worst > 1.0 && worst < 2.2,
        "FIRE step up to {worst} x the stable limit of the current stiffest contact:\n{err}"
    );
}
