//! Tolerances, each with the reason it has the size it has, derived from the two runs where the runs
//! report what is needed (linearity errors, relaxation residuals) and assumed otherwise, saying so.
//! The derivation is documented in `docs/tolerances.md`.

use crate::quantity::{max_abs, max_abs_diff, Quantity, Stage, TestName};
use crate::schema::{ModuliResult, TestResult};
use serde::Serialize;

/// Weight c of the linearity errors: an implementation difference of higher order in the strain
/// is taken to be at most as large as the measured departure from linearity.
pub const LINEARITY_FACTOR: f64 = 1.0;
/// Linearity error assumed when a run does not report one (`linearity_affine`/`_relaxed`).
pub const DEFAULT_LINEARITY: f64 = 1e-3;
/// Force-imbalance ratio right after the affine step assumed when neither run reports one.
pub const DEFAULT_INITIAL_IMBALANCE: f64 = 1e-3;
/// Relative tolerance of quantities computed by the same formula from the same contacts.
pub const FORMULA_TOL: f64 = 1e-9;
/// Round-off floor of relaxed quantities (many steps of position updates).
pub const RELAXED_FLOOR: f64 = 1e-8;
/// Relative tolerance of values that differ only by the rounding of one division or a decimal.
pub const ROUNDOFF_TOL: f64 = 1e-12;
/// Key of a test's affine linearity error (relative difference of the modulus at e and 2e).
pub const KEY_LINEARITY_AFFINE: &str = "linearity_affine";
/// Key of a test's relaxed linearity error.
pub const KEY_LINEARITY_RELAXED: &str = "linearity_relaxed";
/// Key of a test's force-imbalance ratio right after the affine step.
pub const KEY_INITIAL_IMBALANCE: &str = "initial_imbalance";
/// Key of a test's known law term of the affine stress: the relative size of a difference of
/// the code's law from the paper's that is of first order in the strain (so not in its linearity
/// error), as the code's reader derives it (docs/codes/; e.g. LAMMPS's contact point).
pub const KEY_LAW_AFFINE: &str = "law_term_affine";
/// Key of a test's known law term of the relaxed stress.
pub const KEY_LAW_RELAXED: &str = "law_term_relaxed";

/// A relative tolerance and why it is that size.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tolerance {
    /// Largest |difference| / scale that passes.
    pub rel: f64,
    /// Where the number comes from.
    pub reason: String,
}

impl Tolerance {
    fn new(rel: f64, reason: impl Into<String>) -> Self {
        Tolerance {
            rel,
            reason: reason.into(),
        }
    }
}

/// The tolerance for comparing quantity `q` of `run` with the same quantity of `reference`.
pub fn tolerance(q: &Quantity, run: &ModuliResult, reference: &ModuliResult) -> Tolerance {
    use Quantity::*;
    let pair = Pair { run, reference };
    match *q {
        N | Contacts | Rattlers => Tolerance::new(0.0, "exact: same positions, same law"),
        Z | ZNoRattlers => Tolerance::new(
            ROUNDOFF_TOL,
            "exact count; 1e-12 admits only the rounding of 2C/N",
        ),
        Alpha | Friction | Strain => Tolerance::new(
            ROUNDOFF_TOL,
            "same run parameters; 1e-12 admits decimal round-off",
        ),
        Phi => Tolerance::new(
            ROUNDOFF_TOL,
            "same positions and radii; 1e-12 admits round-off",
        ),
        Pressure | Stress(..) => Tolerance::new(
            FORMULA_TOL,
            "same formula on the same contacts; 1e-9 admits round-off of the force sums",
        ),
        Dstress(t, Stage::Affine, ..) => pair.affine(&[t]),
        Dstress(t, Stage::Relaxed, ..) => {
            let unrelaxed = |r: &ModuliResult| {
                t.get(&r.tests).map(|tr| {
                    max_abs_diff(&tr.affine_dstress, &tr.relaxed_dstress)
                        / max_abs(&tr.relaxed_dstress)
                })
            };
            pair.relaxed(t, unrelaxed(run), unrelaxed(reference))
        }
        Modulus(stage, m) => match m.parts() {
            Some((a, b)) => {
                let ta = tolerance(&Modulus(stage, a), run, reference);
                let tb = tolerance(&Modulus(stage, b), run, reference);
                Tolerance::new(
                    ta.rel + tb.rel,
                    format!(
                        "sum of its parts: {} {:.1e} + {} {:.1e}",
                        a.key(),
                        ta.rel,
                        b.key(),
                        tb.rel
                    ),
                )
            }
            None => match stage {
                Stage::Affine => pair.affine(m.tests()),
                Stage::Relaxed => {
                    let unrelaxed = |r: &ModuliResult| {
                        let a = m.value(&r.moduli.affine)?;
                        let b = m.value(&r.moduli.relaxed)?;
                        Some((a - b).abs() / b.abs())
                    };
                    pair.relaxed(m.tests()[0], unrelaxed(run), unrelaxed(reference))
                }
            },
        },
    }
}

/// The two runs a tolerance is derived from.
struct Pair<'a> {
    run: &'a ModuliResult,
    reference: &'a ModuliResult,
}

/// A term read from a run, or assumed when the run does not report it.
struct Term {
    value: f64,
    assumed: bool,
}

impl Term {
    fn describe(&self) -> String {
        if self.assumed {
            format!("{:.1e} assumed", self.value)
        } else {
            format!("{:.1e}", self.value)
        }
    }
}

impl Pair<'_> {
    fn both(&self) -> [&ModuliResult; 2] {
        [self.run, self.reference]
    }

    /// rel = max(FORMULA_TOL, c * (lin_run + lin_reference)) + law_run + law_reference over the
    /// tests the quantity uses.
    fn affine(&self, tests: &[TestName]) -> Tolerance {
        let mut sum = 0.0;
        let mut parts = Vec::new();
        for t in tests {
            for r in self.both() {
                let lin = linearity(r, *t, KEY_LINEARITY_AFFINE);
                sum += lin.value;
                parts.push(format!("{} {}", r.code, lin.describe()));
            }
        }
        let (law, law_text) = self.law_terms(tests, KEY_LAW_AFFINE);
        let rel = (LINEARITY_FACTOR * sum).max(FORMULA_TOL) + law;
        Tolerance::new(
            rel,
            format!(
                "max(1e-9 formula, {LINEARITY_FACTOR} x {KEY_LINEARITY_AFFINE} of {}: {}){law_text}",
                names(tests),
                parts.join(" + ")
            ),
        )
    }

    /// The sum of both runs' known law terms `key` over `tests` (0 where a run declares none),
    /// and its part of the reason (empty when 0).
    fn law_terms(&self, tests: &[TestName], key: &str) -> (f64, String) {
        let mut sum = 0.0;
        let mut parts = Vec::new();
        for t in tests {
            for r in self.both() {
                let Some(v) = t.get(&r.tests).and_then(|tr| test_extra(tr, key)) else {
                    continue;
                };
                if v > 0.0 {
                    sum += v;
                    parts.push(format!("{} {} {v:.1e}", r.code, t.key()));
                }
            }
        }
        let text = if parts.is_empty() {
            String::new()
        } else {
            format!(" + known law terms ({key}: {})", parts.join(" + "))
        };
        (sum, text)
    }

    /// rel = c * (lin_run + lin_reference) + relax_run + relax_reference + RELAXED_FLOOR, where
    /// relax = min(min(1, residual / initial_imbalance * |affine - relaxed| / |relaxed|),
    /// residual * pressure / |relaxed dstress|).
    fn relaxed(&self, t: TestName, un_run: Option<f64>, un_ref: Option<f64>) -> Tolerance {
        let mut rel = RELAXED_FLOOR;
        let mut lin_parts = Vec::new();
        let mut relax_parts = Vec::new();
        for (r, other, unrelaxed) in [
            (self.run, self.reference, un_run),
            (self.reference, self.run, un_ref),
        ] {
            let lin = linearity(r, t, KEY_LINEARITY_RELAXED);
            rel += LINEARITY_FACTOR * lin.value;
            lin_parts.push(format!("{} {}", r.code, lin.describe()));
            let (term, text) = relaxation(r, other, t, unrelaxed);
            rel += term;
            relax_parts.push(format!("{} {text}", r.code));
        }
        let (law, law_text) = self.law_terms(&[t], KEY_LAW_RELAXED);
        Tolerance::new(
            rel + law,
            format!(
                "{LINEARITY_FACTOR} x {KEY_LINEARITY_RELAXED} of {} ({}) + relaxation ({}) + floor 1e-8{law_text}",
                t.key(),
                lin_parts.join(" + "),
                relax_parts.join("; ")
            ),
        )
    }
}

fn names(tests: &[TestName]) -> String {
    tests.iter().map(|t| t.key()).collect::<Vec<_>>().join("+")
}

/// A number in a test's `extra` map, when it is a finite number >= 0.
pub fn test_extra(t: &TestResult, key: &str) -> Option<f64> {
    t.extra
        .get(key)
        .and_then(|v| v.as_f64())
        .filter(|v| v.is_finite() && *v >= 0.0)
}

fn linearity(r: &ModuliResult, t: TestName, key: &str) -> Term {
    match t.get(&r.tests).and_then(|tr| test_extra(tr, key)) {
        Some(value) => Term {
            value,
            assumed: false,
        },
        None => Term {
            value: DEFAULT_LINEARITY,
            assumed: true,
        },
    }
}

/// A run's relaxation error estimate and its description: the fraction of the initial imbalance
/// left (residual / initial imbalance, at most 1) times the part of the response that relaxation
/// removes (|affine - relaxed| / |relaxed|), capped at 1, or the dimensional estimate
/// residual x pressure / |relaxed dstress|, whichever is smaller. The initial imbalance is the run's own,
/// else the other run's same test, else [`DEFAULT_INITIAL_IMBALANCE`].
pub fn relaxation(
    r: &ModuliResult,
    other: &ModuliResult,
    t: TestName,
    unrelaxed: Option<f64>,
) -> (f64, String) {
    let Some(tr) = t.get(&r.tests) else {
        return (0.0, "no test".into());
    };
    let own = test_extra(tr, KEY_INITIAL_IMBALANCE).filter(|v| *v > 0.0);
    let from_other = t
        .get(&other.tests)
        .and_then(|o| test_extra(o, KEY_INITIAL_IMBALANCE))
        .filter(|v| *v > 0.0);
    let (imb0, source) = match (own, from_other) {
        (Some(v), _) => (v, ""),
        (None, Some(v)) => (v, " (from the other run)"),
        (None, None) => (DEFAULT_INITIAL_IMBALANCE, " assumed"),
    };
    let left = if tr.residual.is_finite() {
        (tr.residual / imb0).min(1.0)
    } else {
        1.0
    };
    let unrelaxed = unrelaxed.filter(|u| u.is_finite()).unwrap_or(1.0);
    let by_fraction = (left * unrelaxed).min(1.0);
    // A second, dimensional estimate: a force imbalance `residual` (relative to the mean contact
    // force) leaves a stress error of about residual x pressure, against the stress change.
    let scale = tr
        .relaxed_dstress
        .iter()
        .flatten()
        .fold(0.0f64, |a, x| a.max(x.abs()));
    let by_stress = if scale > 0.0 && tr.residual.is_finite() {
        tr.residual * r.pressure.abs() / scale
    } else {
        f64::INFINITY
    };
    let term = by_fraction.min(by_stress);
    (
        term,
        format!(
            "min(residual {:.1e} / initial imbalance {imb0:.1e}{source} x unrelaxed {unrelaxed:.2}, residual x p / |dstress| = {by_stress:.1e}) = {term:.1e}",
            tr.residual
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantity::Modulus;
    use crate::synthetic;

    #[test]
    fn affine_tolerance_is_the_sum_of_both_linearity_errors() {
        let a = synthetic::base();
        let tol = tolerance(
            &Quantity::Dstress(TestName::Uniaxial, Stage::Affine, 0, 0),
            &a,
            &a,
        );
        assert!((tol.rel - 2.0 * synthetic::LIN_AFFINE).abs() < 1e-15);
        assert!(!tol.reason.contains("assumed"));
    }

    #[test]
    fn missing_linearity_is_assumed_and_said() {
        let a = synthetic::base();
        let mut b = a.clone();
        b.tests
            .uniaxial
            .as_mut()
            .unwrap()
            .extra
            .remove(KEY_LINEARITY_AFFINE);
        let tol = tolerance(&Quantity::Modulus(Stage::Affine, Modulus::K), &b, &a);
        assert!((tol.rel - (synthetic::LIN_AFFINE + DEFAULT_LINEARITY)).abs() < 1e-15);
        assert!(tol.reason.contains("assumed"));
    }

    #[test]
    fn relaxed_tolerance_grows_with_the_residual() {
        let a = synthetic::base();
        let q = Quantity::Modulus(Stage::Relaxed, Modulus::MuBiaxial);
        let small = tolerance(&q, &a, &a).rel;
        let mut b = a.clone();
        b.tests.biaxial.as_mut().unwrap().residual = 1e-4;
        let large = tolerance(&q, &b, &a).rel;
        // residual / imbalance goes from 1e-9 / 1e-2 to 1e-4 / 1e-2, times the unrelaxed
        // fraction of mu, (208 - 135) / 135.
        let unrelaxed = (synthetic::MU_AFFINE - synthetic::MU_RELAXED) / synthetic::MU_RELAXED;
        let expected = (1e-4 - synthetic::RESIDUAL) / synthetic::IMBALANCE * unrelaxed;
        assert!(
            (large - small - expected).abs() < 1e-9 * expected,
            "{large} {small}"
        );
    }

    #[test]
    fn initial_imbalance_comes_from_the_other_run_when_missing() {
        let a = synthetic::base();
        let mut b = a.clone();
        let t = b.tests.biaxial.as_mut().unwrap();
        t.extra.remove(KEY_INITIAL_IMBALANCE);
        t.residual = 1e-4;
        let q = Quantity::Modulus(Stage::Relaxed, Modulus::MuBiaxial);
        let tol = tolerance(&q, &b, &a);
        assert!(tol.reason.contains("from the other run"), "{}", tol.reason);
        let mut a2 = a.clone();
        a2.tests
            .biaxial
            .as_mut()
            .unwrap()
            .extra
            .remove(KEY_INITIAL_IMBALANCE);
        let tol2 = tolerance(&q, &b, &a2);
        assert!(tol2.reason.contains("assumed"));
        assert!(tol2.rel > tol.rel);
    }

    #[test]
    fn a_ratio_adds_the_tolerances_of_its_parts() {
        let a = synthetic::base();
        let k = tolerance(&Quantity::Modulus(Stage::Relaxed, Modulus::K), &a, &a).rel;
        let mu = tolerance(
            &Quantity::Modulus(Stage::Relaxed, Modulus::MuPureShear),
            &a,
            &a,
        )
        .rel;
        let ratio = tolerance(
            &Quantity::Modulus(Stage::Relaxed, Modulus::KOverMuPureShear),
            &a,
            &a,
        )
        .rel;
        assert!((ratio - k - mu).abs() < 1e-18);
    }

    #[test]
    fn a_declared_law_term_adds_to_the_tolerance_of_its_test_only() {
        let a = synthetic::base();
        let mut b = a.clone();
        let t = b.tests.pure_shear.as_mut().unwrap();
        t.extra
            .insert(KEY_LAW_AFFINE.into(), serde_json::json!(3e-5));
        t.extra
            .insert(KEY_LAW_RELAXED.into(), serde_json::json!(5e-5));
        let q = |stage, m| tolerance(&Quantity::Modulus(stage, m), &b, &a);
        let before = |stage, m| tolerance(&Quantity::Modulus(stage, m), &a, &a).rel;
        let mu = Modulus::MuPureShear;
        assert!((q(Stage::Affine, mu).rel - before(Stage::Affine, mu) - 3e-5).abs() < 1e-15);
        assert!((q(Stage::Relaxed, mu).rel - before(Stage::Relaxed, mu) - 5e-5).abs() < 1e-15);
        assert!(q(Stage::Affine, mu).reason.contains("known law terms"));
        assert_eq!(
            q(Stage::Affine, Modulus::K).rel,
            before(Stage::Affine, Modulus::K)
        );
    }

    #[test]
    fn exact_quantities_have_zero_tolerance() {
        let a = synthetic::base();
        assert_eq!(tolerance(&Quantity::Contacts, &a, &a).rel, 0.0);
        assert_eq!(tolerance(&Quantity::Pressure, &a, &a).rel, FORMULA_TOL);
    }
}
