//! What a preparation reports as it runs, through the job's reporter: a task per stage (its steps
//! and watched state) and, in the FIRE and minimize stages, lines.

use super::state::Watch;
use super::PrepareJob;

/// The unit of the job's pressure: Pa, or N/m in 2D.
pub(super) fn unit(job: &PrepareJob) -> &'static str {
    if job.dim == 2 {
        "N/m"
    } else {
        "Pa"
    }
}

/// Begin the report of stage `k`.
pub(super) fn start_stage(job: &PrepareJob, k: usize, name: &str) {
    let head = format!(
        "prepare p={:.3e} {} stage {k}/4 {name}",
        job.pressure,
        unit(job)
    );
    job.progress.start(&head, None, "steps");
}

/// Report the steps and the watched state of a stage.
pub(super) fn show(job: &PrepareJob, steps: u64, w: &Watch) {
    job.progress.set(
        steps,
        &format!(
            "phi {:.4} p {:.3e} {} Z {:.2} imbalance {:.1e}",
            w.phi,
            w.pressure,
            unit(job),
            w.z,
            w.imbalance
        ),
    );
}

/// A line about the last stage, so a long stage shows where it stands even where no progress
/// bar is drawn.
pub(super) fn say(job: &PrepareJob, what: String) {
    let line = format!(
        "prepare p={:.3e} {} stage 4/4 {}: {what}",
        job.pressure,
        unit(job),
        job.method.name()
    );
    job.progress.line(&line);
}
