//! The page of a comparison (`validate`'s report.html): the verdict, the runs with links to their
//! run directories, the figures, then one section per quantity (a tensor's components together)
//! with every code's value, the difference, the tolerance and its reason, the catalogue's causes
//! and the teaching page's account of how each code realises the part of the model it measures.

use super::{escape, figures, page, table, Cell, Figure, Headline, Section};
use crate::catalogue::Catalogue;
use crate::check::{Check, Comparison, Verdict};
use crate::explain::parts;
use crate::quantity::{glob_match, Group};
use crate::report::{cause_or_note, fmt_diff, fmt_packing, fmt_tol, fmt_value};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The section a check belongs to: its quantity, or its tensor for a tensor component, or one
/// section for every consistency check.
fn section_of(c: &Check) -> String {
    match c.group {
        Group::Stress | Group::Dstress => c
            .quantity
            .rsplit_once('.')
            .map_or(c.quantity.clone(), |(p, _)| p.to_string()),
        Group::Consistency => "consistency".into(),
        _ => c.quantity.clone(),
    }
}

/// The rows of one section: run, code, quantity, value, reference, difference, tolerance,
/// verdict, cause or note, and why the tolerance is what it is.
fn rows(checks: &[&Check]) -> String {
    let rows = checks
        .iter()
        .map(|k| {
            vec![
                Cell::text(&k.run),
                Cell::text(&k.code),
                Cell::text(&k.quantity),
                Cell::number(&fmt_value(k.value), k.value),
                Cell::number(&fmt_value(k.reference), k.reference),
                Cell::number(&fmt_diff(k.diff), k.diff.map(f64::abs)),
                Cell::number(&fmt_tol(k), Some(k.tolerance.rel)),
                Cell {
                    html: format!(
                        "<span class=\"v-{}\">{}</span>",
                        verdict_value(k.verdict),
                        escape(k.verdict.label())
                    ),
                    sort: Some(format!("{}", k.verdict as u8)),
                },
                Cell::text(&cause_or_note(k)),
                Cell::text(&k.tolerance.reason),
            ]
        })
        .collect();
    table(
        &[
            "run",
            "code",
            "quantity",
            "value",
            "reference",
            "rel diff",
            "tol",
            "verdict",
            "cause / note",
            "why this tolerance",
        ],
        rows,
    )
}

/// The verdict's value in report.json (`pass`, `marginal`, `fail`, `not_available`).
fn verdict_value(v: Verdict) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|j| j.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// The explanation of a section: the catalogue causes that fit its deviations and, from the
/// teaching page, each model part this quantity measures, as the paper has it and as each code
/// compared realises it.
fn explanation(c: &Comparison, checks: &[&Check]) -> String {
    let mut s = String::new();
    let cat = Catalogue::builtin();
    let mut seen: Vec<&str> = Vec::new();
    for id in checks.iter().flat_map(|k| k.causes.iter()) {
        if seen.contains(&id.as_str()) {
            continue;
        }
        seen.push(id);
        if let Some(cause) = cat.get(id) {
            let _ = writeln!(
                s,
                "<p><b>Likely cause: {}</b> ({}). {}</p>",
                escape(&cause.title),
                escape(&cause.id),
                escape(&cause.explanation)
            );
        }
    }
    let codes: Vec<&str> = c.runs.iter().map(|r| r.code.as_str()).collect();
    for part in parts() {
        let measured = checks
            .iter()
            .any(|k| part.measured_by.iter().any(|g| glob_match(g, &k.quantity)));
        if !measured {
            continue;
        }
        let _ = write!(
            s,
            "<div class=\"why\"><p><b>{}</b>: {}</p><ul>",
            escape(&part.title),
            escape(&part.paper)
        );
        for (code, how) in part
            .codes
            .iter()
            .filter(|(k, _)| codes.contains(&k.as_str()))
        {
            let _ = write!(s, "<li><b>{}</b>: {}</li>", escape(code), escape(how));
        }
        s.push_str("</ul></div>\n");
    }
    s
}

/// The summary under the verdict: the packing, then each run with its counts and a link to its
/// run directory (`dirs`: label and relative link), then the codes that did not run.
fn summary(c: &Comparison, dirs: &[(String, String)], not_run: &[String]) -> String {
    let mut s = String::new();
    if let Some(r) = c.result(&c.reference) {
        let _ = writeln!(
            s,
            "<p>Reference <code>{}</code>. Packing: {}, pressure {} Pa; alpha {}, friction {}, \
             strain {:e}. SI units, compression positive. Relative difference = (value - reference) / scale; pass: |diff| &lt;= tol, marginal: \
             &lt;= 3 tol, fail otherwise (docs/tolerances.md).</p>",
            escape(&c.reference),
            fmt_packing(r),
            fmt_value(Some(r.pressure)),
            r.alpha,
            r.friction,
            r.strain
        );
    }
    let rows = c
        .runs
        .iter()
        .map(|r| {
            let dir = dirs.iter().find(|d| d.0 == r.label).map_or_else(
                || Cell::text("-"),
                |d| Cell {
                    html: format!("<a href=\"{0}\">{0}</a>", escape(&d.1)),
                    sort: None,
                },
            );
            vec![
                Cell::text(&r.label),
                Cell::text(&r.code),
                Cell::text(&r.code_version),
                Cell::text(r.verdict.label()),
                Cell::number(&r.passed.to_string(), Some(r.passed as f64)),
                Cell::number(&r.marginal.to_string(), Some(r.marginal as f64)),
                Cell::number(&r.failed.to_string(), Some(r.failed as f64)),
                Cell::number(&r.not_available.to_string(), Some(r.not_available as f64)),
                dir,
            ]
        })
        .collect();
    s += &table(
        &[
            "run",
            "code",
            "version",
            "verdict",
            "pass",
            "marginal",
            "fail",
            "not available",
            "run directory",
        ],
        rows,
    );
    if !not_run.is_empty() {
        s.push_str("<p>Not run (never counted as passed):</p><ul>");
        for n in not_run {
            let _ = write!(s, "<li>{}</li>", escape(n));
        }
        s.push_str("</ul>\n");
    }
    s
}

/// The page of a comparison. `figs`: the figures inline; `dirs`: each run's label and the
/// relative link to its run directory; `not_run`: lines naming the codes that did not run.
pub fn comparison_page(
    c: &Comparison,
    figs: &[Figure],
    dirs: &[(String, String)],
    not_run: &[String],
) -> String {
    let mut order: Vec<String> = Vec::new();
    for k in &c.checks {
        let s = section_of(k);
        if !order.contains(&s) {
            order.push(s);
        }
    }
    let mut sections = vec![Section {
        id: "figures".into(),
        title: "Figures".into(),
        body: figures(figs),
    }];
    for name in order {
        let checks: Vec<&Check> = c.checks.iter().filter(|k| section_of(k) == name).collect();
        let worst = checks
            .iter()
            .map(|k| k.verdict)
            .max()
            .unwrap_or(Verdict::Pass);
        sections.push(Section {
            id: format!("q-{name}"),
            title: format!("{name}: {}", worst.label()),
            body: rows(&checks) + &explanation(c, &checks),
        });
    }
    let verdict = Headline {
        text: format!("Verdict: {}", c.verdict.label()),
        value: verdict_value(c.verdict),
    };
    page(
        "crossdem validate report",
        &verdict,
        &summary(c, dirs, not_run),
        &sections,
    )
}

/// Write `dir/report.html` for a comparison whose reports (and plots) are in `dir`: the plots'
/// SVGs inline, a link to each run's directory `dir/LABEL/` where there is one, and the lines
/// naming the codes that did not run. Returns the file written.
pub fn write_comparison(
    c: &Comparison,
    dir: &Path,
    not_run: &[String],
) -> std::io::Result<PathBuf> {
    let figs: Vec<Figure> = ["affine_relaxed.svg", "reldiff.svg"]
        .iter()
        .filter_map(|n| Figure::read(&dir.join(n)))
        .collect();
    let dirs: Vec<(String, String)> = c
        .runs
        .iter()
        .filter(|r| dir.join(&r.label).is_dir())
        .map(|r| (r.label.clone(), format!("{}/", r.label)))
        .collect();
    let path = dir.join("report.html");
    std::fs::write(&path, comparison_page(c, &figs, &dirs, not_run))?;
    Ok(path)
}
