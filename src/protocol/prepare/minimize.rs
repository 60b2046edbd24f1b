//! The minimisation stage of a preparation (`--method minimize`): FIRE 2.0 on the grains and the
//! isotropic cell strain under the target pressure (the engine's `box_fire`, as LAMMPS
//! `fix box/relax iso` + `min_style fire`) until the imbalance and the relative pressure error
//! are both below a handoff, then Newton steps at the target pressure with the exact solver's
//! Hessian (the engine's `newton`) to `tol_imbalance` and `tol_pressure`.
//!
//! Nothing here is tuned per scene: the handoff starts at `FIRST_HANDOFF`; where Newton stalls (a
//! step that lowers the merit at no length or by less than half, or `NEWTON_STEPS` steps without
//! converging) FIRE goes
//! on from there to a handoff ten times lower and Newton tries again. What it chose and did (the
//! handoffs, FIRE steps and restarts, each Newton step's merit, shift and length, the time of
//! each part) is the stage's `detail`, copied into the final packing's metadata as `minimize`.
//! Where Newton stalls within `FLOOR_MARGIN` of the imbalance that rounding of the positions alone
//! gives (`rounding_floor`, about 1e-10 at 1 kPa), the stage ends there and records the floor.
//! The stage writes no checkpoints: a killed run resumes at the start of
//! the stage.

use super::progress::{say, show};
use super::state::{guard, over_budget, step_for, time_step, watch, CHECK_EVERY};
use super::PrepareJob;
use crate::dynamics::box_fire::BoxFire;
use crate::dynamics::fire::FIRE_DT_MAX;
use crate::dynamics::newton::{newton_step, NewtonStep};
use crate::measure::{frictionless_dt_crit, imbalance};
use crate::physics::Hertz;
use crate::system::{Contacts, System};
use serde::Serialize;
use std::time::Instant;

/// The first handoff from FIRE to Newton (imbalance and relative pressure error). A failed Newton
/// try costs a few factors, far less than the FIRE steps of a decade of imbalance near jamming.
const FIRST_HANDOFF: f64 = 1e-2;

/// Newton gives way to FIRE when a step lowers the merit by less than this factor.
const SLOW: f64 = 0.5;

/// Newton steps per try before FIRE takes over again.
const NEWTON_STEPS: usize = 12;

/// FIRE steps between heartbeat lines.
const BEAT_STEPS: u64 = 2000;

/// Below this handoff the stage gives up.
const LAST_HANDOFF: f64 = 1e-13;

/// What the stage chose and did.
#[derive(Debug, Clone, Default, Serialize)]
pub(super) struct MinimizeDetail {
    /// The handoffs tried, in order.
    handoffs: Vec<f64>,
    /// FIRE steps in all.
    fire_steps: u64,
    /// FIRE restarts (power turned negative) in all.
    fire_restarts: u64,
    /// Every Newton step.
    newton: Vec<NewtonStep>,
    /// Seconds in FIRE.
    fire_s: f64,
    /// Seconds in Newton.
    newton_s: f64,
    /// Where the stage stopped above `tol_imbalance` at the rounding floor: the floor's estimate.
    rounding_floor: Option<f64>,
}

/// A Newton stall this many times the rounding floor or closer ends the stage.
const FLOOR_MARGIN: f64 = 10.0;

/// The imbalance that rounding of the positions alone gives: machine epsilon times the cell's
/// longest edge over the mean overlap (a force error of eps L k on contacts of force delta k).
fn rounding_floor(sys: &System, w: &super::state::Watch) -> f64 {
    let h = sys.cell.matrix();
    let l = (0..3).map(|k| h.column(k).norm()).fold(0.0, f64::max);
    let d = 2.0 * sys.radius.iter().sum::<f64>() / sys.len() as f64;
    f64::EPSILON * l / (w.overlap_ratio * d)
}

/// The relative pressure error.
fn pressure_error(p: f64, target: f64) -> f64 {
    (p / target - 1.0).abs()
}

/// Run the stage; returns the steps (FIRE steps plus Newton steps) and the detail.
pub(super) fn minimize(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
) -> anyhow::Result<(u64, MinimizeDetail)> {
    let s = &job.settings;
    let target = job.pressure;
    let mut d = MinimizeDetail::default();
    let mut handoff = FIRST_HANDOFF;
    let done = |sys: &System, c: &Contacts<Hertz>, p: f64, h: f64| {
        imbalance(sys, c) < h.max(s.tol_imbalance)
            && pressure_error(p, target) < h.max(s.tol_pressure)
    };
    loop {
        d.handoffs.push(handoff);
        let t0 = Instant::now();
        let fire = relax_box(job, sys, c, handoff, &mut d)?;
        d.fire_s += t0.elapsed().as_secs_f64();
        let w = watch(sys, c);
        say(
            job,
            format!(
                "FIRE to handoff {handoff:.0e}: {} steps, {} restarts, {:.1} s: phi {:.5} p {:.4e} \
                 Pa Z {:.3} imbalance {:.1e}",
                d.fire_steps, d.fire_restarts, d.fire_s, w.phi, w.pressure, w.z, w.imbalance
            ),
        );
        if done(sys, c, fire.pressure, 0.0) {
            break;
        }
        let t0 = Instant::now();
        let mut converged = false;
        for _ in 0..NEWTON_STEPS {
            let step = newton_step(sys, c, target)?;
            d.newton.push(step);
            say(
                job,
                format!(
                    "Newton step {}: merit {:.2e} -> {:.2e}, length {}, shift {:e}, strain {:.2e}",
                    d.newton.len(),
                    step.merit_before,
                    step.merit_after,
                    step.length,
                    step.shift,
                    step.strain
                ),
            );
            let p = crate::dynamics::box_fire::pressure(sys, c);
            if done(sys, c, p, 0.0) {
                converged = true;
                break;
            }
            if step.length == 0.0 || step.merit_after > SLOW * step.merit_before {
                break;
            }
        }
        d.newton_s += t0.elapsed().as_secs_f64();
        if converged {
            break;
        }
        let w = watch(sys, c);
        let floor = rounding_floor(sys, &w);
        if w.imbalance < FLOOR_MARGIN * floor && pressure_error(w.pressure, target) < s.tol_pressure
        {
            // Newton stalled where rounding of the positions sets the forces: no method gets
            // further in f64, so the stage ends here and says so
            say(
                job,
                format!(
                    "imbalance {:.2e} is at the rounding floor {floor:.1e} (eps L / mean overlap):                      stopping above tol_imbalance {:e}",
                    w.imbalance, s.tol_imbalance
                ),
            );
            d.rounding_floor = Some(floor);
            break;
        }
        handoff *= 0.1;
        if handoff < LAST_HANDOFF {
            let w = watch(sys, c);
            return Err(anyhow::anyhow!(
                "minimize: neither FIRE nor Newton reached imbalance {:e} (now {:.2e}, p {:.4e} \
                 Pa, target {:e} Pa)",
                s.tol_imbalance,
                w.imbalance,
                w.pressure,
                target
            ));
        }
    }
    sys.vel.iter_mut().for_each(|v| v.fill(0.0));
    Ok((d.fire_steps + d.newton.len() as u64, d))
}

/// FIRE 2.0 with the cell from rest until the imbalance and the pressure error are below
/// `handoff` (or the stage's tolerances, if larger); FIRE's largest step follows the stable limit
/// of the current stiffest contact, as in the FIRE method's stage.
fn relax_box(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    handoff: f64,
    d: &mut MinimizeDetail,
) -> anyhow::Result<BoxFire> {
    let s = &job.settings;
    sys.compute_forces(c, 0.0, false);
    let dt = time_step(job, sys, c, job.pressure);
    let mut fire = BoxFire::new(sys, c, job.pressure, dt, FIRE_DT_MAX * dt);
    let (tol, tol_p) = (handoff.max(s.tol_imbalance), handoff.max(s.tol_pressure));
    loop {
        if imbalance(sys, c) < tol && pressure_error(fire.pressure, job.pressure) < tol_p {
            break;
        }
        if d.fire_steps >= s.max_steps {
            return Err(over_budget(
                job,
                "minimize (FIRE)",
                d.fire_steps,
                &watch(sys, c),
            ));
        }
        fire.dt_max = FIRE_DT_MAX * step_for(job, frictionless_dt_crit(sys, c), job.pressure);
        fire.dt = fire.dt.min(fire.dt_max);
        for _ in 0..CHECK_EVERY {
            fire.step(sys, c)?;
        }
        d.fire_steps += CHECK_EVERY;
        guard(sys, d.fire_steps)?;
        if d.fire_steps.is_multiple_of(BEAT_STEPS) {
            let w = watch(sys, c);
            show(job, d.fire_steps, &w);
            say(
                job,
                format!(
                    "FIRE step {}: dt {:.3} x dt_max, {} restarts, p {:.4e} Pa, imbalance {:.1e}",
                    d.fire_steps,
                    fire.dt / fire.dt_max,
                    fire.restarts,
                    w.pressure,
                    w.imbalance
                ),
            );
        }
    }
    d.fire_restarts += fire.restarts;
    Ok(fire)
}
