//! What a preparation shows as it runs: a spinner per stage and, in the FIRE stage, lines on
//! stderr.

use super::state::Watch;
use super::PrepareJob;
use indicatif::{ProgressBar, ProgressStyle};

/// The spinner of a stage (hidden without `progress`).
pub(super) fn stage_bar(job: &PrepareJob, k: usize, name: &str) -> ProgressBar {
    let bar = if job.progress {
        ProgressBar::new_spinner()
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} {spinner} {elapsed_precise} {pos} steps ({per_sec}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    bar.set_prefix(format!(
        "prepare p={:.3e} Pa stage {k}/4 {name}",
        job.pressure
    ));
    bar
}

/// Show the steps and the watched state on a stage's bar.
pub(super) fn show(bar: &ProgressBar, steps: u64, w: &Watch) {
    bar.set_position(steps);
    bar.set_message(format!(
        "phi {:.4} p {:.3e} Pa Z {:.2} imbalance {:.1e}",
        w.phi, w.pressure, w.z, w.imbalance
    ));
}

/// A line on stderr about the FIRE stage (with `progress`), so a long stage shows where it stands
/// even where no progress bar is drawn.
pub(super) fn say(job: &PrepareJob, bar: &ProgressBar, what: String) {
    if !job.progress {
        return;
    }
    let line = format!("prepare p={:.3e} Pa stage 4/4 fire: {what}", job.pressure);
    if bar.is_hidden() {
        eprintln!("{line}");
    } else {
        bar.println(line);
    }
}
