//! Checking results quantity by quantity against a reference result: each check carries the two
//! values, the relative difference, the tolerance with its reason, a verdict and the likely causes.

use crate::catalogue::{Catalogue, Evidence};
use crate::quantity::{max_abs, max_abs_diff, Group, Modulus, Quantity, Stage, TestName};
use crate::schema::{ModuliResult, ModuliSet, Tensor};
use crate::tolerance::{tolerance, Tolerance, ROUNDOFF_TOL};
use serde::Serialize;

/// Schema name of the verdict JSON.
pub const VERDICT_SCHEMA: &str = "crossdem.compare.v1";

/// Outcome of one check. Ordered from best to worst.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// |diff| <= tol.
    Pass,
    /// The quantity is missing from one of the two results (with the reason).
    NotAvailable,
    /// tol < |diff| <= 3 tol.
    Marginal,
    /// |diff| > 3 tol (or not a number).
    Fail,
}

impl Verdict {
    /// Judge a relative difference against a relative tolerance.
    pub fn judge(diff: f64, tol: f64) -> Verdict {
        let d = diff.abs();
        if d <= tol {
            Verdict::Pass
        } else if d <= 3.0 * tol {
            Verdict::Marginal
        } else {
            Verdict::Fail
        }
    }

    /// `pass`, `not available`, `marginal`, `FAIL`.
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::NotAvailable => "not available",
            Verdict::Marginal => "marginal",
            Verdict::Fail => "FAIL",
        }
    }

    /// Failed or marginal.
    pub fn deviates(self) -> bool {
        matches!(self, Verdict::Marginal | Verdict::Fail)
    }
}

/// One result with the name it is shown under.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Label in the reports (for example `lammps` or `lammps:run2`); unique in a comparison.
    pub label: String,
    /// The result.
    pub result: ModuliResult,
}

/// One quantity of one run judged against the reference (or, for consistency checks, against
/// the run itself).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// Label of the run judged.
    pub run: String,
    /// Its code.
    pub code: String,
    /// Quantity id (see [`Quantity::id`] and [`consistency_ids`]).
    pub quantity: String,
    /// Report group.
    pub group: Group,
    /// The run's value (for a consistency check, its discrepancy).
    pub value: Option<f64>,
    /// The reference's value (none for consistency checks).
    pub reference: Option<f64>,
    /// (value - reference) / scale of the reference (largest |component| for a tensor component);
    /// for a consistency check, the relative discrepancy.
    pub diff: Option<f64>,
    /// Tolerance and its reason.
    pub tolerance: Tolerance,
    /// Verdict.
    pub verdict: Verdict,
    /// Why the check could not be made ("not available in liggghts: ...").
    pub note: Option<String>,
    /// Ids of the catalogue causes that fit this deviation.
    pub causes: Vec<String>,
}

/// A catalogue cause that fits the deviations of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CauseMatch {
    /// Label of the run.
    pub run: String,
    /// Catalogue id.
    pub id: String,
    /// Catalogue title.
    pub title: String,
    /// The deviating quantities it explains.
    pub quantities: Vec<String>,
}

/// Summary of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Label.
    pub label: String,
    /// Code.
    pub code: String,
    /// The code's version.
    pub code_version: String,
    /// Worst verdict of its checks (not-available checks do not count).
    pub verdict: Verdict,
    /// Checks passed.
    pub passed: usize,
    /// Checks marginal.
    pub marginal: usize,
    /// Checks failed.
    pub failed: usize,
    /// Checks that could not be made.
    pub not_available: usize,
}

/// A whole comparison: every check of every run against the reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Always [`VERDICT_SCHEMA`].
    pub schema: &'static str,
    /// Worst verdict over all runs.
    pub verdict: Verdict,
    /// Label of the reference run.
    pub reference: String,
    /// One summary per run, the reference first.
    pub runs: Vec<RunSummary>,
    /// All checks, run by run, in report order.
    pub checks: Vec<Check>,
    /// Causes that fit the deviations.
    pub causes: Vec<CauseMatch>,
    /// Every run against the linear limit, when a linear result was given ([`Comparison::anchored`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anchor: Option<crate::anchor::Anchor>,
    /// With an anchor: `pass`, `consistent, biased` or `FAIL` ([`crate::verdict::overall`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub overall: Option<&'static str>,
    /// With an anchor: the summary line ([`crate::verdict::summary_line`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary: Option<String>,
    /// The runs compared, the reference first (not written to the verdict JSON).
    #[serde(skip)]
    pub results: Vec<Run>,
}

impl Comparison {
    /// No check failed (marginal checks are reported but do not fail the comparison).
    pub fn passed(&self) -> bool {
        self.verdict != Verdict::Fail
    }

    /// The verdict as pretty JSON (schema [`VERDICT_SCHEMA`]).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a comparison serialises")
    }

    /// The comparison with every run judged against the linear result `linear` (crossdem's
    /// exact linear response of the same packing and law).
    pub fn anchored(mut self, linear: &ModuliResult) -> Self {
        self.anchor = Some(crate::anchor::anchor(&self, linear));
        self.overall = Some(crate::verdict::overall(&self).label());
        self.summary = Some(crate::verdict::summary_line(&self));
        self
    }

    /// The comparison with a code that failed to run for a catalogued cause `id` (for example
    /// `unstable-time-step`): one failed check [`RAN`] of run `label`, its note `evidence` (the
    /// line of the code's log that shows the cause), and the cause named for it.
    pub fn with_failed_run(mut self, label: &str, id: &str, evidence: &str) -> Self {
        let title = Catalogue::builtin()
            .get(id)
            .map_or_else(|| id.to_string(), |c| c.title.clone());
        self.checks.push(Check {
            run: label.into(),
            code: label.into(),
            quantity: RAN.into(),
            group: Group::Consistency,
            value: None,
            reference: None,
            diff: None,
            tolerance: Tolerance {
                rel: 0.0,
                reason: "a code that stops with an error gives no result".into(),
            },
            verdict: Verdict::Fail,
            note: Some(evidence.into()),
            causes: vec![id.into()],
        });
        self.causes.push(CauseMatch {
            run: label.into(),
            id: id.into(),
            title,
            quantities: vec![RAN.into()],
        });
        self.runs.push(RunSummary {
            label: label.into(),
            code: label.into(),
            code_version: String::new(),
            verdict: Verdict::Fail,
            passed: 0,
            marginal: 0,
            failed: 1,
            not_available: 0,
        });
        self.verdict = Verdict::Fail;
        self
    }

    /// The checks of one run.
    pub fn checks_of<'a>(&'a self, label: &'a str) -> impl Iterator<Item = &'a Check> + 'a {
        self.checks.iter().filter(move |c| c.run == label)
    }

    /// The result of a run by label.
    pub fn result(&self, label: &str) -> Option<&ModuliResult> {
        self.results
            .iter()
            .find(|r| r.label == label)
            .map(|r| &r.result)
    }
}

/// Compare every run with the reference using the built-in catalogue. The reference gets only its
/// consistency checks. Labels are made unique by appending `#2`, `#3`, ...
pub fn compare(reference: Run, runs: Vec<Run>) -> Comparison {
    compare_with(reference, runs, Catalogue::builtin())
}

/// Regression mode: judge a fresh crossdem result against a stored golden one, with the same
/// tolerances and catalogue as a cross-code comparison.
pub fn regression(fresh: &ModuliResult, golden: &ModuliResult) -> Comparison {
    compare(
        Run {
            label: "golden".into(),
            result: golden.clone(),
        },
        vec![Run {
            label: "fresh".into(),
            result: fresh.clone(),
        }],
    )
}

/// [`compare`] with a given catalogue.
pub fn compare_with(reference: Run, runs: Vec<Run>, catalogue: &Catalogue) -> Comparison {
    let mut all = vec![reference];
    all.extend(runs);
    unique_labels(&mut all);
    let reference = &all[0];
    let mut checks = Vec::new();
    let mut causes = Vec::new();
    for (k, run) in all.iter().enumerate() {
        let mut own = consistency_checks(run);
        if k > 0 {
            own.extend(
                Quantity::all()
                    .iter()
                    .map(|q| check_quantity(q, run, reference)),
            );
        }
        if own.iter().any(|c| c.verdict.deviates()) {
            let evidence = Evidence {
                run: &run.result,
                reference: &reference.result,
                checks: &own,
            };
            for cause in catalogue.matches(&evidence) {
                let explained: Vec<String> = own
                    .iter()
                    .filter(|c| c.verdict.deviates() && cause.explains_quantity(&c.quantity))
                    .map(|c| c.quantity.clone())
                    .collect();
                if explained.is_empty() {
                    continue;
                }
                for c in own.iter_mut().filter(|c| explained.contains(&c.quantity)) {
                    c.causes.push(cause.id.clone());
                }
                causes.push(CauseMatch {
                    run: run.label.clone(),
                    id: cause.id.clone(),
                    title: cause.title.clone(),
                    quantities: explained,
                });
            }
        }
        checks.extend(own);
    }
    let runs: Vec<RunSummary> = all.iter().map(|r| summarise(r, &checks)).collect();
    let verdict = runs
        .iter()
        .map(|r| r.verdict)
        .max()
        .unwrap_or(Verdict::Pass);
    Comparison {
        schema: VERDICT_SCHEMA,
        verdict,
        reference: all[0].label.clone(),
        runs,
        checks,
        causes,
        anchor: None,
        overall: None,
        summary: None,
        results: all,
    }
}

fn unique_labels(runs: &mut [Run]) {
    let mut seen: Vec<String> = Vec::new();
    for r in runs.iter_mut() {
        let base = r.label.clone();
        let mut k = 1;
        while seen.contains(&r.label) {
            k += 1;
            r.label = format!("{base}#{k}");
        }
        seen.push(r.label.clone());
    }
}

fn summarise(run: &Run, checks: &[Check]) -> RunSummary {
    let own: Vec<&Check> = checks.iter().filter(|c| c.run == run.label).collect();
    let count = |v: Verdict| own.iter().filter(|c| c.verdict == v).count();
    RunSummary {
        label: run.label.clone(),
        code: run.result.code.clone(),
        code_version: run.result.code_version.clone(),
        verdict: own
            .iter()
            .map(|c| c.verdict)
            .filter(|v| *v != Verdict::NotAvailable)
            .max()
            .unwrap_or(Verdict::Pass),
        passed: count(Verdict::Pass),
        marginal: count(Verdict::Marginal),
        failed: count(Verdict::Fail),
        not_available: count(Verdict::NotAvailable),
    }
}

/// Why `r` cannot give quantity `q`, from its `unavailable` map.
fn unavailable_reason(r: &ModuliResult, q: &Quantity) -> String {
    let keys = q.unavailable_keys();
    keys.iter()
        .find_map(|k| r.unavailable.get(k))
        .map(|v| match v.as_str() {
            Some(s) => s.to_string(),
            None => v.to_string(),
        })
        .unwrap_or_else(|| {
            format!(
                "no reason given (its `unavailable` map has none of {})",
                keys.join(", ")
            )
        })
}

/// Judge one quantity of `run` against `reference`.
pub fn check_quantity(q: &Quantity, run: &Run, reference: &Run) -> Check {
    let (a, b) = (&run.result, &reference.result);
    let (value, refv) = (q.value(a), q.value(b));
    let tol = tolerance(q, a, b);
    let mut check = Check {
        run: run.label.clone(),
        code: a.code.clone(),
        quantity: q.id(),
        group: q.group(),
        value,
        reference: refv,
        diff: None,
        tolerance: tol,
        verdict: Verdict::NotAvailable,
        note: None,
        causes: Vec::new(),
    };
    match (value, refv) {
        (Some(v), Some(r)) => {
            let scale = q.scale(b).unwrap_or(0.0);
            let d = relative(v - r, scale);
            check.diff = Some(d);
            check.verdict = Verdict::judge(d, check.tolerance.rel);
        }
        (None, _) => {
            check.note = Some(format!(
                "not available in {}: {}",
                run.label,
                unavailable_reason(a, q)
            ));
        }
        (Some(_), None) => {
            check.note = Some(format!(
                "not available in the reference {}: {}",
                reference.label,
                unavailable_reason(b, q)
            ));
        }
    }
    check
}

/// `d / scale`, with 0/0 = 0 and d/0 = +-inf.
fn relative(d: f64, scale: f64) -> f64 {
    if d == 0.0 {
        0.0
    } else {
        d / scale
    }
}

/// Ids of the consistency checks every result gets, which compare a result with itself.
pub fn consistency_ids() -> Vec<String> {
    let mut ids = vec![
        "consistency.stress.symmetry".to_string(),
        "consistency.pressure".to_string(),
        "consistency.z".to_string(),
    ];
    for t in TestName::ALL {
        for s in Stage::ALL {
            ids.push(format!("consistency.{}.{}.symmetry", t.key(), s.key()));
        }
    }
    for s in Stage::ALL {
        ids.push(format!("consistency.{}.moduli", s.key()));
    }
    ids
}

/// Key of the relaxation tolerance the user requested (`validate --tol`) in a result's extensions:
/// when given, each test's residual is checked against it.
pub const KEY_REQUESTED_TOL: &str = "requested_tol";

/// Id of the check that a code ran at all ([`Comparison::with_failed_run`]).
pub const RAN: &str = "run.completed";

/// Each test's final force-imbalance ratio against the requested tolerance (none without
/// [`KEY_REQUESTED_TOL`]): a run that stopped above it did not relax to what was asked, however
/// little its moduli moved (marginal up to 3x, failed above or not a number).
fn residual_checks(run: &Run) -> Vec<Check> {
    let r = &run.result;
    let Some(tol) = r.extra.get(KEY_REQUESTED_TOL).and_then(|v| v.as_f64()) else {
        return Vec::new();
    };
    TestName::ALL
        .iter()
        .filter_map(|t| t.get(&r.tests).map(|tr| (t, tr.residual)))
        .map(|(t, residual)| Check {
            run: run.label.clone(),
            code: r.code.clone(),
            quantity: format!("consistency.{}.residual", t.key()),
            group: Group::Consistency,
            value: Some(residual),
            reference: Some(tol),
            diff: Some(residual),
            tolerance: Tolerance {
                rel: tol,
                reason: format!("the relaxation must stop at the requested --tol {tol:e}"),
            },
            verdict: Verdict::judge(residual, tol),
            note: None,
            causes: Vec::new(),
        })
        .collect()
}

/// Every id a check can have: the quantities, the consistency checks, the residuals against a
/// requested tolerance and [`RAN`].
pub fn all_ids() -> Vec<String> {
    let mut ids: Vec<String> = Quantity::all().iter().map(Quantity::id).collect();
    ids.extend(consistency_ids());
    for t in TestName::ALL {
        ids.push(format!("consistency.{}.residual", t.key()));
    }
    ids.push(RAN.to_string());
    ids
}

/// Largest |t_ij - t_ji| relative to the tensor's size.
fn asymmetry(t: &Tensor) -> f64 {
    let transposed: Tensor = std::array::from_fn(|i| std::array::from_fn(|j| t[j][i]));
    relative(max_abs_diff(t, &transposed), max_abs(t))
}

/// Largest relative difference between reported and recomputed moduli; infinite when one is
/// given and the other is not.
fn moduli_mismatch(reported: &ModuliSet, recomputed: &ModuliSet) -> f64 {
    let mut worst: f64 = 0.0;
    for m in [
        Modulus::M,
        Modulus::K,
        Modulus::MuPureShear,
        Modulus::MuBiaxial,
    ] {
        match (m.value(reported), m.value(recomputed)) {
            (Some(a), Some(b)) => worst = worst.max(relative(a - b, b).abs()),
            (None, None) => {}
            _ => worst = f64::INFINITY,
        }
    }
    worst
}

/// The checks of a result against itself: symmetric tensors, pressure = tr/3, Z = 2C/N and
/// moduli that follow from the stress changes by the schema's formulas.
pub fn consistency_checks(run: &Run) -> Vec<Check> {
    let r = &run.result;
    let make = |id: String, disc: f64, reason: &str| Check {
        run: run.label.clone(),
        code: r.code.clone(),
        quantity: id,
        group: Group::Consistency,
        value: Some(disc),
        reference: None,
        diff: Some(disc),
        tolerance: Tolerance {
            rel: ROUNDOFF_TOL,
            reason: reason.into(),
        },
        verdict: Verdict::judge(disc, ROUNDOFF_TOL),
        note: None,
        causes: Vec::new(),
    };
    const SYM: &str = "the schema stores the symmetric part; 1e-12 admits round-off";
    // the mean normal stress: tr(sigma)/3, or (sigma_xx + sigma_yy)/2 of a 2D result (N/m)
    let trace = if r.dim() == 2 {
        (r.stress[0][0] + r.stress[1][1]) / 2.0
    } else {
        (r.stress[0][0] + r.stress[1][1] + r.stress[2][2]) / 3.0
    };
    let mut v = vec![
        make(
            "consistency.stress.symmetry".into(),
            asymmetry(&r.stress),
            SYM,
        ),
        make(
            "consistency.pressure".into(),
            relative(r.pressure - trace, trace).abs(),
            "pressure = tr(sigma)/3 (2D: (sigma_xx + sigma_yy)/2); 1e-12 admits round-off",
        ),
        make(
            "consistency.z".into(),
            relative(r.z - 2.0 * r.contacts as f64 / r.n as f64, r.z).abs(),
            "Z = 2 contacts / n; 1e-12 admits round-off",
        ),
    ];
    for t in TestName::ALL {
        if let Some(tr) = t.get(&r.tests) {
            for s in Stage::ALL {
                v.push(make(
                    format!("consistency.{}.{}.symmetry", t.key(), s.key()),
                    asymmetry(s.dstress(tr)),
                    SYM,
                ));
            }
        }
    }
    let recomputed = crate::schema::Moduli::from_tests_in(&r.tests, r.strain, r.dim());
    for s in Stage::ALL {
        let again = match s {
            Stage::Affine => &recomputed.affine,
            Stage::Relaxed => &recomputed.relaxed,
        };
        v.push(make(
            format!("consistency.{}.moduli", s.key()),
            moduli_mismatch(s.moduli(r), again),
            "moduli follow from the stress changes by the schema's formulas; 1e-12 admits round-off",
        ));
    }
    v.extend(residual_checks(run));
    v
}

#[cfg(test)]
mod tests;
