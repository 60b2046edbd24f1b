//! The catalogue of likely causes (`compare/catalogue.toml`, compiled in): each cause has a
//! signature, the pattern of deviations it produces, and the matcher picks the causes whose
//! signature fits what a comparison observed.
//!
//! A signature (`when`) is a list of alternatives; an alternative fits when all its conditions
//! hold. A condition either selects checks by id globs (`q`, `*` = any characters) and tests each
//! selected, available check with its predicates (all of them must hold, for every selected check
//! or, with `any = true`, for at least one), or reads a number from the tests of the runs
//! (`test_key`, `at_least`, `of`). Predicates: `ratio` (value / reference), `rel` (signed
//! relative difference), `abs_rel`, `delta` (value - reference), `value`, `over_tol`
//! (|diff| / tolerance), `per_contact` (|diff| x the reference's contact count), `verdict`
//! (`pass` or `deviates`), and `common_ratio` with `spread` (all selected ratios within `spread`
//! of each other, their mean in the range). Ranges are `[lo, hi]`, inclusive; `inf` is allowed.

use crate::check::{all_ids, Check, Verdict};
use crate::quantity::{glob_match, TestName};
use crate::schema::ModuliResult;
use crate::tolerance::test_extra;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// The codes every cause must say how to fix.
pub const CODES: [&str; 4] = ["crossdem", "lammps", "liggghts", "yade"];

/// The catalogue's text, compiled in.
pub const CATALOGUE_TOML: &str = include_str!("../catalogue.toml");

/// All causes, in the order they are tried and reported.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Catalogue {
    /// The causes.
    pub cause: Vec<Cause>,
}

/// One likely cause of a disagreement.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cause {
    /// Stable id (kebab case).
    pub id: String,
    /// One-line title.
    pub title: String,
    /// Only for runs of these codes (empty: any code).
    #[serde(default)]
    pub codes: Vec<String>,
    /// The signature: alternatives, each a list of conditions that must all hold.
    pub when: Vec<Vec<Condition>>,
    /// Globs of the quantities this cause accounts for when it fits.
    pub explains: Vec<String>,
    /// What happens, for a student.
    pub explanation: String,
    /// How to fix it, per code.
    pub fix: BTreeMap<String, String>,
}

/// One or several id globs.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(untagged)]
pub enum Globs {
    /// No selection (a run-level condition).
    #[default]
    None,
    /// One glob.
    One(String),
    /// Several globs.
    Many(Vec<String>),
}

impl Globs {
    /// The globs as a list.
    pub fn list(&self) -> Vec<&str> {
        match self {
            Globs::None => Vec::new(),
            Globs::One(s) => vec![s.as_str()],
            Globs::Many(v) => v.iter().map(String::as_str).collect(),
        }
    }

    fn matches(&self, id: &str) -> bool {
        self.list().iter().any(|g| glob_match(g, id))
    }
}

/// What a `verdict` predicate asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Expect {
    /// The check passed.
    Pass,
    /// The check is marginal or failed.
    Deviates,
}

/// Whose tests a run-level condition reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Whose {
    /// The run judged or the reference (the larger value).
    #[default]
    Either,
    /// The run judged.
    Run,
    /// The reference.
    Reference,
}

/// An inclusive range `[lo, hi]`.
pub type Range = [f64; 2];

/// One condition of a signature.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Condition {
    /// Globs of the check ids tested.
    #[serde(default)]
    pub q: Globs,
    /// At least one selected check must satisfy the predicates (default: every one).
    #[serde(default)]
    pub any: bool,
    /// value / reference in range.
    pub ratio: Option<Range>,
    /// Signed relative difference in range.
    pub rel: Option<Range>,
    /// |relative difference| in range.
    pub abs_rel: Option<Range>,
    /// value - reference in range.
    pub delta: Option<Range>,
    /// The run's value in range.
    pub value: Option<Range>,
    /// |relative difference| / tolerance in range.
    pub over_tol: Option<Range>,
    /// |relative difference| x the reference's contact count in range.
    pub per_contact: Option<Range>,
    /// The check's verdict.
    pub verdict: Option<Expect>,
    /// All selected ratios agree within `spread` and their mean lies in this range.
    pub common_ratio: Option<Range>,
    /// Largest (max - min) / |mean| of the ratios for `common_ratio`.
    pub spread: Option<f64>,
    /// A per-test number: `residual`, `relax_steps` or a key of the tests' `extra` maps.
    pub test_key: Option<String>,
    /// The largest value of `test_key` over the tests must be at least this.
    pub at_least: Option<f64>,
    /// Whose tests `test_key` reads.
    #[serde(default)]
    pub of: Whose,
}

/// What the matcher looks at: the two results and the run's checks.
pub struct Evidence<'a> {
    /// The run judged.
    pub run: &'a ModuliResult,
    /// The reference.
    pub reference: &'a ModuliResult,
    /// The run's checks.
    pub checks: &'a [Check],
}

fn in_range(x: f64, r: &Range) -> bool {
    x >= r[0] && x <= r[1]
}

impl Condition {
    fn predicates(&self) -> usize {
        [
            self.ratio,
            self.rel,
            self.abs_rel,
            self.delta,
            self.value,
            self.over_tol,
            self.per_contact,
            self.common_ratio,
        ]
        .iter()
        .filter(|p| p.is_some())
        .count()
            + usize::from(self.verdict.is_some())
    }

    fn holds_for(&self, c: &Check, ev: &Evidence) -> bool {
        let ratio = match (c.value, c.reference) {
            (Some(v), Some(r)) if r != 0.0 => Some(v / r),
            _ => None,
        };
        let delta = match (c.value, c.reference) {
            (Some(v), Some(r)) => Some(v - r),
            _ => None,
        };
        let d = c.diff.unwrap_or(f64::NAN);
        let over_tol = if c.tolerance.rel > 0.0 {
            d.abs() / c.tolerance.rel
        } else if d == 0.0 {
            0.0
        } else {
            f64::INFINITY
        };
        let test = |range: &Option<Range>, x: Option<f64>| match range {
            None => true,
            Some(r) => x.is_some_and(|x| in_range(x, r)),
        };
        test(&self.ratio, ratio)
            && test(&self.rel, Some(d))
            && test(&self.abs_rel, Some(d.abs()))
            && test(&self.delta, delta)
            && test(&self.value, c.value)
            && test(&self.over_tol, Some(over_tol))
            && test(
                &self.per_contact,
                Some(d.abs() * ev.reference.contacts as f64),
            )
            && match self.verdict {
                None => true,
                Some(Expect::Pass) => c.verdict == Verdict::Pass,
                Some(Expect::Deviates) => c.verdict.deviates(),
            }
    }

    fn holds(&self, ev: &Evidence) -> bool {
        if let Some(key) = &self.test_key {
            let at_least = self.at_least.unwrap_or(f64::INFINITY);
            let whose: Vec<&ModuliResult> = match self.of {
                Whose::Either => vec![ev.run, ev.reference],
                Whose::Run => vec![ev.run],
                Whose::Reference => vec![ev.reference],
            };
            return whose.iter().any(|r| largest_test_value(r, key) >= at_least);
        }
        let selected: Vec<&Check> = ev
            .checks
            .iter()
            .filter(|c| c.verdict != Verdict::NotAvailable && self.q.matches(&c.quantity))
            .collect();
        if selected.is_empty() {
            return false;
        }
        if let Some(range) = &self.common_ratio {
            let ratios: Option<Vec<f64>> = selected
                .iter()
                .map(|c| match (c.value, c.reference) {
                    (Some(v), Some(r)) if r != 0.0 => Some(v / r),
                    _ => None,
                })
                .collect();
            let Some(ratios) = ratios else {
                return false;
            };
            let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
            let lo = ratios.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = ratios.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let spread = self.spread.unwrap_or(0.0);
            if !(in_range(mean, range) && (hi - lo) <= spread * mean.abs()) {
                return false;
            }
        }
        if self.any {
            selected.iter().any(|c| self.holds_for(c, ev))
        } else {
            selected.iter().all(|c| self.holds_for(c, ev))
        }
    }
}

/// The largest value of a per-test number over a result's tests (-inf when none has it).
fn largest_test_value(r: &ModuliResult, key: &str) -> f64 {
    TestName::ALL
        .iter()
        .filter_map(|t| t.get(&r.tests))
        .filter_map(|t| match key {
            "residual" => Some(t.residual),
            "relax_steps" => Some(t.relax_steps as f64),
            _ => test_extra(t, key),
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

impl Cause {
    /// Does this cause account for a deviation of quantity `id`?
    pub fn explains_quantity(&self, id: &str) -> bool {
        self.explains.iter().any(|g| glob_match(g, id))
    }

    /// Does the signature fit the evidence (and the run's code, when the cause is code-specific)?
    pub fn fits(&self, ev: &Evidence) -> bool {
        (self.codes.is_empty() || self.codes.contains(&ev.run.code))
            && self
                .when
                .iter()
                .any(|alt| alt.iter().all(|cond| cond.holds(ev)))
    }
}

impl Catalogue {
    /// Parse and validate a catalogue.
    pub fn parse(text: &str) -> Result<Catalogue, String> {
        let c: Catalogue = toml::from_str(text).map_err(|e| e.to_string())?;
        c.validate()?;
        Ok(c)
    }

    /// The catalogue compiled in from `compare/catalogue.toml`.
    pub fn builtin() -> &'static Catalogue {
        static CAT: OnceLock<Catalogue> = OnceLock::new();
        CAT.get_or_init(|| {
            Catalogue::parse(CATALOGUE_TOML).expect("compare/catalogue.toml is valid (tested)")
        })
    }

    /// A cause by id.
    pub fn get(&self, id: &str) -> Option<&Cause> {
        self.cause.iter().find(|c| c.id == id)
    }

    /// The causes whose signature fits, in catalogue order.
    pub fn matches(&self, ev: &Evidence) -> Vec<&Cause> {
        self.cause.iter().filter(|c| c.fits(ev)).collect()
    }

    /// Check that ids are unique, every glob names a real check, every condition is well formed
    /// and every cause says how to fix it in each code of [`CODES`].
    fn validate(&self) -> Result<(), String> {
        let ids = all_ids();
        let known = |g: &str| ids.iter().any(|id| glob_match(g, id));
        for (k, c) in self.cause.iter().enumerate() {
            let at = format!("cause {:?}", c.id);
            if self.cause[..k].iter().any(|o| o.id == c.id) {
                return Err(format!("{at}: duplicate id"));
            }
            if c.when.is_empty() || c.when.iter().any(|alt| alt.is_empty()) {
                return Err(format!("{at}: empty signature or alternative"));
            }
            for g in &c.explains {
                if !known(g) {
                    return Err(format!("{at}: `explains` glob {g:?} matches no check"));
                }
            }
            for code in CODES {
                if !c.fix.contains_key(code) {
                    return Err(format!("{at}: no fix for {code}"));
                }
            }
            for cond in c.when.iter().flatten() {
                let globs = cond.q.list();
                match (&cond.test_key, globs.is_empty()) {
                    (Some(_), true) => {
                        if cond.at_least.is_none() || cond.predicates() > 0 {
                            return Err(format!("{at}: `test_key` needs `at_least` only"));
                        }
                    }
                    (None, false) => {
                        if cond.predicates() == 0 {
                            return Err(format!("{at}: condition on {globs:?} has no predicate"));
                        }
                        if cond.spread.is_some() != cond.common_ratio.is_some() {
                            return Err(format!("{at}: `spread` goes with `common_ratio`"));
                        }
                        if let Some(g) = globs.iter().find(|g| !known(g)) {
                            return Err(format!("{at}: glob {g:?} matches no check"));
                        }
                    }
                    _ => {
                        return Err(format!(
                            "{at}: a condition needs exactly one of q, test_key"
                        ))
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_catalogue_is_valid_and_covers_the_issue() {
        let c = Catalogue::parse(CATALOGUE_TOML).unwrap();
        for id in [
            "tangential-not-loaded",
            "unsymmetrised-stress",
            "tension-positive",
            "yade-granular-ratcheting",
            "liggghts-total-displacement-spring",
            "lever-arm",
            "relaxation-not-converged",
            "contacts-changed-during-test",
            "wrong-material-constant",
            "missing-contact",
        ] {
            assert!(c.get(id).is_some(), "{id} missing");
        }
        for cause in &c.cause {
            assert!(
                cause.explanation.len() > 80,
                "{} explanation too short",
                cause.id
            );
        }
    }

    #[test]
    fn malformed_catalogues_are_refused() {
        let ok = r#"
[[cause]]
id = "a"
title = "A"
when = [[{ q = "pressure", verdict = "deviates" }]]
explains = ["pressure"]
explanation = "x"
fix = { crossdem = "x", lammps = "x", liggghts = "x", yade = "x" }
"#;
        assert!(Catalogue::parse(ok).is_ok());
        let typo = ok.replace("q = \"pressure\"", "q = \"presure\"");
        assert!(Catalogue::parse(&typo)
            .unwrap_err()
            .contains("matches no check"));
        let no_pred = ok.replace(", verdict = \"deviates\"", "");
        assert!(Catalogue::parse(&no_pred)
            .unwrap_err()
            .contains("no predicate"));
        let no_fix = ok.replace("yade = \"x\"", "other = \"x\"");
        assert!(Catalogue::parse(&no_fix)
            .unwrap_err()
            .contains("no fix for yade"));
        let unknown = ok.replace("verdict =", "verdikt =");
        assert!(Catalogue::parse(&unknown).is_err());
        let dup = format!("{ok}{ok}");
        assert!(Catalogue::parse(&dup).unwrap_err().contains("duplicate"));
    }
}
