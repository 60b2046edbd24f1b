//! Tests of the quantity-by-quantity checks on synthetic results.

use super::*;
use crate::synthetic::{self, as_code, base, plant, scale_all_stresses};

fn run(label: &str, r: ModuliResult) -> Run {
    Run {
        label: label.into(),
        result: r,
    }
}

fn against_base(r: ModuliResult) -> Comparison {
    compare(run("crossdem", base()), vec![run(&r.code.clone(), r)])
}

fn check<'a>(c: &'a Comparison, id: &str) -> &'a Check {
    c.checks
        .iter()
        .find(|k| k.run != c.reference && k.quantity == id)
        .unwrap_or_else(|| panic!("no check {id}"))
}

/// Assert that `check` names `cause` (the message shows every cause of `c`).
fn assert_cause(check: &Check, cause: &str, c: &Comparison) {
    assert!(
        check.causes.iter().any(|x| x == cause),
        "{cause} not in {:?}",
        c.causes
    );
}

fn causes_of(c: &Comparison) -> Vec<&str> {
    c.causes.iter().map(|m| m.id.as_str()).collect()
}

#[test]
fn identical_results_pass_every_check() {
    let c = against_base(as_code("lammps"));
    assert_eq!(c.verdict, Verdict::Pass);
    assert!(c.passed());
    assert!(c.causes.is_empty());
    assert!(c.checks.iter().all(|k| k.verdict == Verdict::Pass));
    // Every quantity and every consistency check is there.
    assert_eq!(
        c.checks.len(),
        2 * consistency_ids().len() + Quantity::all().len()
    );
}

#[test]
fn mu_off_by_three_percent_fails_and_names_the_tangential_stiffness() {
    let mut r = as_code("lammps");
    for t in [TestName::PureShear, TestName::Biaxial] {
        for s in Stage::ALL {
            plant(&mut r, t, s, |d| {
                d.iter_mut().flatten().for_each(|v| *v *= 1.03)
            });
        }
    }
    let c = against_base(r);
    assert_eq!(c.verdict, Verdict::Fail);
    let mu = check(&c, "relaxed.mu_biaxial");
    assert_eq!(mu.verdict, Verdict::Fail);
    assert!((mu.diff.unwrap() - 0.03).abs() < 1e-12);
    assert_eq!(check(&c, "affine.K").verdict, Verdict::Pass);
    assert_cause(mu, "tangential-stiffness", &c);
    assert!(!causes_of(&c).contains(&"wrong-material-constant"));
}

#[test]
fn one_missing_contact_is_named() {
    let mut r = as_code("yade");
    r.contacts -= 1;
    r.z = 2.0 * r.contacts as f64 / r.n as f64;
    // The pressure loses one average contact's share.
    scale_all_stresses(&mut r, 1.0 - 1.0 / synthetic::CONTACTS as f64);
    let c = against_base(r);
    assert_eq!(check(&c, "contacts").verdict, Verdict::Fail);
    let p = check(&c, "pressure");
    assert_eq!(p.verdict, Verdict::Fail);
    assert_cause(p, "missing-contact", &c);
    assert!(check(&c, "contacts")
        .causes
        .contains(&"missing-contact".to_string()));
    assert!(!causes_of(&c).contains(&"contacts-differ"));
}

#[test]
fn tension_positive_stress_is_named() {
    let mut r = as_code("yade");
    scale_all_stresses(&mut r, -1.0);
    let c = against_base(r);
    let p = check(&c, "pressure");
    assert_eq!(p.verdict, Verdict::Fail);
    assert_eq!(p.causes, vec!["tension-positive".to_string()]);
    assert_eq!(
        check(&c, "affine.K").causes,
        vec!["tension-positive".to_string()]
    );
    // K/mu does not change sign and passes.
    assert_eq!(check(&c, "relaxed.K/mu_biaxial").verdict, Verdict::Pass);
    assert!(!causes_of(&c).contains(&"wrong-material-constant"));
}

#[test]
fn pure_shear_from_sigma_xy_alone_is_named_unsymmetrised() {
    // The code wrote sigma_xy of an unsymmetrised tensor into both off-diagonal places.
    let mut r = as_code("lammps");
    plant(&mut r, TestName::PureShear, Stage::Affine, |d| {
        d[0][1] /= 20.0;
        d[1][0] = d[0][1];
    });
    let c = against_base(r);
    let mu = check(&c, "affine.mu_pure_shear");
    assert_eq!(mu.verdict, Verdict::Fail);
    assert_cause(mu, "unsymmetrised-stress", &c);
    assert!(!causes_of(&c).contains(&"tangential-not-loaded"));
    assert_eq!(check(&c, "affine.mu_biaxial").verdict, Verdict::Pass);
}

#[test]
fn an_unsymmetric_tensor_is_caught_by_the_consistency_check() {
    let mut r = as_code("lammps");
    let t = r.tests.pure_shear.as_mut().unwrap();
    t.affine_dstress[1][0] = 2.0 * t.affine_dstress[0][1];
    let c = against_base(r);
    let sym = check(&c, "consistency.pure_shear.affine.symmetry");
    assert_eq!(sym.verdict, Verdict::Fail);
    assert_cause(sym, "unsymmetrised-stress", &c);
}

#[test]
fn unloaded_tangential_springs_are_named() {
    // Normal-only affine response: K unchanged, mu and M reduced (Hertz C_n / (C_n + 1.5 C_t)).
    let mut r = as_code("liggghts");
    let f = 5.0 / (5.0 + 6.67);
    let mu = synthetic::MU_AFFINE * f;
    let k = synthetic::K_AFFINE;
    let e = synthetic::E;
    plant(&mut r, TestName::Uniaxial, Stage::Affine, |d| {
        d[0][0] = (k + 4.0 / 3.0 * mu) * e;
        d[1][1] = (k - 2.0 / 3.0 * mu) * e;
        d[2][2] = d[1][1];
    });
    plant(&mut r, TestName::Biaxial, Stage::Affine, |d| {
        d[0][0] = -2.0 * mu * e;
        d[1][1] = 2.0 * mu * e;
    });
    let c = against_base(r);
    assert_eq!(check(&c, "affine.K").verdict, Verdict::Pass);
    let m = check(&c, "affine.mu_biaxial");
    assert_eq!(m.verdict, Verdict::Fail);
    assert_cause(m, "tangential-not-loaded", &c);
    assert!(!causes_of(&c).contains(&"unsymmetrised-stress"));
}

#[test]
fn every_stress_scaled_alike_names_a_material_constant() {
    let mut r = as_code("lammps");
    scale_all_stresses(&mut r, 1.02);
    let c = against_base(r);
    assert!(
        causes_of(&c).contains(&"wrong-material-constant"),
        "{:?}",
        c.causes
    );
    assert!(!causes_of(&c).contains(&"tension-positive"));
}

#[test]
fn a_large_residual_widens_the_tolerance_and_an_unconverged_run_is_named() {
    let mut r = as_code("yade");
    let t = r.tests.biaxial.as_mut().unwrap();
    t.residual = 1e-5;
    plant(&mut r, TestName::Biaxial, Stage::Relaxed, |d| {
        d.iter_mut().flatten().for_each(|v| *v *= 1.05)
    });
    let c = against_base(r);
    let mu = check(&c, "relaxed.mu_biaxial");
    assert!(mu.tolerance.rel > 2.0 * synthetic::LIN_RELAXED);
    assert_eq!(mu.verdict, Verdict::Fail);
    assert_cause(mu, "relaxation-not-converged", &c);
    assert_eq!(check(&c, "affine.mu_biaxial").verdict, Verdict::Pass);
}

#[test]
fn a_marginal_difference_is_marginal_and_does_not_fail_the_comparison() {
    let mut r = as_code("lammps");
    // 2 x the affine tolerance (2 x 3e-4) on the biaxial test's xx and yy.
    plant(&mut r, TestName::Biaxial, Stage::Affine, |d| {
        d[0][0] *= 1.0 + 1.2e-3;
        d[1][1] *= 1.0 + 1.2e-3;
    });
    let c = against_base(r);
    assert_eq!(check(&c, "affine.mu_biaxial").verdict, Verdict::Marginal);
    assert_eq!(c.verdict, Verdict::Marginal);
    assert!(c.passed());
}

#[test]
fn a_test_a_code_cannot_run_is_not_available_with_its_reason() {
    let mut r = as_code("liggghts");
    r.tests.pure_shear = None;
    r.moduli = crate::schema::Moduli::from_tests(&r.tests, r.strain);
    r.unavailable.insert(
        "pure_shear".into(),
        "triclinic cells lose periodic contacts in LIGGGHTS 3.8".into(),
    );
    let c = against_base(r);
    let mu = check(&c, "relaxed.mu_pure_shear");
    assert_eq!(mu.verdict, Verdict::NotAvailable);
    assert!(mu.note.as_ref().unwrap().contains("triclinic"));
    let xy = check(&c, "pure_shear.affine.xy");
    assert!(xy
        .note
        .as_ref()
        .unwrap()
        .contains("not available in liggghts: triclinic"));
    assert_eq!(c.verdict, Verdict::Pass);
    let mut silent = as_code("liggghts");
    silent.tests.biaxial = None;
    silent.moduli = crate::schema::Moduli::from_tests(&silent.tests, silent.strain);
    let c = against_base(silent);
    assert!(check(&c, "affine.mu_biaxial")
        .note
        .as_ref()
        .unwrap()
        .contains("no reason given"));
}

/// Scale a test's stress changes at one stage by `f`.
fn scaled(r: &mut ModuliResult, t: TestName, s: Stage, f: f64) {
    plant(r, t, s, |d| d.iter_mut().flatten().for_each(|v| *v *= f));
}

#[test]
fn each_planted_fault_names_its_cause() {
    type Plant = fn(&mut ModuliResult);
    let cases: [(&str, Plant, &str); 8] = [
        (
            "yade",
            |r| {
                scaled(r, TestName::PureShear, Stage::Affine, 1.002);
                scaled(r, TestName::Biaxial, Stage::Affine, 1.002);
            },
            "yade-granular-ratcheting",
        ),
        (
            "liggghts",
            |r| scaled(r, TestName::Biaxial, Stage::Affine, 1.001),
            "liggghts-total-displacement-spring",
        ),
        (
            "lammps",
            |r| scaled(r, TestName::Biaxial, Stage::Relaxed, 1.004),
            "lever-arm",
        ),
        (
            "lammps",
            |r| {
                let t = r.tests.biaxial.as_mut().unwrap();
                t.extra.insert("contacts_slid".into(), 4.into());
                scaled(r, TestName::Biaxial, Stage::Relaxed, 1.03);
            },
            "contacts-changed-during-test",
        ),
        (
            "lammps",
            |r| {
                let t = r.tests.uniaxial.as_mut().unwrap();
                t.extra.insert("linearity_affine".into(), 0.02.into());
                scaled(r, TestName::Uniaxial, Stage::Affine, 1.2);
            },
            "strain-too-large",
        ),
        ("lammps", |r| r.alpha = 0.5, "setup-differs"),
        (
            "liggghts",
            |r| {
                r.contacts -= 360;
                r.z = 2.0 * r.contacts as f64 / r.n as f64;
            },
            "contacts-differ",
        ),
        ("lammps", |r| r.stress[1][0] += 50.0, "unsymmetrised-stress"),
    ];
    for (code, fault, cause) in cases {
        let mut r = as_code(code);
        fault(&mut r);
        let c = against_base(r);
        assert!(c.verdict.deviates(), "{cause}: nothing deviates");
        assert!(
            causes_of(&c).contains(&cause),
            "{cause} not named: {:?}",
            c.causes
        );
        // Every deviating check is explained by something.
        for k in c.checks.iter().filter(|k| k.verdict.deviates()) {
            assert!(!k.causes.is_empty(), "{cause}: {} unexplained", k.quantity);
        }
    }
}

#[test]
fn regression_against_itself_passes_and_against_a_change_fails() {
    let golden = base();
    assert!(regression(&golden, &golden).passed());
    let mut fresh = golden.clone();
    fresh.contacts += 1;
    let c = regression(&fresh, &golden);
    assert!(!c.passed());
    assert_eq!(c.reference, "golden");
    assert_eq!(c.runs[1].label, "fresh");
}

#[test]
fn labels_are_made_unique() {
    let c = compare(run("crossdem", base()), vec![run("crossdem", base())]);
    assert_eq!(c.runs[1].label, "crossdem#2");
}

#[test]
fn a_residual_above_the_requested_tol_fails_however_little_the_moduli_moved() {
    let with_tol = |residual: f64| {
        let mut r = as_code("lammps");
        r.extra.insert(KEY_REQUESTED_TOL.into(), 1e-8.into());
        r.tests.biaxial.as_mut().unwrap().residual = residual;
        against_base(r)
    };
    let c = with_tol(1e-4);
    let k = check(&c, "consistency.biaxial.residual");
    assert_eq!(k.verdict, Verdict::Fail);
    assert_cause(k, "relaxation-not-converged", &c);
    assert_eq!(check(&c, "relaxed.mu_biaxial").verdict, Verdict::Pass);
    // an honest run stops at or below the tolerance, and without a requested tol nothing is checked
    assert!(with_tol(1e-8).passed());
    assert!(!against_base(as_code("lammps"))
        .checks
        .iter()
        .any(|k| k.quantity.ends_with(".residual")));
}

#[test]
fn a_code_that_blew_up_fails_with_the_cause_from_its_log() {
    let c = against_base(as_code("lammps")).with_failed_run(
        "yade",
        "unstable-time-step",
        "log.txt: ERROR: Lost atoms",
    );
    assert_eq!(c.verdict, Verdict::Fail);
    let k = c.checks_of("yade").next().unwrap();
    assert_eq!((k.quantity.as_str(), k.verdict), (RAN, Verdict::Fail));
    assert_eq!(causes_of(&c), ["unstable-time-step"]);
    assert_eq!(c.runs.last().unwrap().failed, 1);
    assert!(crate::explain::teaching_page(&c).contains("Lost atoms"));
}
