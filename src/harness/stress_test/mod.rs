//! The hard-case suite behind `crossdem stress-test`: near jamming, high pressure, time steps
//! around the stable limit, alpha = 0, wide and continuous size distributions, contacts that change
//! during a test, a long undamped gas, and (with `long`) N = 10^5. Every case ends with a verdict
//! (pass, refused with the reason, or fail with the reason), the accuracy it reached and its wall
//! time; a case that panics or produces a non-finite number is a failure, never a silent number.

pub mod cases;
pub mod dynamics;
pub mod report;

use crate::progress::Reporter;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How a case ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "verdict", content = "reason", rename_all = "lowercase")]
pub enum Verdict {
    /// It reached the stated accuracy.
    Pass,
    /// The engine refused it up front, for this reason.
    Refused(String),
    /// It ran and missed, for this reason.
    Fail(String),
}

impl Verdict {
    /// `pass`, `refused` or `fail`.
    pub fn label(&self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Refused(_) => "refused",
            Verdict::Fail(_) => "fail",
        }
    }

    /// The reason (empty for a pass).
    pub fn reason(&self) -> &str {
        match self {
            Verdict::Pass => "",
            Verdict::Refused(r) | Verdict::Fail(r) => r,
        }
    }
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseResult {
    /// Case name.
    pub case: String,
    /// Verdict and reason.
    #[serde(flatten)]
    pub verdict: Verdict,
    /// The accuracy reached, in words and numbers.
    pub accuracy: String,
    /// Wall time, s.
    pub wall_s: f64,
}

/// What a case returns before it is timed: verdict and accuracy.
pub type Outcome = (Verdict, String);

/// What to run.
#[derive(Debug, Clone)]
pub struct StressOptions {
    /// Also the long cases (N = 10^5).
    pub long: bool,
    /// Folder for the prepared packings (reused by a later run).
    pub work: PathBuf,
    /// Where the rows and the long preparation report as they end.
    pub progress: Reporter,
}

/// Time one case; a panic, an error or a non-finite number in its accuracy becomes a failure.
pub fn run_case(name: &str, f: impl FnOnce() -> anyhow::Result<Outcome>) -> CaseResult {
    let t0 = Instant::now();
    let outcome = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(Ok(o)) => o,
        Ok(Err(e)) => (Verdict::Fail(format!("{e:#}")), String::new()),
        Err(p) => {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            (Verdict::Fail(format!("panicked: {what}")), String::new())
        }
    };
    let (mut verdict, accuracy) = outcome;
    if has_non_finite(&accuracy) {
        verdict = Verdict::Fail(format!("non-finite number in the result: {accuracy}"));
    }
    CaseResult {
        case: name.to_string(),
        verdict,
        accuracy,
        wall_s: t0.elapsed().as_secs_f64(),
    }
}

/// Whether a text holds a word that prints a non-finite f64 (`NaN`, `inf`, `-inf`).
pub fn has_non_finite(text: &str) -> bool {
    text.split(|c: char| c.is_whitespace() || ",;:()[]=".contains(c))
        .any(|w| {
            matches!(
                w.trim_start_matches(['-', '+']),
                "NaN" | "nan" | "inf" | "infinity"
            )
        })
}

/// Run every case (the long ones too with `long`), reporting each row as a line as it ends.
pub fn run_all(o: &StressOptions) -> Vec<CaseResult> {
    let mut rows = Vec::new();
    for (name, case) in cases::list(o) {
        let row = run_case(&name, || case(&o.work));
        o.progress.line(&format!(
            "stress-test: {:<28} {:<8} {:>8.1} s  {}",
            row.case,
            row.verdict.label(),
            row.wall_s,
            row.accuracy
        ));
        rows.push(row);
    }
    rows
}

/// Peak resident memory of this process, MiB (Linux `VmHWM`; `None` elsewhere).
pub fn peak_memory_mib() -> Option<f64> {
    let s = std::fs::read_to_string(Path::new("/proc/self/status")).ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
