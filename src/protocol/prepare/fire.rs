//! The FIRE stage of a preparation: quasi-static scaling steps of the cell, each followed by a
//! FIRE relaxation at fixed cell, with checkpoints after each scaling step and inside long
//! relaxations.

use super::checkpoint::{self, FireProgress, Relaxing};
use super::progress::{say, show};
use super::settings::fingerprint;
use super::state::{guard, over_budget, scale, step_for, time_step, watch, CHECK_EVERY};
use super::{PrepareJob, Stage};
use crate::dynamics::fire::FIRE_DT_MAX;
use crate::dynamics::Fire;
use crate::measure;
use crate::measure::frictionless_dt_crit;
use crate::physics::Hertz;
use crate::system::{Contacts, System};
use indicatif::ProgressBar;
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
/// relaxation; returns the end and the steps of the relaxation.
fn fire_relax(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    bar: &ProgressBar,
    run: &mut FireRun,
) -> Result<(FireEnd, u64), String> {
    let s = &job.settings;
    let (mut fire, mut steps) = match run.at.relaxing.take() {
        Some(r) => (r.fire, r.steps),
        None => {
            sys.vel.iter_mut().for_each(|v| v.fill(0.0));
            sys.compute_forces(c, 0.0, false);
            let dt = time_step(job, sys, c, job.pressure);
            (Fire::new(dt, dt * FIRE_DT_MAX), 0)
        }
    };
    loop {
        let imbalance = measure::imbalance(sys, c);
        if imbalance < s.tol_imbalance {
            return Ok((FireEnd::Static, steps));
        }
        // contacts stiffen as the relaxation goes: FIRE's largest step follows the stable limit
        // (at N = 1e5 a step fixed at the start reached 3.4x the limit of the stiffest contact,
        // and single grains oscillated at 10 m/s, rebuilding the neighbour list every step)
        let dt_crit = frictionless_dt_crit(sys, c);
        run.step_over_limit = run.step_over_limit.max(fire.dt / dt_crit);
        fire.dt_max = FIRE_DT_MAX * step_for(job, dt_crit, job.pressure);
        fire.dt = fire.dt.min(fire.dt_max);
        if steps % (PRESSURE_EVERY * CHECK_EVERY) == 0 {
            let p = measure::stress_tensor(sys, c).trace() / 3.0;
            if p < s.zero_pressure * job.pressure {
                return Ok((FireEnd::Unjammed, steps));
            }
        }
        if run.at.steps + steps >= s.max_steps {
            return Err(over_budget(
                job,
                "FIRE relaxation",
                run.at.steps + steps,
                &watch(sys, c),
            ));
        }
        for _ in 0..CHECK_EVERY {
            fire.step(sys, c);
        }
        steps += CHECK_EVERY;
        guard(sys, run.at.steps + steps)?;
        let at_checkpoint = steps % job.checkpoint_every == 0;
        if at_checkpoint {
            run.at.relaxing = Some(Relaxing { steps, fire });
            checkpoint::take(job, sys, c, run)?;
            let r = run.at.relaxing.take().expect("a relaxation's checkpoint");
            (fire, steps) = (r.fire, r.steps);
        }
        if job.progress && (at_checkpoint || run.beat.at.elapsed().as_secs_f64() >= BEAT_S) {
            let beat = run.beat(sys, run.at.steps + steps);
            let which = if at_checkpoint {
                format!(" (checkpoint {})", run.index)
            } else {
                String::new()
            };
            say(
                job,
                bar,
                format!(
                    "relaxing after scaling step {}: {steps} FIRE steps, imbalance \
                     {imbalance:.1e}, {beat}, {:.0} s{which}",
                    run.at.scalings,
                    run.wall_s()
                ),
            );
        }
    }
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
    bar: &ProgressBar,
) -> Result<(u64, f64), String> {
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
        let (end, n) = fire_relax(job, sys, c, bar, &mut run)?;
        run.at.steps += n;
        run.at.wall_s = run.wall_s();
        sys.vel.iter_mut().for_each(|v| v.fill(0.0));
        let w = watch(sys, c);
        show(bar, run.at.steps, &w);
        let beat = run.beat(sys, run.at.steps);
        let at = &run.at;
        say(
            job,
            bar,
            format!(
                "scaling step {}, {} FIRE steps (+{n}), {beat}, FIRE step up to {:.3} x the \
                 stable limit, {:.0} s: phi {:.5} p {:.4e} Pa Z {:.3} imbalance {:.1e}",
                at.scalings,
                at.steps,
                run.step_over_limit,
                at.wall_s,
                w.phi,
                w.pressure,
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
    let f = 4.0 / 3.0 * std::f64::consts::PI * r * r * job.pressure / (6.0 * 0.64);
    let delta = (f / (4.0 / 3.0 * job.material.e_star() * (0.5 * r).sqrt())).powf(2.0 / 3.0);
    delta / (2.0 * r)
}
