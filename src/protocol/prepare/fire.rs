//! The FIRE stage of a preparation: quasi-static scaling steps of the cell, each followed by a
//! FIRE relaxation at fixed cell, with checkpoints after each scaling step and inside long
//! relaxations.

use super::checkpoint::{self, FireProgress};
use super::progress::{say, show};
use super::settings::fingerprint;
use super::state::{over_budget, scale, step_for, time_step, watch, CHECK_EVERY};
use super::{PrepareJob, Stage};
use crate::dynamics::fire::FIRE_DT_MAX;
use crate::dynamics::relax::Blowup;
use crate::dynamics::{
    relax_from, Check, Control, End, Fire, RelaxMethod, RelaxSettings, RelaxState,
};
use crate::measure;
use crate::measure::frictionless_dt_crit;
use crate::physics::Hertz;
use crate::system::{Contacts, System};
use std::time::Instant;

/// How a FIRE relaxation at fixed cell ended.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FireEnd {
    Static,
    Unjammed,
}

/// FIRE checks the pressure (an unjammed state) only every this many checks of the imbalance: a
/// stress pass costs several force steps, and an unjamming found 100 steps late loses nothing.
const PRESSURE_EVERY: u64 = 10;

/// The FIRE stage as it runs: its progress, the index of its last checkpoint and its clock.
pub(super) struct FireRun {
    pub(super) at: FireProgress,
    pub(super) index: u64,
    t0: Instant,
    earlier_s: f64,
    /// Neighbour-list builds of the systems replaced at checkpoints in this run.
    pub(super) builds_before: u64,
    /// Largest FIRE step over the stable limit of the current stiffest contact at the checks
    /// since the last scaling step (as the step was before the check capped it).
    step_over_limit: f64,
    beat: Beat,
}

/// Where the last heartbeat line left the run.
struct Beat {
    at: Instant,
    steps: u64,
    builds: u64,
}

/// Seconds between heartbeat lines inside a long relaxation.
const BEAT_S: f64 = 60.0;

impl FireRun {
    /// Wall time of the stage so far, interrupted runs included, s.
    pub(super) fn wall_s(&self) -> f64 {
        self.earlier_s + self.t0.elapsed().as_secs_f64()
    }

    /// Neighbour-list builds and FIRE steps per second since the last heartbeat line, which
    /// this starts anew; `steps` counts the stage's FIRE steps so far.
    fn beat(&mut self, sys: &System, steps: u64) -> String {
        let builds = self.builds_before + sys.nl.builds;
        let s = self.beat.at.elapsed().as_secs_f64();
        let line = format!(
            "{} list builds, {:.0} steps/s since the last line",
            builds - self.beat.builds,
            (steps - self.beat.steps) as f64 / s.max(1e-9)
        );
        self.beat = Beat {
            at: Instant::now(),
            steps,
            builds,
        };
        line
    }
}

/// FIRE at fixed cell until static or unjammed, from rest or from where a checkpoint caught the
/// relaxation; returns the end and the steps of the relaxation. The engine's `relax_from` runs
/// the loop; `steer` steers it and asks for the checkpoints, which this writes and goes on from
/// as read back.
fn fire_relax(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    run: &mut FireRun,
) -> anyhow::Result<(FireEnd, u64)> {
    let s = &job.settings;
    let mut state = match run.at.relaxing.take() {
        Some(r) => r,
        None => {
            sys.vel.iter_mut().for_each(|v| v.fill(0.0));
            sys.compute_forces(c, 0.0, false);
            let dt = time_step(job, sys, c, job.pressure);
            RelaxState::new(Fire::new(dt, dt * FIRE_DT_MAX))
        }
    };
    let settings = RelaxSettings {
        method: RelaxMethod::Fire,
        tol: s.tol_imbalance,
        max_steps: s.max_steps.saturating_sub(run.at.steps),
        dt: state.fire.dt,
        fire_dt_max: FIRE_DT_MAX,
        check_every: CHECK_EVERY,
    };
    // the imbalance at the check before the current one, which the heartbeat lines show
    let mut last = f64::NAN;
    loop {
        let from = state.steps;
        let done = relax_from(sys, c, &settings, state, |at| {
            steer(job, run, at, from, &mut last)
        })
        .map_err(|b| Blowup {
            step: run.at.steps + b.step,
            ..b
        })?;
        let steps = done.state.steps;
        match done.end {
            End::Converged => return Ok((FireEnd::Static, steps)),
            End::Stopped => return Ok((FireEnd::Unjammed, steps)),
            End::Budget => {
                return Err(over_budget(
                    job,
                    "FIRE relaxation",
                    run.at.steps + steps,
                    &watch(sys, c),
                ))
            }
            End::Checkpoint => {
                run.at.relaxing = Some(done.state);
                checkpoint::take(job, sys, c, run)?;
                state = run.at.relaxing.take().expect("a relaxation's checkpoint");
                let which = format!(" (checkpoint {})", run.index);
                heartbeat(job, run, sys, steps, last, &which);
            }
        }
    }
}

/// The control of a FIRE relaxation at a check: a checkpoint every `checkpoint_every` steps
/// (not at `from`, where this leg began), a heartbeat line every `BEAT_S`; then, unless static,
/// FIRE's largest step set from the current stable limit and, every `PRESSURE_EVERY` checks, a
/// stop when the pressure says the state has unjammed. `last` keeps the previous imbalance.
fn steer(
    job: &PrepareJob,
    run: &mut FireRun,
    at: &mut Check<'_, Hertz>,
    from: u64,
    last: &mut f64,
) -> Control {
    let steps = at.state.steps;
    if steps > from {
        if steps.is_multiple_of(job.checkpoint_every) {
            return Control::Checkpoint;
        }
        if run.beat.at.elapsed().as_secs_f64() >= BEAT_S {
            heartbeat(job, run, at.sys, steps, *last, "");
        }
    }
    *last = at.residual;
    if at.converged {
        return Control::Go;
    }
    // contacts stiffen as the relaxation goes: FIRE's largest step follows the stable limit
    // (at N = 1e5 a step fixed at the start reached 3.4x the limit of the stiffest contact,
    // and single grains oscillated at 10 m/s, rebuilding the neighbour list every step)
    let fire = &mut at.state.fire;
    let dt_crit = frictionless_dt_crit(at.sys, at.contacts);
    run.step_over_limit = run.step_over_limit.max(fire.dt / dt_crit);
    fire.dt_max = FIRE_DT_MAX * step_for(job, dt_crit, job.pressure);
    fire.dt = fire.dt.min(fire.dt_max);
    if steps.is_multiple_of(PRESSURE_EVERY * CHECK_EVERY) {
        let p = crate::plane::mean_normal(&measure::stress_tensor(at.sys, at.contacts), at.sys.dim);
        if p < job.settings.zero_pressure * job.pressure {
            return Control::Stop;
        }
    }
    Control::Go
}

/// A heartbeat line inside a relaxation, `steps` into it, `imbalance` at the check before.
fn heartbeat(
    job: &PrepareJob,
    run: &mut FireRun,
    sys: &System,
    steps: u64,
    imbalance: f64,
    which: &str,
) {
    let beat = run.beat(sys, run.at.steps + steps);
    say(
        job,
        format!(
            "relaxing after scaling step {}: {steps} FIRE steps, imbalance {imbalance:.1e}, \
             {beat}, {:.0} s{which}",
            run.at.scalings,
            run.wall_s()
        ),
    );
}

/// Quasi-static scaling steps: relax by FIRE, then scale the cell by the strain that would bring
/// the static pressure to the target affinely (Hertz: p ~ delta^(3/2)), capped at one mean overlap
/// either way; an unjammed state is compressed by half `unjam_growth` target mean overlaps, and
/// each further unjammed try by `unjam_growth` times the last. Checkpoints after each scaling
/// step and inside long relaxations (`checkpoint`) let a killed stage resume where it was.
/// Returns the FIRE steps and the wall time of earlier, interrupted runs of the stage.
pub(super) fn fire_steps(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
) -> anyhow::Result<(u64, f64)> {
    let s = &job.settings;
    let mut run = FireRun {
        at: FireProgress {
            scalings: 0,
            steps: 0,
            unjam_strain: target_overlap_ratio(job),
            wall_s: 0.0,
            relaxing: None,
        },
        index: 0,
        t0: Instant::now(),
        earlier_s: 0.0,
        builds_before: 0,
        step_over_limit: 0.0,
        beat: Beat {
            at: Instant::now(),
            steps: 0,
            builds: 0,
        },
    };
    if let Some(ck) = checkpoint::latest(&job.dir, &fingerprint(job, Stage::Target))? {
        checkpoint::restore(job, sys, c, &ck);
        run.index = ck.index;
        run.earlier_s = ck.progress.wall_s;
        run.at = ck.progress;
        run.beat.steps = run.at.steps + run.at.relaxing.as_ref().map_or(0, |r| r.steps);
    }
    loop {
        let (end, n) = fire_relax(job, sys, c, &mut run)?;
        run.at.steps += n;
        run.at.wall_s = run.wall_s();
        sys.vel.iter_mut().for_each(|v| v.fill(0.0));
        let w = watch(sys, c);
        show(job, run.at.steps, &w);
        let beat = run.beat(sys, run.at.steps);
        let at = &run.at;
        say(
            job,
            format!(
                "scaling step {}, {} FIRE steps (+{n}), {beat}, FIRE step up to {:.3} x the \
                 stable limit, {:.0} s: phi {:.5} p {:.4e} {} Z {:.3} imbalance {:.1e}",
                at.scalings,
                at.steps,
                run.step_over_limit,
                at.wall_s,
                w.phi,
                w.pressure,
                super::progress::unit(job),
                w.z,
                w.imbalance
            ),
        );
        run.step_over_limit = 0.0;
        if end == FireEnd::Static
            && ((w.pressure - job.pressure) / job.pressure).abs() < s.tol_pressure
        {
            return Ok((run.at.steps, run.earlier_s));
        }
        let strain = if end == FireEnd::Unjammed || w.pressure <= 0.0 {
            // each unjammed try compresses `unjam_growth` times as far as the last
            run.at.unjam_strain *= s.unjam_growth;
            0.5 * run.at.unjam_strain
        } else {
            let r = w.overlap_ratio;
            (r * ((job.pressure / w.pressure).powf(2.0 / 3.0) - 1.0)).clamp(-r, r)
        };
        scale(sys, strain)?;
        run.at.scalings += 1;
        checkpoint::take(job, sys, c, &mut run)?;
    }
}

/// Mean overlap ratio delta / (r_i + r_j) expected at the target pressure (Z = 6, phi = 0.64).
fn target_overlap_ratio(job: &PrepareJob) -> f64 {
    let r = 0.5 * (job.radii[0] + job.radii[1]);
    if job.dim == 2 {
        return super::plane::target_overlap_ratio(job, r);
    }
    let f = 4.0 / 3.0 * std::f64::consts::PI * r * r * job.pressure / (6.0 * 0.64);
    let delta = (f / (4.0 / 3.0 * job.material.e_star() * (0.5 * r).sqrt())).powf(2.0 / 3.0);
    delta / (2.0 * r)
}
