//! Reports of a comparison: a terminal table, Markdown, CSV and the JSON verdict, and
//! [`write_reports`], which writes them with the plots (and optionally the teaching page) to a
//! folder.

use crate::catalogue::Catalogue;
use crate::check::{Check, Comparison, Verdict};
use crate::quantity::Group;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A line of a collapsed table: one check, or the worst component of a tensor.
pub struct Row<'a> {
    /// What the row shows: the check id, or `<tensor>.* (worst xy)`.
    pub name: String,
    /// The check shown (the worst one of a tensor).
    pub check: &'a Check,
    /// Number of components behind a tensor row that deviate.
    pub deviating: usize,
}

/// How bad a check is, for picking the worst component: verdict first, then |diff| / tol.
fn badness(c: &Check) -> (Verdict, f64) {
    let d = c.diff.map(f64::abs).unwrap_or(0.0);
    let r = if c.tolerance.rel > 0.0 {
        d / c.tolerance.rel
    } else if d > 0.0 {
        f64::INFINITY
    } else {
        0.0
    };
    (c.verdict, r)
}

/// Collapse the components of each tensor (stress, each test's stress changes) into the row of its
/// worst component; other checks are one row each.
pub fn collapse<'a>(checks: &[&'a Check]) -> Vec<Row<'a>> {
    let mut rows: Vec<Row> = Vec::new();
    let mut k = 0;
    while k < checks.len() {
        let c = checks[k];
        if !matches!(c.group, Group::Stress | Group::Dstress) {
            rows.push(Row {
                name: c.quantity.clone(),
                check: c,
                deviating: usize::from(c.verdict.deviates()),
            });
            k += 1;
            continue;
        }
        let prefix = tensor_prefix(&c.quantity);
        let mut end = k;
        while end < checks.len() && tensor_prefix(&checks[end].quantity) == prefix {
            end += 1;
        }
        let group = &checks[k..end];
        let worst = group
            .iter()
            .copied()
            .max_by(|a, b| {
                // Ties (all exact, say) go to the largest |reference| component.
                let size = |c: &Check| c.reference.map(f64::abs).unwrap_or(0.0);
                let (va, ra) = badness(a);
                let (vb, rb) = badness(b);
                va.cmp(&vb)
                    .then(ra.total_cmp(&rb))
                    .then(size(a).total_cmp(&size(b)))
            })
            .unwrap_or(c);
        let comp = worst.quantity.rsplit('.').next().unwrap_or("");
        rows.push(Row {
            name: format!("{prefix}.* (worst {comp})"),
            check: worst,
            deviating: group.iter().filter(|c| c.verdict.deviates()).count(),
        });
        k = end;
    }
    rows
}

fn tensor_prefix(id: &str) -> &str {
    id.rsplit_once('.').map(|(p, _)| p).unwrap_or(id)
}

/// A value for a table: integers as integers, others with 6 significant digits; `-` when absent.
pub fn fmt_value(v: Option<f64>) -> String {
    match v {
        None => "-".into(),
        Some(v) if v == v.trunc() && v.abs() < 1e7 => format!("{v:.0}"),
        Some(v) if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e7) => format!("{v:.6e}"),
        Some(v) => format!("{v:.6}"),
    }
}

/// A result's packing in words: `N grains, M contacts, Z = z, phi = phi`.
pub fn fmt_packing(r: &crate::ModuliResult) -> String {
    format!(
        "{} grains, {} contacts, Z = {:.4}, phi = {:.4}",
        r.n, r.contacts, r.z, r.phi
    )
}

/// A relative difference for a table: `0` when exact, else signed with 3 digits; `-` when absent.
pub fn fmt_diff(v: Option<f64>) -> String {
    match v {
        None => "-".into(),
        Some(0.0) => "0".into(),
        Some(d) => format!("{d:+.2e}"),
    }
}

pub(crate) fn fmt_tol(c: &Check) -> String {
    let t = c.tolerance.rel;
    if c.verdict == Verdict::NotAvailable {
        "-".into()
    } else if t == 0.0 {
        "0 (exact)".into()
    } else {
        format!("{t:.1e}")
    }
}

pub(crate) fn cause_or_note(c: &Check) -> String {
    if let Some(n) = &c.note {
        n.clone()
    } else if c.verdict.deviates() && c.causes.is_empty() {
        "unexplained".into()
    } else {
        c.causes.join(", ")
    }
}

fn heading(c: &Comparison, label: &str) -> String {
    let s = c.runs.iter().find(|r| r.label == label);
    match s {
        Some(s) => format!(
            "{} ({} {}){}: {} ({} pass, {} marginal, {} fail, {} not available)",
            s.label,
            s.code,
            s.code_version,
            if s.label == c.reference {
                ", the reference, checked against itself".to_string()
            } else {
                format!(" against {}", c.reference)
            },
            s.verdict.label(),
            s.passed,
            s.marginal,
            s.failed,
            s.not_available
        ),
        None => label.to_string(),
    }
}

/// The terminal table: per run, every quantity with tensors collapsed to their worst component,
/// consistency checks only when they deviate, then the likely causes.
pub fn terminal_table(c: &Comparison) -> String {
    let mut out = String::new();
    match &c.anchor {
        Some(a) => {
            let _ = writeln!(out, "crossdem compare: {}", crate::verdict::summary_line(c));
            out.push_str(&crate::anchor::terminal(a));
        }
        None => {
            let _ = writeln!(out, "crossdem compare: {}", c.verdict.label());
        }
    }
    for run in &c.runs {
        let checks: Vec<&Check> = c.checks_of(&run.label).collect();
        let _ = writeln!(out, "\n== {}", heading(c, &run.label));
        let (cons, rest): (Vec<&Check>, Vec<&Check>) =
            checks.iter().partition(|k| k.group == Group::Consistency);
        let bad_cons: Vec<&Check> = cons
            .iter()
            .copied()
            .filter(|k| k.verdict.deviates())
            .collect();
        let _ = writeln!(
            out,
            "consistency: {}/{} pass",
            cons.len() - bad_cons.len(),
            cons.len()
        );
        let mut shown = bad_cons;
        shown.extend(rest);
        if shown.is_empty() {
            continue;
        }
        let rows = collapse(&shown);
        let w = rows.iter().map(|r| r.name.len()).max().unwrap_or(8).max(8);
        let _ = writeln!(
            out,
            "{:<w$}  {:>14}  {:>14}  {:>10}  {:>9}  {:<13}  cause",
            "quantity", "value", "reference", "rel diff", "tol", "verdict"
        );
        for r in &rows {
            let k = r.check;
            let _ = writeln!(
                out,
                "{:<w$}  {:>14}  {:>14}  {:>10}  {:>9}  {:<13}  {}",
                r.name,
                fmt_value(k.value),
                fmt_value(k.reference),
                fmt_diff(k.diff),
                fmt_tol(k),
                k.verdict.label(),
                cause_or_note(k)
            );
        }
    }
    let causes = causes_text(c, false);
    if !causes.is_empty() {
        let _ = write!(out, "\nLikely causes\n{causes}");
    }
    out
}

/// The matched causes, per run (Markdown when `md`).
fn causes_text(c: &Comparison, md: bool) -> String {
    let cat = Catalogue::builtin();
    let mut out = String::new();
    for m in &c.causes {
        let code = c.result(&m.run).map(|r| r.code.clone()).unwrap_or_default();
        if md {
            let _ = writeln!(out, "#### {}: {} (`{}`)\n", m.run, m.title, m.id);
            let _ = writeln!(out, "Explains: {}\n", m.quantities.join(", "));
        } else {
            let _ = writeln!(out, "- {}: [{}] {}", m.run, m.id, m.title);
        }
        if let Some(cause) = cat.get(&m.id) {
            if md {
                let _ = writeln!(out, "{}", cause.explanation.trim());
                let _ = writeln!(out);
                for (code, fix) in &cause.fix {
                    let _ = writeln!(out, "- fix in {code}: {fix}");
                }
                let _ = writeln!(out);
            } else if let Some(fix) = cause.fix.get(&code) {
                let _ = writeln!(out, "    fix in {code}: {fix}");
            }
        }
    }
    out
}

/// Markdown cell text: pipes escaped, newlines removed.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The Markdown report: summary, plots, per run every check with its tolerance and reason, the
/// likely causes with explanations and fixes.
pub fn markdown(c: &Comparison) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# crossdem compare report\n");
    if let Some(a) = &c.anchor {
        let _ = writeln!(out, "**{}**\n", crate::verdict::summary_line(c));
        out.push_str(&crate::anchor::markdown(a));
    }
    let _ = writeln!(
        out,
        "Verdict: **{}**. Reference: `{}`. Relative differences are (value - reference) / scale, \
         the scale being |reference| for a scalar and the largest |component| of the reference's \
         tensor for a tensor component. Pass: |diff| <= tol; marginal: <= 3 tol; fail otherwise. \
         Tolerances are derived as in docs/tolerances.md.\n",
        c.verdict.label(),
        c.reference
    );
    let _ = writeln!(
        out,
        "| run | code | version | verdict | pass | marginal | fail | not available |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    for r in &c.runs {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            cell(&r.label),
            cell(&r.code),
            cell(&r.code_version),
            r.verdict.label(),
            r.passed,
            r.marginal,
            r.failed,
            r.not_available
        );
    }
    let _ = writeln!(out, "\n## Plots\n\nEach as PNG and SVG in this folder.\n");
    let _ = writeln!(
        out,
        "![affine and relaxed moduli per code](affine_relaxed.svg)\n\n\
         ![relative differences per quantity](reldiff.svg)\n"
    );
    let na: Vec<&Check> = c
        .checks
        .iter()
        .filter(|k| k.verdict == Verdict::NotAvailable)
        .collect();
    if !na.is_empty() {
        let _ = writeln!(out, "## Not available\n");
        // One line per run and reason, naming every quantity it removes.
        let mut groups: Vec<(&str, &str, Vec<&str>)> = Vec::new();
        for k in na {
            let note = k.note.as_deref().unwrap_or("");
            match groups.iter_mut().find(|g| g.0 == k.run && g.1 == note) {
                Some(g) => g.2.push(&k.quantity),
                None => groups.push((&k.run, note, vec![&k.quantity])),
            }
        }
        for (run, note, ids) in groups {
            let _ = writeln!(out, "- {run}: {note} ({})", ids.join(", "));
        }
        let _ = writeln!(out);
    }
    let causes = causes_text(c, true);
    if !causes.is_empty() {
        let _ = writeln!(out, "## Likely causes\n\n{causes}");
    }
    for run in &c.runs {
        let _ = writeln!(out, "## {}\n", heading(c, &run.label));
        let _ = writeln!(
            out,
            "| quantity | value | reference | rel diff | tol | verdict | cause / note | tolerance reason |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
        for k in c.checks_of(&run.label) {
            let _ = writeln!(
                out,
                "| `{}` | {} | {} | {} | {} | {} | {} | {} |",
                k.quantity,
                fmt_value(k.value),
                fmt_value(k.reference),
                fmt_diff(k.diff),
                fmt_tol(k),
                k.verdict.label(),
                cell(&cause_or_note(k)),
                cell(&k.tolerance.reason)
            );
        }
        let _ = writeln!(out);
    }
    out
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_number(v: Option<f64>) -> String {
    v.map(|v| format!("{v:e}")).unwrap_or_default()
}

/// The CSV report: one line per check, numbers in full precision, empty where absent.
pub fn csv(c: &Comparison) -> String {
    let mut out = String::from(
        "run,code,quantity,group,value,reference,rel_diff,tol,verdict,causes,note,tolerance_reason\n",
    );
    for k in &c.checks {
        let group = serde_json::to_value(k.group)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        let fields = [
            csv_field(&k.run),
            csv_field(&k.code),
            csv_field(&k.quantity),
            group,
            csv_number(k.value),
            csv_number(k.reference),
            csv_number(k.diff),
            format!("{:e}", k.tolerance.rel),
            k.verdict.label().to_string(),
            csv_field(&k.causes.join(";")),
            csv_field(k.note.as_deref().unwrap_or("")),
            csv_field(&k.tolerance.reason),
        ];
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

/// Write report.md, report.csv, report.json, the plots (PNG and SVG) and, with `explain`,
/// explain.md to `dir` (created if needed). Returns the files written.
pub fn write_reports(c: &Comparison, dir: &Path, explain: bool) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut files = crate::plot::write_plots(c, dir)?;
    let mut write = |name: &str, text: String| -> std::io::Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, text)?;
        files.push(p);
        Ok(())
    };
    write("report.md", markdown(c))?;
    write("report.csv", csv(c))?;
    write("report.json", c.to_json())?;
    if explain {
        write("explain.md", crate::explain::teaching_page(c))?;
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{compare, Run};
    use crate::synthetic::{as_code, base};

    fn failing() -> Comparison {
        let mut r = as_code("lammps");
        r.contacts -= 1;
        r.tests.pure_shear = None;
        r.moduli = crate::schema::Moduli::from_tests_in(&r.tests, r.strain, r.dim());
        r.unavailable
            .insert("pure_shear".into(), "cannot shear, a test reason".into());
        compare(
            Run {
                label: "crossdem".into(),
                result: base(),
            },
            vec![Run {
                label: "lammps".into(),
                result: r,
            }],
        )
    }

    #[test]
    fn the_terminal_table_collapses_tensors_and_names_gaps_and_causes() {
        let c = failing();
        let t = terminal_table(&c);
        assert!(t.starts_with("crossdem compare: FAIL"));
        assert!(t.contains("uniaxial.affine.* (worst "), "{t}");
        assert!(!t.contains("uniaxial.affine.yz "));
        assert!(t.contains("not available in lammps: cannot shear, a test reason"));
        assert!(t.contains("contacts"));
        assert!(t.contains("missing-contact"));
        assert!(t.contains("consistency: 11/11 pass"));
    }

    #[test]
    fn markdown_and_csv_list_every_check_with_its_reason() {
        let c = failing();
        let md = markdown(&c);
        assert!(md.contains("| `uniaxial.affine.yz` |"));
        assert!(md.contains("## Not available"));
        assert!(md.contains("fix in yade:"));
        let csv = csv(&c);
        assert_eq!(csv.lines().count(), 1 + c.checks.len());
        assert!(csv
            .lines()
            .any(|l| l.starts_with("lammps,lammps,contacts,state,2.999e3,3e3,")));
        let header_fields = csv.lines().next().unwrap().split(',').count();
        assert_eq!(header_fields, 12);
    }

    #[test]
    fn the_json_verdict_round_trips_as_json() {
        let c = failing();
        let v: serde_json::Value = serde_json::from_str(&c.to_json()).unwrap();
        assert_eq!(v["schema"], "crossdem.compare.v1");
        assert_eq!(v["verdict"], "fail");
        assert_eq!(v["runs"][1]["label"], "lammps");
        assert!(v["checks"].as_array().unwrap().len() > 60);
    }

    #[test]
    fn write_reports_writes_every_file() {
        let dir =
            std::env::temp_dir().join(format!("crossdem-compare-test-{}", std::process::id()));
        let files = write_reports(&failing(), &dir, true).unwrap();
        for name in [
            "report.md",
            "report.csv",
            "report.json",
            "explain.md",
            "affine_relaxed.png",
            "affine_relaxed.svg",
            "reldiff.png",
            "reldiff.svg",
        ] {
            let p = dir.join(name);
            assert!(files.contains(&p), "{name} not reported");
            assert!(std::fs::metadata(&p).unwrap().len() > 100, "{name} empty");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
