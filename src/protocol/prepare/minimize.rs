//! The minimisation stage of a preparation (`--method minimize`). It starts from the gas (stages
//! 1-3 pass it on unchanged: no damped compression) and runs FIRE 2.0 on the grains and the
//! isotropic cell strain under a pressure (the engine's `box_fire`, as LAMMPS
//! `fix box/relax iso` with `min_style fire`): first at a jamming pressure far above jamming,
//! `JAM_STIFFNESS` E* (36 MPa for glass) but at most `JAM_ABOVE` times the target (and at least
//! the target), where the gas jams in a few thousand steps, then at tenfold
//! lower pressures in turn (`LEVEL_RATIO`), each from the balanced state of the one before to
//! imbalance `LEVEL_TOL`: the packing stays jammed as it expands, so FIRE never crawls through
//! the rearrangements of a packing approaching jamming from below. At the target, FIRE goes to a
//! handoff (`FIRST_HANDOFF`), then Newton steps with the exact solver's Hessian (the engine's
//! `newton`) to `tol_imbalance` and `tol_pressure`.
//!
//! Nothing here is tuned per scene: where Newton stalls (a step that lowers the merit at no
//! length or by less than half, or `NEWTON_STEPS` steps without converging) FIRE goes on from
//! there to ten times below and Newton tries again. What it chose and did (the pressures, the
//! handoffs, FIRE steps and restarts, each Newton step's merit, shift and length, the time of
//! each part) is the stage's `detail`, copied into the final packing's metadata as `minimize`.
//! Where Newton stalls within `FLOOR_MARGIN` of the imbalance that rounding of the positions alone
//! gives (`rounding_floor`, about 1e-10 at 1 kPa), the stage ends there and records the floor.
//! The stage counts as balanced only where the packing read back from its file (positions moved
//! by about eps L in the wraps on the way) is too. The neighbour list's skin follows the rate of
//! its rebuilds (`super::skin`: up to four times the stage's own while the gas jams, the stage's
//! own at the target).
//! The stage writes no checkpoints: a killed run resumes at the start of the stage.

use super::progress::{say, show};
use super::skin::SkinControl;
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
const FIRST_HANDOFF: f64 = 1e-4;

/// The pressure the stage jams the gas at, as a fraction of the contact modulus E* (unless the
/// target is higher): far enough above jamming (mean overlap about 1 % of a diameter) that FIRE
/// converges in a few thousand steps.
const JAM_STIFFNESS: f64 = 1e-3;

/// The jamming pressure is at most this many times the target: a packing expanded from far higher
/// keeps the anisotropy of its jammed network (a shear stress of 10 % of p at N = 250 expanded
/// from 36 MPa to 10 kPa, and a negative relaxed shear modulus).
const JAM_ABOVE: f64 = 100.0;

/// Each pressure of the continuation is this many times below the one before.
const LEVEL_RATIO: f64 = 10.0;

/// The imbalance and relative pressure error of the levels above the target.
const LEVEL_TOL: f64 = 1e-3;

/// Newton gives way to FIRE when a step lowers the merit by less than this factor.
const SLOW: f64 = 0.5;

/// The largest diagonal shift a Newton step may use: none. Where the Hessian has no factor
/// unshifted the state is not yet in Newton's basin (no shifted step converged in the runs at
/// N = 10^3 to 10^4, 1 kPa to 100 MPa, and each shift tried costs a factor: half the stage's time
/// at N = 10^4), so FIRE goes on instead.
const MAX_SHIFT: f64 = 0.0;

/// Newton steps per try before FIRE takes over again.
const NEWTON_STEPS: usize = 12;

/// FIRE steps between heartbeat lines.
const BEAT_STEPS: u64 = 2000;

/// Below this handoff the stage gives up.
const LAST_HANDOFF: f64 = 1e-13;

/// What the stage chose and did.
#[derive(Debug, Clone, Default, Serialize)]
pub(super) struct MinimizeDetail {
    /// The pressures balanced in turn (the jamming pressure first, the target last), Pa.
    levels: Vec<f64>,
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
    /// Where the stage stopped at the rounding floor, here or as read back short of
    /// `tol_imbalance`: the floor's estimate.
    rounding_floor: Option<f64>,
    /// The widest neighbour-list skin the stage used, as a multiple of its own (`super::skin`).
    widest_skin: f64,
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

/// The imbalance is below `tol` here and in the packing as it will be read back from its file
/// ([`super::record::read_back`]: its positions differ by about eps L).
fn balanced(job: &PrepareJob, sys: &System, c: &Contacts<Hertz>, tol: f64) -> bool {
    imbalance(sys, c) < tol && {
        let (back, c) = super::record::read_back(job, sys);
        imbalance(&back, &c) < tol
    }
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
    let mut d = MinimizeDetail {
        levels: levels(job),
        ..Default::default()
    };
    let mut skin = SkinControl::new(sys, 0);
    say(
        job,
        format!(
            "from the gas: FIRE at {:?} {} in turn (the least of {JAM_STIFFNESS:e} E* and \
             {JAM_ABOVE} x the target, then tenfold lower), then Newton at the target",
            d.levels,
            super::progress::unit(job)
        ),
    );
    let levels = d.levels.clone();
    let (above, target) = levels.split_at(levels.len() - 1);
    for &p in above {
        relax_box(job, (sys, c, &mut skin), (p, LEVEL_TOL, LEVEL_TOL), &mut d)?;
    }
    settle(job, (sys, c, &mut skin), target[0], &mut d)?;
    d.widest_skin = skin.widest();
    skin.restore(sys);
    sys.vel.iter_mut().for_each(|v| v.fill(0.0));
    Ok((d.fire_steps + d.newton.len() as u64, d))
}

/// The pressures of the stage: the jamming pressure (`JAM_STIFFNESS` E*, at most `JAM_ABOVE`
/// times the target, at least the target), then tenfold lower ones, the target last.
fn levels(job: &PrepareJob) -> Vec<f64> {
    let target = job.pressure;
    let jam = super::plane::from_step_pressure(job, JAM_STIFFNESS * job.material.e_star());
    let mut p = jam.min(JAM_ABOVE * target).max(target);
    let mut out = vec![p];
    while p > target {
        p = (p / LEVEL_RATIO).max(target);
        if p < LEVEL_RATIO.sqrt() * target {
            p = target;
        }
        out.push(p);
    }
    out
}

/// Balance the packing at the target pressure `p` to `tol_imbalance` and `tol_pressure`: FIRE to
/// a handoff, then Newton steps; where Newton stalls, FIRE goes on to ten times below and Newton
/// tries again; a stall at the rounding floor ends the stage.
fn settle(
    job: &PrepareJob,
    (sys, c, skin): (&mut System, &mut Contacts<Hertz>, &mut SkinControl),
    p: f64,
    d: &mut MinimizeDetail,
) -> anyhow::Result<()> {
    let s = &job.settings;
    let tol = (s.tol_imbalance, s.tol_pressure);
    let done = |sys: &System, c: &Contacts<Hertz>, q: f64| {
        pressure_error(q, p) < tol.1 && balanced(job, sys, c, tol.0)
    };
    let mut handoff = FIRST_HANDOFF;
    loop {
        relax_box(
            job,
            (&mut *sys, &mut *c, &mut *skin),
            (p, handoff.max(tol.0), handoff.max(tol.1)),
            d,
        )?;
        if done(sys, c, crate::dynamics::box_fire::pressure(sys, c)) {
            return Ok(());
        }
        let t0 = Instant::now();
        let converged = newton_try(job, sys, c, (p, tol), d)?;
        d.newton_s += t0.elapsed().as_secs_f64();
        if converged {
            return Ok(());
        }
        let w = watch(sys, c);
        let floor = rounding_floor(sys, &w);
        if w.imbalance < FLOOR_MARGIN * floor && pressure_error(w.pressure, p) < tol.1 {
            // Newton stalled where rounding of the positions sets the forces: no method gets
            // further in f64, so the stage ends here and says so
            say(
                job,
                format!(
                    "imbalance {:.2e} is at the rounding floor {floor:.1e} (eps L / mean \
                     overlap): stopping short of tol_imbalance {:e} (here or in the packing read \
                     back from its file)",
                    w.imbalance, tol.0
                ),
            );
            d.rounding_floor = Some(floor);
            return Ok(());
        }
        // FIRE goes on to ten times below where Newton stalled
        handoff = (0.1 * w.imbalance.max(pressure_error(w.pressure, p))).min(0.1 * handoff);
        if handoff < LAST_HANDOFF {
            return Err(anyhow::anyhow!(
                "minimize: neither FIRE nor Newton reached imbalance {:e} (now {:.2e}, p {:.4e} \
                 Pa, target {:e} Pa)",
                tol.0,
                w.imbalance,
                w.pressure,
                p
            ));
        }
    }
}

/// Newton steps from the current state until converged (true), or a step that lowers the merit
/// at no length or by less than `SLOW`, or `NEWTON_STEPS` steps (false).
fn newton_try(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    (target, tol): (f64, (f64, f64)),
    d: &mut MinimizeDetail,
) -> anyhow::Result<bool> {
    for _ in 0..NEWTON_STEPS {
        let step = newton_step(sys, c, target, MAX_SHIFT)?;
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
        if pressure_error(p, target) < tol.1 && balanced(job, sys, c, tol.0) {
            return Ok(true);
        }
        if step.length == 0.0 || step.merit_after > SLOW * step.merit_before {
            break;
        }
    }
    Ok(false)
}

/// FIRE 2.0 with the cell from rest at pressure `p` until the imbalance is below `tol` and the
/// relative pressure error below `tol_p`, reported; FIRE's largest step follows the stable limit
/// of the current stiffest contact, as in the FIRE method's stage, and the neighbour list's skin
/// the rate of its rebuilds (`skin`).
fn relax_box(
    job: &PrepareJob,
    (sys, c, skin): (&mut System, &mut Contacts<Hertz>, &mut SkinControl),
    (p, tol, tol_p): (f64, f64, f64),
    d: &mut MinimizeDetail,
) -> anyhow::Result<()> {
    let s = &job.settings;
    d.handoffs.push(tol);
    let t0 = Instant::now();
    sys.compute_forces(c, 0.0, false);
    let dt = time_step(job, sys, c, p);
    let mut fire = BoxFire::new(sys, c, p, dt, FIRE_DT_MAX * dt);
    loop {
        if imbalance(sys, c) < tol && pressure_error(fire.pressure, p) < tol_p {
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
        fire.dt_max = FIRE_DT_MAX * step_for(job, frictionless_dt_crit(sys, c), p);
        fire.dt = fire.dt.min(fire.dt_max);
        for _ in 0..CHECK_EVERY {
            fire.step(sys, c)?;
        }
        d.fire_steps += CHECK_EVERY;
        guard(sys, d.fire_steps)?;
        if let Some((growth, why)) = skin.update(sys, d.fire_steps) {
            say(
                job,
                format!(
                    "FIRE step {}: neighbour skin {growth} x the stage's ({why})",
                    d.fire_steps
                ),
            );
        }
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
    d.fire_s += t0.elapsed().as_secs_f64();
    let w = watch(sys, c);
    say(
        job,
        format!(
            "FIRE at {p:.3e} Pa to imbalance {tol:.0e}: {} steps, {} restarts, {:.1} s: phi {:.5} \
             p {:.4e} Pa Z {:.3} imbalance {:.1e}",
            d.fire_steps, d.fire_restarts, d.fire_s, w.phi, w.pressure, w.z, w.imbalance
        ),
    );
    Ok(())
}
