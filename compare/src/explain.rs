//! The teaching page of `crossdem compare --explain`: for each code compared, how it realises each
//! part of the paper's model (from `compare/models.toml`), with the size of each difference
//! measured on this packing.

use crate::check::{Check, Comparison, Verdict};
use crate::quantity::{glob_match, Group};
use crate::report::{fmt_diff, fmt_packing, fmt_value};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::OnceLock;

/// The model descriptions' text, compiled in.
pub const MODELS_TOML: &str = include_str!("../models.toml");

/// One part of the paper's model and how each code realises it.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part {
    /// Stable id.
    pub id: String,
    /// Title.
    pub title: String,
    /// What the paper does.
    pub paper: String,
    /// Globs of the check ids that show how much this part matters.
    pub measured_by: Vec<String>,
    /// Per code, how it realises this part.
    pub codes: BTreeMap<String, String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Models {
    part: Vec<Part>,
}

/// The model parts compiled in from `compare/models.toml`.
pub fn parts() -> &'static [Part] {
    static PARTS: OnceLock<Vec<Part>> = OnceLock::new();
    PARTS.get_or_init(|| {
        toml::from_str::<Models>(MODELS_TOML)
            .expect("compare/models.toml is valid (tested)")
            .part
    })
}

/// The check with the largest |relative difference| among a run's checks matching `globs`
/// (consistency checks and checks that could not be made left out).
fn largest<'a>(checks: &[&'a Check], globs: &[String]) -> Option<&'a Check> {
    checks
        .iter()
        .copied()
        .filter(|c| c.group != Group::Consistency && c.verdict != Verdict::NotAvailable)
        .filter(|c| globs.iter().any(|g| glob_match(g, &c.quantity)))
        .max_by(|a, b| {
            let d = |c: &Check| c.diff.map(f64::abs).unwrap_or(0.0);
            d(a).total_cmp(&d(b))
        })
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// Quantities in the summary table of measured differences.
const SUMMARY: [&str; 16] = [
    "contacts",
    "phi",
    "pressure",
    "affine.M",
    "affine.K",
    "affine.mu_pure_shear",
    "affine.mu_biaxial",
    "affine.K/mu_pure_shear",
    "affine.K/mu_biaxial",
    "relaxed.M",
    "relaxed.K",
    "relaxed.mu_pure_shear",
    "relaxed.mu_biaxial",
    "relaxed.K/mu_pure_shear",
    "relaxed.K/mu_biaxial",
    "z_no_rattlers",
];

/// The page's table of the summary quantities: the reference's value and each code's value,
/// relative difference and verdict.
fn differences_table(c: &Comparison) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "\n## Measured differences on this packing\n");
    let others: Vec<&str> = c.runs.iter().skip(1).map(|r| r.label.as_str()).collect();
    let _ = write!(out, "| quantity | {} (reference) |", c.reference);
    for o in &others {
        let _ = write!(out, " {o} |");
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "|---|---|{}", "---|".repeat(others.len()));
    for q in SUMMARY {
        let refv = c
            .checks
            .iter()
            .find(|k| k.run != c.reference && k.quantity == q)
            .and_then(|k| k.reference);
        let _ = write!(out, "| `{q}` | {} |", fmt_value(refv));
        for o in &others {
            let k = c.checks_of(o).find(|k| k.quantity == q);
            let text = match k {
                Some(k) if k.verdict == Verdict::NotAvailable => "not available".to_string(),
                Some(k) => format!(
                    "{} ({}, {})",
                    fmt_value(k.value),
                    fmt_diff(k.diff),
                    k.verdict.label()
                ),
                None => "-".into(),
            };
            let _ = write!(out, " {text} |");
        }
        let _ = writeln!(out);
    }
    out
}

/// The teaching page (Markdown).
pub fn teaching_page(c: &Comparison) -> String {
    let mut out = String::new();
    let reference = c.result(&c.reference);
    let _ = writeln!(
        out,
        "# How each code realises the model of Makse et al. (PRL 1999)\n\n\
         Every code below ran the same packing with the same law; the paper's model is split into \
         its parts, and for each code the page says how the code realises that part and how large \
         the difference to the reference (`{}`) is on this packing: the largest |relative \
         difference| among the quantities that part acts on. SI units, compression positive.\n",
        c.reference
    );
    if let Some(r) = reference {
        let _ = writeln!(
            out,
            "Packing: `{}`, {}, pressure = {} Pa, alpha = {}, friction = {}, strain = {:e}.\n",
            r.packing,
            fmt_packing(r),
            fmt_value(Some(r.pressure)),
            r.alpha,
            r.friction,
            r.strain
        );
    }
    let _ = writeln!(out, "## The paper's model\n");
    for p in parts() {
        let _ = writeln!(out, "- **{}**: {}", p.title, p.paper);
    }
    out += &differences_table(c);
    for run in &c.runs {
        let Some(r) = c.result(&run.label) else {
            continue;
        };
        let code = r.code.to_lowercase();
        let _ = writeln!(out, "\n## {} ({} {})\n", run.label, r.code, r.code_version);
        if !r.extra.is_empty() {
            let settings: Vec<String> = r.extra.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            let _ = writeln!(out, "Reported settings: {}.\n", settings.join(", "));
        }
        for (k, v) in &r.unavailable {
            let _ = writeln!(
                out,
                "Not available: `{k}`: {}.\n",
                v.as_str().unwrap_or(&v.to_string())
            );
        }
        let checks: Vec<&Check> = c.checks_of(&run.label).collect();
        let _ = writeln!(
            out,
            "| part | how {} does it | difference to {} |",
            r.code, c.reference
        );
        let _ = writeln!(out, "|---|---|---|");
        for p in parts() {
            let how = p.codes.get(&code).map(String::as_str).unwrap_or(
                "no description of this code in compare/models.toml; see its input and the values",
            );
            let measured = if run.label == c.reference {
                "reference".to_string()
            } else {
                match largest(&checks, &p.measured_by) {
                    Some(k) if k.diff == Some(0.0) => "0: exact agreement".to_string(),
                    Some(k) => format!(
                        "{:.1e} (largest on `{}`, tolerance {:.1e}: {})",
                        k.diff.map(f64::abs).unwrap_or(0.0),
                        k.quantity,
                        k.tolerance.rel,
                        k.verdict.label()
                    ),
                    None => "not measurable (quantities not available)".into(),
                }
            };
            let _ = writeln!(out, "| {} | {} | {} |", p.title, cell(how), cell(&measured));
        }
        let causes: Vec<String> = c
            .causes
            .iter()
            .filter(|m| m.run == run.label)
            .map(|m| format!("{} (`{}`)", m.title, m.id))
            .collect();
        if !causes.is_empty() {
            let _ = writeln!(
                out,
                "\nLikely causes of its deviations (see report.md): {}.",
                causes.join("; ")
            );
        }
    }
    out + &not_run_section(c)
}

/// The codes that stopped without a result, each with its cause and the evidence
/// ([`Comparison::with_failed_run`]).
fn not_run_section(c: &Comparison) -> String {
    let mut out = String::new();
    for run in c.runs.iter().filter(|r| c.result(&r.label).is_none()) {
        let _ = writeln!(out, "\n## {} (stopped without a result)\n", run.label);
        for m in c.causes.iter().filter(|m| m.run == run.label) {
            let evidence = c
                .checks_of(&run.label)
                .find_map(|k| k.note.clone())
                .unwrap_or_default();
            let _ = writeln!(out, "Likely cause: {} (`{}`): {evidence}.", m.title, m.id);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalogue::CODES;
    use crate::check::{all_ids, compare, Run};
    use crate::synthetic::{as_code, base, plant};

    #[test]
    fn every_part_describes_every_code_and_measures_real_quantities() {
        let ids = all_ids();
        assert_eq!(parts().len(), 6);
        for p in parts() {
            for code in CODES {
                assert!(p.codes.contains_key(code), "{} lacks {code}", p.id);
            }
            for g in &p.measured_by {
                assert!(
                    ids.iter().any(|id| glob_match(g, id)),
                    "{g} matches nothing"
                );
            }
        }
    }

    #[test]
    fn the_page_gives_each_code_its_parts_and_measured_sizes() {
        let mut y = as_code("yade");
        plant(
            &mut y,
            crate::quantity::TestName::Biaxial,
            crate::quantity::Stage::Affine,
            |d| {
                d[0][0] *= 1.0 + 4e-4;
                d[1][1] *= 1.0 + 4e-4;
            },
        );
        let mut other = as_code("mycode");
        other.code_version = "9".into();
        let run = |l: &str, r| Run {
            label: l.into(),
            result: r,
        };
        let c = compare(
            run("crossdem", base()),
            vec![run("yade", y), run("mine", other)],
        );
        let page = teaching_page(&c);
        assert!(page.contains("## yade (yade 0.1.0)"));
        assert!(page.contains("avoidGranularRatcheting"));
        assert!(
            page.contains("4.0e-4 (largest on `affine.mu_biaxial`"),
            "{page}"
        );
        assert!(page.contains("no description of this code"));
        assert!(page.contains("| `affine.mu_biaxial` |"));
        assert!(page.contains("relax_method = \"fire\""));
    }
}
