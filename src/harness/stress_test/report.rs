//! The stress test's table as text, Markdown, JSON and CSV, written atomically.

use super::CaseResult;
use crate::io::write_atomic;
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The schema name of the JSON table.
pub const SCHEMA: &str = "crossdem.stress_test.v1";

/// The table for a terminal: case, verdict, wall time, accuracy (and the reason when not a pass).
pub fn terminal(rows: &[CaseResult]) -> String {
    let mut s = format!(
        "{:<28} {:<8} {:>9}  accuracy reached\n",
        "case", "verdict", "wall s"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<28} {:<8} {:>9.1}  {}",
            r.case,
            r.verdict.label(),
            r.wall_s,
            r.accuracy
        );
        if !r.verdict.reason().is_empty() {
            let _ = writeln!(s, "{:<28} reason: {}", "", r.verdict.reason());
        }
    }
    s
}

/// The table in Markdown.
pub fn markdown(rows: &[CaseResult]) -> String {
    let mut s = String::from("| case | verdict | accuracy reached | wall s |\n|---|---|---|---|\n");
    for r in rows {
        let verdict = match r.verdict.reason() {
            "" => r.verdict.label().to_string(),
            why => format!("{}: {}", r.verdict.label(), why),
        };
        let cell = |t: &str| t.replace('|', "\\|");
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.1} |",
            r.case,
            cell(&verdict),
            cell(&r.accuracy),
            r.wall_s
        );
    }
    s
}

/// The table as CSV: case, verdict, reason, accuracy, wall_s (fields quoted).
pub fn csv(rows: &[CaseResult]) -> String {
    let q = |t: &str| format!("\"{}\"", t.replace('"', "\"\""));
    let mut s = String::from("case,verdict,reason,accuracy,wall_s\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{:.3}",
            q(&r.case),
            r.verdict.label(),
            q(r.verdict.reason()),
            q(&r.accuracy),
            r.wall_s
        );
    }
    s
}

/// The table as JSON, with whether the long cases ran and the thread count.
pub fn json(rows: &[CaseResult], long: bool) -> String {
    let v = json!({
        "schema": SCHEMA,
        "long": long,
        "threads": rayon::current_num_threads(),
        "cases": rows,
    });
    serde_json::to_string_pretty(&v).expect("plain values") + "\n"
}

/// Write `stress_test.md`, `.json` and `.csv` into `dir`, each atomically; returns the paths.
pub fn write(dir: &Path, rows: &[CaseResult], long: bool) -> std::io::Result<Vec<PathBuf>> {
    let files = [
        ("stress_test.md", markdown(rows)),
        ("stress_test.json", json(rows, long)),
        ("stress_test.csv", csv(rows)),
    ];
    let mut out = Vec::new();
    for (name, text) in files {
        let p = dir.join(name);
        write_atomic(&p, text.as_bytes())?;
        out.push(p);
    }
    Ok(out)
}
