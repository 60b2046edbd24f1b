//! The damped stages of a preparation: the compressions, the relaxation below random close
//! packing and the paper's servo, all damped velocity-Verlet runs checked every `CHECK_EVERY`
//! steps.

use super::progress::show;
use super::state::{
    guard, over_budget, scale, shared_step_pressure, time_step, watch, Watch, CHECK_EVERY,
};
use super::PrepareJob;
use crate::dynamics::verlet::{half_kick, kick_drift};
use crate::dynamics::Damping;
use crate::physics::Hertz;
use crate::system::{Contacts, System};
use anyhow::anyhow;

/// One damped velocity-Verlet step during which the cell (and the grains with it) is scaled by
/// linear strain `s`; forces are current on entry and on exit.
fn strained_step(
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    dt: f64,
    damping: Damping,
    s: f64,
) -> anyhow::Result<()> {
    kick_drift::<Hertz>(sys, dt, damping);
    if s != 0.0 {
        scale(sys, s)?;
    }
    sys.compute_forces(c, dt, true);
    crate::dynamics::plane::freeze(sys);
    half_kick::<Hertz>(sys, dt, damping);
    Ok(())
}

/// Steps between refreshes of a damped stage's time step.
const DT_EVERY: u64 = 200;

/// The paper's viscous damping.
fn damping(job: &PrepareJob) -> Damping {
    Damping::Viscous {
        gamma: job.settings.gamma,
    }
}

/// A damped stage: checks every `CHECK_EVERY` steps, where `next` sees the watched state, the
/// steps so far and the time step, and says the linear strain per step until the next check, or
/// `None` when the stage is done. The time step follows the stiffest contact at pressure `p_step`
/// (refreshed every `DT_EVERY` steps) and the blow-up guard runs at every check.
fn damped_stage(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    p_step: f64,
    mut next: impl FnMut(&Watch, u64, f64) -> anyhow::Result<Option<f64>>,
) -> anyhow::Result<u64> {
    let mut steps = 0;
    let mut dt = time_step(job, sys, c, p_step);
    loop {
        let w = watch(sys, c);
        show(job, steps, &w);
        let Some(strain) = next(&w, steps, dt)? else {
            return Ok(steps);
        };
        for _ in 0..CHECK_EVERY {
            strained_step(sys, c, dt, damping(job), strain)?;
        }
        steps += CHECK_EVERY;
        guard(sys, steps)?;
        if steps % DT_EVERY == 0 {
            dt = time_step(job, sys, c, p_step);
        }
    }
}

/// Damped compression at a constant strain rate until `done`.
pub(super) fn compress(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    (rate, p_step): (f64, f64),
    done: impl Fn(&Watch) -> bool,
) -> anyhow::Result<u64> {
    damped_stage(job, sys, c, p_step, |w, steps, dt| {
        if done(w) {
            return Ok(None);
        }
        if w.phi > job.settings.phi_max {
            return Err(anyhow!(
                "compression passed phi_max = {} without reaching {:.3e} Pa (raise [prepare] \
                 phi_max or lower handoff)",
                job.settings.phi_max,
                job.settings.handoff * job.pressure
            ));
        }
        if steps >= job.settings.max_steps {
            return Err(over_budget(job, "compression", steps, w));
        }
        Ok(Some(rate * dt))
    })
}

/// Damped relaxation at fixed cell below RCP until the pressure is ~0 or the state is static.
pub(super) fn relax_below_rcp(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
) -> anyhow::Result<u64> {
    let s = &job.settings;
    damped_stage(job, sys, c, shared_step_pressure(job), |w, steps, _| {
        let zero = w.pressure < s.zero_pressure * job.pressure;
        let done = zero || w.imbalance < s.tol_imbalance || steps >= s.max_steps;
        Ok((!done).then_some(0.0))
    })
}

/// Whether a watched state is the static target.
fn at_target(job: &PrepareJob, w: &Watch) -> bool {
    let s = &job.settings;
    ((w.pressure - job.pressure) / job.pressure).abs() < s.tol_pressure
        && w.imbalance < s.tol_imbalance
        && w.ke_ratio < s.ke_fraction
}

/// The paper's servo: each check sets the strain rate from the pressure error (the strain that
/// would close it affinely, spread over `servo_tau` steps, capped at `servo_rate_max`).
pub(super) fn servo(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
) -> anyhow::Result<u64> {
    let s = &job.settings;
    damped_stage(job, sys, c, job.pressure, |w, steps, dt| {
        if at_target(job, w) {
            return Ok(None);
        }
        if steps >= s.max_steps {
            return Err(over_budget(job, "servo", steps, w));
        }
        let err = (job.pressure - w.pressure) / job.pressure;
        let cap = s.servo_rate_max * dt;
        Ok(Some(if w.overlap_ratio > 0.0 {
            (err * w.overlap_ratio / (1.5 * s.servo_tau)).clamp(-cap, cap)
        } else {
            cap
        }))
    })
}
