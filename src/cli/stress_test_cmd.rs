//! `crossdem stress-test`: the hard-case suite as a table (case, verdict, accuracy, wall time) on
//! stdout and in DIR/stress_test.{md,json,csv}.

use super::common::Failed;
use super::moduli_cmd::set_threads;
use crate::harness::stress_test::{report, run_all, StressOptions, Verdict};
use crate::io::InputError;
use clap::Args;
use std::path::PathBuf;

/// `crossdem stress-test` flags.
#[derive(Args, Debug)]
pub struct StressTestArgs {
    /// Also the long cases: N = 10^5 preparation and moduli (hours on two cores).
    #[arg(long)]
    pub long: bool,
    /// Output folder: the tables, and `work/` with the prepared packings (reused by a rerun).
    #[arg(long, default_value = "out/stress-test")]
    pub out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Run the suite, print and write the table; exit 1 when a case failed.
pub fn run(a: StressTestArgs) -> anyhow::Result<()> {
    set_threads(a.threads)?;
    let work = a.out.join("work");
    super::common::create_out(&work)?;
    let rows = run_all(&StressOptions {
        long: a.long,
        work,
        progress: super::progress::Bars::reporter(),
    });
    print!("{}", report::terminal(&rows));
    let files = report::write(&a.out, &rows, a.long)
        .map_err(|e| InputError::field(&a.out, "--out", format!("cannot write the tables: {e}")))?;
    for f in &files {
        eprintln!("wrote {}", f.display());
    }
    let failed: Vec<&str> = rows
        .iter()
        .filter(|r| matches!(r.verdict, Verdict::Fail(_)))
        .map(|r| r.case.as_str())
        .collect();
    if !failed.is_empty() {
        return Err(Failed {
            code: 1,
            message: format!("{} cases failed: {}", failed.len(), failed.join(", ")),
        }
        .into());
    }
    Ok(())
}
