//! The verdict on a result's moduli, the same for crossdem's runs and the reference codes' parsed
//! results: a relaxed modulus above its affine value, or a negative one with friction, is a
//! failure; `converged` holds only when every relaxation reached its tolerance and nothing
//! failed. And the verdict of a whole comparison against the linear limit ([`Overall`]): codes
//! that agree with each other but not with the linear modulus are `consistent, biased`. Pa,
//! compression positive.

use crate::anchor::percent;
use crate::check::{Comparison, Verdict};
use crate::schema::{ModuliResult, ModuliSet};
use serde_json::{json, Value};

/// The verdict of a comparison, the linear limit included.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overall {
    /// No check failed, and every modulus is within tolerance of the linear limit (or no linear
    /// limit was given).
    Pass,
    /// The codes agree with each other within tolerance, but a modulus is not within tolerance of
    /// the linear limit: the number they agree on is biased.
    ConsistentBiased,
    /// A check between the codes failed.
    Fail,
}

impl Overall {
    /// `pass`, `consistent, biased`, `FAIL`.
    pub fn label(self) -> &'static str {
        match self {
            Overall::Pass => "pass",
            Overall::ConsistentBiased => "consistent, biased",
            Overall::Fail => "FAIL",
        }
    }
}

/// The comparison's verdict: a failed check fails it; else a modulus off the linear limit
/// (marginal or worse against its tolerance) makes it `consistent, biased`.
pub fn overall(c: &Comparison) -> Overall {
    if !c.passed() {
        Overall::Fail
    } else if c.anchor.as_ref().is_some_and(|a| a.verdict.deviates()) {
        Overall::ConsistentBiased
    } else {
        Overall::Pass
    }
}

/// The first line of every report: the verdict, and the largest distance from the linear limit
/// with its number (relative, and the codes' range of the same modulus).
pub fn summary_line(c: &Comparison) -> String {
    let o = overall(c);
    let failed: usize = c.runs.iter().map(|r| r.failed).sum();
    let head = match o {
        Overall::Fail => format!("FAIL: {failed} checks failed between the codes"),
        Overall::ConsistentBiased => "consistent, biased: the codes agree within tolerance, \
            but not with the linear limit"
            .to_string(),
        Overall::Pass => "pass: every check passed".to_string(),
    };
    let Some(a) = &c.anchor else {
        return format!("{head} (no linear limit given)");
    };
    match a.worst() {
        Some(w) => {
            let (lo, hi) = a.range(&w.quantity);
            format!(
                "{head}; {} {} is {} off the linear {:.4e} Pa (tolerance {:.1e}; all codes {} \
                 to {})",
                w.run,
                w.quantity,
                percent(w.diff.unwrap_or(f64::NAN)),
                w.linear.unwrap_or(f64::NAN),
                w.tolerance.rel,
                percent(lo),
                percent(hi)
            )
        }
        None => {
            let far = a
                .checks
                .iter()
                .filter(|k| k.verdict != Verdict::NotAvailable)
                .filter_map(|k| k.diff.map(|d| (d.abs(), k)))
                .max_by(|x, y| x.0.total_cmp(&y.0));
            match far {
                Some((_, k)) => format!(
                    "{head}; every modulus within tolerance of the linear limit (largest: {} {} \
                     {}, tolerance {:.1e})",
                    k.run,
                    k.quantity,
                    percent(k.diff.unwrap_or(0.0)),
                    k.tolerance.rel
                ),
                None => format!("{head}; no modulus to hold against the linear limit"),
            }
        }
    }
}

/// The physical checks on a result's moduli: a relaxed modulus above its affine value (by more
/// than the pressure: the pre-stress terms of the Cauchy stress are of order p), or, with friction
/// (alpha > 0), a relaxed modulus below -p. Each failure as a sentence.
pub fn physical_failures(r: &ModuliResult) -> Vec<String> {
    let slack = r.pressure.abs();
    let named = |m: &ModuliSet| {
        [
            ("M", m.m),
            ("K", m.k),
            ("mu_pure_shear", m.mu_pure_shear),
            ("mu_biaxial", m.mu_biaxial),
        ]
    };
    let mut out = Vec::new();
    for ((name, rel), (_, aff)) in named(&r.moduli.relaxed)
        .into_iter()
        .zip(named(&r.moduli.affine))
    {
        let (Some(rel), Some(aff)) = (rel, aff) else {
            continue;
        };
        if !rel.is_finite() {
            out.push(format!("relaxed {name} is {rel}"));
        } else if rel > aff + slack {
            out.push(format!(
                "relaxed {name} {rel:.4e} Pa is above its affine value {aff:.4e} Pa (relaxation \
                 can only soften)"
            ));
        } else if r.alpha > 0.0 && rel < -slack {
            out.push(format!(
                "relaxed {name} {rel:.4e} Pa is negative with friction (alpha {})",
                r.alpha
            ));
        }
    }
    out
}

/// Record the verdict in a result: `failures` (the physical checks' sentences and the caller's
/// own `reasons`) and `converged`, true only when `reached` (every relaxation reached its
/// tolerance) and nothing failed. Keys are added, none renamed (`crossdem.moduli.v1`).
pub fn record_verdict(r: &mut ModuliResult, reached: bool, reasons: Vec<String>) {
    let mut failures = reasons;
    failures.extend(physical_failures(r));
    let ok = reached && failures.is_empty();
    r.extra.insert("converged".into(), Value::Bool(ok));
    r.extra.insert("failures".into(), json!(failures));
}

/// The failures a result records (empty when none, or for a result written before the key).
pub fn failures(r: &ModuliResult) -> Vec<String> {
    r.extra
        .get("failures")
        .and_then(|v| v.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{compare, Run};
    use crate::synthetic::{as_code, base};

    fn two_codes() -> Comparison {
        let run = |label: &str, result| Run {
            label: label.into(),
            result,
        };
        compare(
            run("crossdem", base()),
            vec![run("lammps", as_code("lammps"))],
        )
    }

    #[test]
    fn codes_that_agree_off_the_linear_limit_are_consistent_biased_and_say_the_number_first() {
        // The linear mu_biaxial 15 % above what both codes measured (as near jamming, when the
        // strain opens contacts): the codes agree, the verdict must not be a plain pass.
        let mut linear = base();
        linear.moduli.relaxed.mu_biaxial = Some(1.15 * crate::synthetic::MU_RELAXED);
        let c = two_codes().anchored(&linear);
        assert!(c.passed());
        assert_eq!(overall(&c), Overall::ConsistentBiased);
        let line = summary_line(&c);
        assert!(line.starts_with("consistent, biased"), "{line}");
        assert!(line.contains("relaxed.mu_biaxial is -13.04 %"), "{line}");
        let table = crate::report::terminal_table(&c);
        assert!(table.starts_with("crossdem compare: consistent, biased"));
        assert_eq!(c.overall, Some("consistent, biased"));
    }

    #[test]
    fn codes_on_the_linear_limit_pass_and_a_failed_check_stays_a_failure() {
        let c = two_codes().anchored(&base());
        assert_eq!(overall(&c), Overall::Pass, "{}", summary_line(&c));
        assert!(summary_line(&c).contains("every modulus within tolerance"));
        let mut bad = as_code("lammps");
        crate::synthetic::scale_all_stresses(&mut bad, 1.1);
        let c = compare(
            Run {
                label: "crossdem".into(),
                result: base(),
            },
            vec![Run {
                label: "lammps".into(),
                result: bad,
            }],
        )
        .anchored(&base());
        assert_eq!(overall(&c), Overall::Fail);
        assert!(summary_line(&c).starts_with("FAIL"));
    }

    #[test]
    fn relaxed_above_affine_or_negative_with_friction_fails_the_verdict() {
        let text = include_str!("../../reference_inputs/golden/fcc.json");
        let good = ModuliResult::from_json(text).unwrap();
        assert!(physical_failures(&good).is_empty());
        let mut r = good.clone();
        r.moduli.relaxed.k = Some(2.0 * good.moduli.affine.k.unwrap());
        r.moduli.relaxed.mu_biaxial = Some(-1e8);
        record_verdict(&mut r, true, Vec::new());
        assert_eq!(r.extra["converged"], false);
        let why = failures(&r).join("; ");
        assert!(
            why.contains("relaxed K") && why.contains("above its affine"),
            "{why}"
        );
        assert!(
            why.contains("mu_biaxial") && why.contains("negative"),
            "{why}"
        );
    }
}
