//! The strain -> 0 anchor of a comparison: crossdem's exact linear response (`--relax exact`) of
//! the same packing and law. Each run's affine and relaxed moduli are judged against it, with a
//! tolerance derived from the run's own linearity error and relaxation residual
//! (`docs/tolerances.md`), and each distance is split into the causes that can be measured:
//! finite strain (linearity error, contacts opened, closed or slid), relaxation (residual) and the
//! code's own law (its difference from crossdem at the same strain, with the catalogue causes
//! that matched it). Pa, compression positive.

use crate::check::{Comparison, Verdict};
use crate::quantity::{Modulus, Quantity, Stage, TestName};
use crate::schema::{ModuliResult, TestResult};
use crate::tolerance::{
    relaxation, tolerance, Tolerance, KEY_INITIAL_IMBALANCE, KEY_LINEARITY_AFFINE,
    KEY_LINEARITY_RELAXED,
};
use serde::Serialize;
use serde_json::json;

/// The moduli judged against the linear limit (the ratios follow from them).
pub const ANCHORED: [Modulus; 4] = [
    Modulus::M,
    Modulus::K,
    Modulus::MuPureShear,
    Modulus::MuBiaxial,
];

/// Keys of a test's contact events over its relaxations.
pub const EVENT_KEYS: [&str; 3] = ["contacts_opened", "contacts_closed", "contacts_slid"];

/// Contacts that opened, closed or slid in one test (None when the code does not count them).
pub fn contact_events(t: &TestResult) -> Option<u64> {
    let counts: Vec<u64> = EVENT_KEYS
        .iter()
        .filter_map(|k| t.extra.get(*k).and_then(|v| v.as_u64()))
        .collect();
    (!counts.is_empty()).then(|| counts.iter().sum())
}

/// A distance from the linear limit split into its measurable causes (relative to the linear
/// modulus).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Split {
    /// Finite strain: the run's linearity error of the test(s) the modulus comes from.
    pub linearity: Option<f64>,
    /// Finite strain: contacts opened, closed or slid in those tests.
    pub contact_events: Option<u64>,
    /// Whose count `contact_events` is: the run's own, or crossdem's at the same strain (the
    /// reference codes do not count them).
    pub events_from: String,
    /// Relaxation: the residual's estimated share of the distance.
    pub relaxation: f64,
    /// The code's own law and set-up: (value - crossdem's value) / linear, at the same strain
    /// (None for crossdem itself).
    pub law: Option<f64>,
    /// Catalogue causes that matched this run's deviations from crossdem.
    pub law_causes: Vec<String>,
}

/// One modulus of one run judged against the linear limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AnchorCheck {
    /// Label of the run.
    pub run: String,
    /// `affine.K`, `relaxed.mu_biaxial`, ...
    pub quantity: String,
    /// The run's modulus, Pa.
    pub value: Option<f64>,
    /// The linear modulus, Pa.
    pub linear: Option<f64>,
    /// (value - linear) / linear.
    pub diff: Option<f64>,
    /// Tolerance and its reason.
    pub tolerance: Tolerance,
    /// Verdict against the linear limit.
    pub verdict: Verdict,
    /// The distance's causes.
    pub split: Split,
}

/// A comparison's anchor: the linear result's moduli and every run's distance from them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Anchor {
    /// What the linear limit is.
    pub source: String,
    /// Worst verdict over the runs' moduli.
    pub verdict: Verdict,
    /// Every run's moduli, run by run.
    pub checks: Vec<AnchorCheck>,
}

impl Anchor {
    /// The deviating check with the largest |diff| / tolerance (None when every one passes).
    pub fn worst(&self) -> Option<&AnchorCheck> {
        let ratio = |c: &AnchorCheck| c.diff.unwrap_or(0.0).abs() / c.tolerance.rel.max(1e-300);
        self.checks
            .iter()
            .filter(|c| c.verdict.deviates())
            .max_by(|a, b| ratio(a).total_cmp(&ratio(b)))
    }

    /// The runs' values of one quantity, (smallest, largest) relative distance.
    pub fn range(&self, quantity: &str) -> (f64, f64) {
        self.checks
            .iter()
            .filter(|c| c.quantity == quantity)
            .filter_map(|c| c.diff)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| {
                (lo.min(d), hi.max(d))
            })
    }
}

/// The linear result as an anchor: its response is linear by construction, so its linearity
/// errors are 0 (written into its tests, so that the tolerance counts only the run's own). The
/// exact solve takes no affine step of its own, so it reports no force imbalance right after one;
/// that imbalance is a property of the affine state (the same packing strained by the same e in
/// every code), so each test takes it from crossdem's dynamic result `ours`, scaled to the linear
/// result's strain (to first order it is proportional to e). A run that does not report its own
/// (LIGGGHTS, YADE) then has its relaxation share judged against the imbalance its relaxation
/// really started from, not an assumed one.
pub fn as_anchor(linear: &ModuliResult, ours: Option<&ModuliResult>) -> ModuliResult {
    let mut a = linear.clone();
    let scale = ours.map_or(0.0, |o| linear.strain / o.strain);
    for name in [TestName::Uniaxial, TestName::PureShear, TestName::Biaxial] {
        let initial = ours
            .and_then(|o| name.get(&o.tests))
            .and_then(|t| crate::tolerance::test_extra(t, KEY_INITIAL_IMBALANCE))
            .map(|v| v * scale)
            .filter(|v| v.is_finite() && *v > 0.0);
        let t = match name {
            TestName::Uniaxial => &mut a.tests.uniaxial,
            TestName::PureShear => &mut a.tests.pure_shear,
            TestName::Biaxial => &mut a.tests.biaxial,
        };
        let Some(t) = t.as_mut() else { continue };
        t.extra.insert(KEY_LINEARITY_AFFINE.into(), json!(0.0));
        t.extra.insert(KEY_LINEARITY_RELAXED.into(), json!(0.0));
        if let Some(v) = initial {
            t.extra.entry(KEY_INITIAL_IMBALANCE).or_insert(json!(v));
        }
    }
    a
}

/// Judge every run of `c` against the linear result `linear` (crossdem's `--relax exact` on the
/// same packing and law).
pub fn anchor(c: &Comparison, linear: &ModuliResult) -> Anchor {
    let ours = c.results.iter().find(|r| r.result.code == "crossdem");
    let lin = as_anchor(linear, ours.map(|o| &o.result));
    let mut checks = Vec::new();
    for run in &c.results {
        let causes: Vec<String> = c
            .causes
            .iter()
            .filter(|m| m.run == run.label)
            .map(|m| m.id.clone())
            .collect();
        for stage in Stage::ALL {
            for m in ANCHORED {
                let crossdem = ours.filter(|o| o.label != run.label).map(|o| &o.result);
                checks.push(judge(
                    (&run.label, &run.result),
                    (stage, m),
                    &lin,
                    crossdem,
                    &causes,
                ));
            }
        }
    }
    let verdict = checks
        .iter()
        .map(|k| k.verdict)
        .filter(|v| *v != Verdict::NotAvailable)
        .max()
        .unwrap_or(Verdict::Pass);
    Anchor {
        source: format!(
            "crossdem's exact linear response (--relax exact), residual {:.1e}",
            linear
                .tests
                .uniaxial
                .as_ref()
                .map(|t| t.residual)
                .unwrap_or(f64::NAN)
        ),
        verdict,
        checks,
    }
}

/// One modulus of one run against the linear limit.
fn judge(
    (label, r): (&str, &ModuliResult),
    (stage, m): (Stage, Modulus),
    lin: &ModuliResult,
    crossdem: Option<&ModuliResult>,
    causes: &[String],
) -> AnchorCheck {
    let value = m.value(stage.moduli(r));
    let linear = m.value(stage.moduli(lin));
    let diff = match (value, linear) {
        (Some(v), Some(l)) if l != 0.0 => Some((v - l) / l),
        _ => None,
    };
    let tol = with_imbalance(tolerance(&Quantity::Modulus(stage, m), r, lin), lin);
    let verdict = match diff {
        Some(d) => Verdict::judge(d, tol.rel),
        None => Verdict::NotAvailable,
    };
    let tests = m.tests();
    let key = match stage {
        Stage::Affine => KEY_LINEARITY_AFFINE,
        Stage::Relaxed => KEY_LINEARITY_RELAXED,
    };
    let of = |res: &ModuliResult, f: &dyn Fn(&TestResult) -> Option<f64>| -> Option<f64> {
        let present: Vec<&TestResult> = tests.iter().filter_map(|t| t.get(&res.tests)).collect();
        if present.is_empty() {
            return None;
        }
        present.into_iter().map(f).sum::<Option<f64>>()
    };
    let linearity = of(r, &|t| crate::tolerance::test_extra(t, key));
    let events = |res: &ModuliResult| of(res, &|t| contact_events(t).map(|n| n as f64));
    let (contact_events, events_from) = match (stage, events(r), crossdem.and_then(events)) {
        (Stage::Affine, ..) => (Some(0), "none: the affine step moves no grain".to_string()),
        (_, Some(n), _) => (Some(n as u64), format!("{label}'s own count")),
        (_, None, Some(n)) => (
            Some(n as u64),
            "crossdem's count at the same strain".to_string(),
        ),
        _ => (None, "not counted".to_string()),
    };
    let relax = match stage {
        Stage::Affine => 0.0,
        Stage::Relaxed => relaxation_share(r, lin, tests[0], m),
    };
    let law = match (
        crossdem.and_then(|o| m.value(stage.moduli(o))),
        value,
        linear,
    ) {
        (Some(o), Some(v), Some(l)) if l != 0.0 => Some((v - o) / l),
        _ => None,
    };
    AnchorCheck {
        run: label.to_string(),
        quantity: format!("{}.{}", stage.key(), m.key()),
        value,
        linear,
        diff,
        tolerance: tol,
        verdict,
        split: Split {
            linearity,
            contact_events,
            events_from,
            relaxation: relax,
            law,
            law_causes: if crossdem.is_some() {
                causes.to_vec()
            } else {
                Vec::new()
            },
        },
    }
}

/// Key of the reference state's force-imbalance ratio in a crossdem result.
pub const KEY_IMBALANCE: &str = "imbalance";

/// The tolerance against the linear limit, plus the reference state's force-imbalance ratio: the
/// linear response is that of a state at rest, and a state whose net forces are a fraction I of
/// the mean contact force is at rest only to that fraction, so its linear moduli are known to
/// about I (relative).
fn with_imbalance(t: Tolerance, lin: &ModuliResult) -> Tolerance {
    let imb = lin
        .extra
        .get(KEY_IMBALANCE)
        .and_then(|v| v.as_f64())
        .filter(|v| v.is_finite() && *v > 0.0)
        .unwrap_or(0.0);
    Tolerance {
        rel: t.rel + imb,
        reason: format!(
            "{} + reference-state imbalance {imb:.1e} (the linear limit is that of a state at \
             rest)",
            t.reason
        ),
    }
}

/// The relaxation's share of a relaxed modulus' distance, as the tolerances estimate it.
fn relaxation_share(r: &ModuliResult, lin: &ModuliResult, t: TestName, m: Modulus) -> f64 {
    let unrelaxed = match (m.value(&r.moduli.affine), m.value(&r.moduli.relaxed)) {
        (Some(a), Some(b)) if b != 0.0 => Some((a - b).abs() / b.abs()),
        _ => None,
    };
    relaxation(r, lin, t, unrelaxed).0
}

/// A relative number as a percentage with two decimals, or in e notation below 1e-4.
pub fn percent(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-4 {
        format!("{x:+.1e}")
    } else {
        format!("{:+.2} %", 100.0 * x)
    }
}

/// The split of one check as a short phrase.
fn split_text(s: &Split) -> String {
    let mut parts = Vec::new();
    if let Some(l) = s.linearity {
        parts.push(format!("linearity {l:.1e}"));
    }
    match s.contact_events {
        Some(n) if n > 0 => parts.push(format!("{n} contact events ({})", s.events_from)),
        _ => {}
    }
    if s.relaxation > 0.0 {
        parts.push(format!("relaxation {:.1e}", s.relaxation));
    }
    if let Some(l) = s.law {
        let causes = if s.law_causes.is_empty() {
            String::new()
        } else {
            format!(" [{}]", s.law_causes.join(", "))
        };
        parts.push(format!("law/code {}{causes}", percent(l)));
    }
    parts.join("; ")
}

/// One row per check: run, quantity, value, linear value, rel diff, tolerance, verdict, causes.
fn rows(a: &Anchor) -> Vec<[String; 8]> {
    let num = |v: Option<f64>| v.map(|v| format!("{v:.6e}")).unwrap_or("-".into());
    a.checks
        .iter()
        .map(|k| {
            [
                k.run.clone(),
                k.quantity.clone(),
                num(k.value),
                num(k.linear),
                k.diff.map(|d| format!("{d:+.2e}")).unwrap_or("-".into()),
                if k.verdict == Verdict::NotAvailable {
                    "-".into()
                } else {
                    format!("{:.1e}", k.tolerance.rel)
                },
                k.verdict.label().to_string(),
                if k.verdict == Verdict::NotAvailable {
                    "not measured by this code".into()
                } else {
                    split_text(&k.split)
                },
            ]
        })
        .collect()
}

/// Header of the anchor tables.
const HEADER: [&str; 8] = [
    "run",
    "modulus",
    "value",
    "linear",
    "rel diff",
    "tol",
    "verdict",
    "finite strain; relaxation; law/code",
];

/// The anchor as a terminal table.
pub fn terminal(a: &Anchor) -> String {
    let mut out = format!("\n== against the linear limit: {}\n", a.source);
    let all: Vec<[String; 8]> = std::iter::once(HEADER.map(String::from))
        .chain(rows(a))
        .collect();
    let w: Vec<usize> = (0..7)
        .map(|i| all.iter().map(|r| r[i].len()).max().unwrap_or(0))
        .collect();
    for r in &all {
        let mut line = String::new();
        for i in 0..7 {
            line.push_str(&format!("{:<w$}  ", r[i], w = w[i]));
        }
        line.push_str(&r[7]);
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// The anchor as a Markdown section.
pub fn markdown(a: &Anchor) -> String {
    let mut out = format!(
        "## Against the linear limit\n\nThe linear limit is {}. Each modulus' distance from it is \
         split into finite strain (linearity error, contact events), relaxation (the residual's \
         estimated share) and law/code (the code's difference from crossdem at the same strain, \
         with the catalogue causes that matched it); the tolerance is derived in \
         docs/tolerances.md.\n\n",
        a.source
    );
    out.push_str(&format!("| {} |\n", HEADER.join(" | ")));
    out.push_str(&format!("|{}\n", "---|".repeat(HEADER.len())));
    for r in rows(a) {
        out.push_str(&format!("| {} |\n", r.join(" | ").replace('\n', " ")));
    }
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic;

    fn initial(r: &ModuliResult) -> Option<f64> {
        crate::tolerance::test_extra(r.tests.biaxial.as_ref().unwrap(), KEY_INITIAL_IMBALANCE)
    }

    #[test]
    fn the_anchor_takes_the_affine_states_imbalance_from_crossdem_scaled_by_the_strain() {
        let mut linear = synthetic::base();
        for t in [
            &mut linear.tests.uniaxial,
            &mut linear.tests.pure_shear,
            &mut linear.tests.biaxial,
        ] {
            t.as_mut().unwrap().extra.remove(KEY_INITIAL_IMBALANCE);
        }
        let mut ours = synthetic::base();
        assert_eq!(initial(&as_anchor(&linear, None)), None);
        assert_eq!(
            initial(&as_anchor(&linear, Some(&ours))),
            Some(synthetic::IMBALANCE)
        );
        ours.strain *= 2.0;
        let half = initial(&as_anchor(&linear, Some(&ours))).unwrap();
        assert!((half - 0.5 * synthetic::IMBALANCE).abs() < 1e-15);
        // a linear result that reports its own keeps it
        let own = synthetic::base();
        assert_eq!(
            initial(&as_anchor(&own, Some(&ours))),
            Some(synthetic::IMBALANCE)
        );
        assert_eq!(
            crate::tolerance::test_extra(
                as_anchor(&own, Some(&ours)).tests.biaxial.as_ref().unwrap(),
                KEY_LINEARITY_RELAXED
            ),
            Some(0.0)
        );
    }
}
