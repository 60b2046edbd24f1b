//! What a preparation reports as it runs, through the job's reporter: a task per stage (its steps
//! and watched state) and, in the FIRE and minimize stages, lines.

use super::state::Watch;
use super::PrepareJob;

/// Begin the report of stage `k`.
pub(super) fn start_stage(job: &PrepareJob, k: usize, name: &str) {
    let head = format!("prepare p={:.3e} Pa stage {k}/4 {name}", job.pressure);
    job.progress.start(&head, None, "steps");
}

/// Report the steps and the watched state of a stage.
pub(super) fn show(job: &PrepareJob, steps: u64, w: &Watch) {
    job.progress.set(
        steps,
        &format!(
            "phi {:.4} p {:.3e} Pa Z {:.2} imbalance {:.1e}",
            w.phi, w.pressure, w.z, w.imbalance
        ),
    );
}

/// A line about the last stage, so a long stage shows where it stands even where no progress
/// bar is drawn.
pub(super) fn say(job: &PrepareJob, what: String) {
    let line = format!(
        "prepare p={:.3e} Pa stage 4/4 {}: {what}",
        job.pressure,
        job.method.name()
    );
    job.progress.line(&line);
}
