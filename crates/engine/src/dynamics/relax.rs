//! Relaxation at fixed cell to static equilibrium, by damped dynamics or FIRE, with a stopping
//! rule on the force-imbalance ratio and a guard that stops a blow-up with the step and grain.
//! The caller steers the loop: a control called at every check may stop it, change the step or
//! end it at a checkpoint, and [`relax_from`] goes on from the state saved there.

use super::{verlet_step, Damping, Fire};
use crate::measure::{imbalance, kinetic_energy, normal_elastic_energy};
use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use serde::{Deserialize, Serialize};

/// How to relax.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum RelaxMethod {
    /// Velocity Verlet with damping.
    Damped(Damping),
    /// FIRE.
    Fire,
}

impl RelaxMethod {
    /// A short name for reports: `damped-viscous`, `damped-local`, `fire`.
    pub fn name(&self) -> &'static str {
        match self {
            RelaxMethod::Fire => "fire",
            RelaxMethod::Damped(Damping::Viscous { .. }) => "damped-viscous",
            RelaxMethod::Damped(Damping::Local { .. }) => "damped-local",
            RelaxMethod::Damped(Damping::None) => "undamped",
        }
    }
}

/// Settings of one relaxation.
#[derive(Debug, Clone, Copy)]
pub struct RelaxSettings {
    /// Method.
    pub method: RelaxMethod,
    /// Stop when the force-imbalance ratio is below this.
    pub tol: f64,
    /// Step budget.
    pub max_steps: u64,
    /// Time step (FIRE's starting step), s.
    pub dt: f64,
    /// FIRE's largest step as a multiple of `dt`.
    pub fire_dt_max: f64,
    /// Check convergence every this many steps.
    pub check_every: u64,
}

/// How a relaxation ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelaxOutcome {
    /// Steps taken.
    pub steps: u64,
    /// Final force-imbalance ratio.
    pub residual: f64,
    /// Whether `residual < tol` was reached within the budget.
    pub converged: bool,
}

/// A run that blew up: the first non-finite grain and the step.
#[derive(Debug, Clone, PartialEq)]
pub struct Blowup {
    /// Step at which it was seen.
    pub step: u64,
    /// Id of the grain.
    pub id: u64,
    /// What was seen.
    pub what: String,
}

impl std::fmt::Display for Blowup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "simulation blew up at step {} on grain id {}: {}",
            self.step, self.id, self.what
        )
    }
}

impl std::error::Error for Blowup {}

/// The first grain with a non-finite position, velocity or force.
pub fn find_blowup(sys: &System, step: u64) -> Option<Blowup> {
    (0..sys.len())
        .find(|&i| {
            !(sys.pos[i].iter().all(|x| x.is_finite())
                && sys.vel[i].iter().all(|x| x.is_finite())
                && sys.force[i].iter().all(|x| x.is_finite()))
        })
        .map(|i| Blowup {
            step,
            id: sys.ids[i],
            what: "non-finite position, velocity or force".into(),
        })
}

/// The fastest grain, when the kinetic energy exceeds ten times `energy0`.
pub fn energy_blowup(sys: &System, energy0: f64, step: u64) -> Option<Blowup> {
    let ke = kinetic_energy(sys, true);
    if ke <= 10.0 * energy0 {
        return None;
    }
    let fastest = (0..sys.len()).max_by(|&a, &b| {
        sys.vel[a]
            .norm_squared()
            .total_cmp(&sys.vel[b].norm_squared())
    })?;
    Some(Blowup {
        step,
        id: sys.ids[fastest],
        what: format!(
            "kinetic energy {ke:.3e} J exceeds ten times the starting energy {energy0:.3e} J (time step above the stable limit?); fastest grain"
        ),
    })
}

/// What the caller tells the loop at a check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on (the loop still ends at the tolerance or the step budget).
    Go,
    /// End here.
    Stop,
    /// End here so the caller can save the state and go on from it with [`relax_from`].
    Checkpoint,
}

/// Why a relaxation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The force-imbalance ratio fell below the tolerance.
    Converged,
    /// The step budget ran out.
    Budget,
    /// The control said [`Control::Stop`].
    Stopped,
    /// The control said [`Control::Checkpoint`].
    Checkpoint,
}

/// A relaxation's own state: its steps and FIRE's state (a damped relaxation steps by
/// `fire.dt`). With the grains' positions and velocities it is all a checkpoint must hold to go
/// on with the same bits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RelaxState {
    /// Steps taken so far.
    pub steps: u64,
    /// FIRE's step, mixing and counters.
    pub fire: Fire,
}

impl RelaxState {
    /// The state before the first step.
    pub fn new(fire: Fire) -> Self {
        RelaxState { steps: 0, fire }
    }
}

/// What the control sees at a check (every `check_every` steps, the first and the last check
/// included), with the relaxation's state to change: `state.fire.dt` and `state.fire.dt_max`
/// steer the step.
pub struct Check<'a, L: ContactLaw> {
    /// The grains, forces current.
    pub sys: &'a System,
    /// The contacts.
    pub contacts: &'a Contacts<L>,
    /// The relaxation's state.
    pub state: &'a mut RelaxState,
    /// The force-imbalance ratio now.
    pub residual: f64,
    /// Whether `residual` is below the tolerance (the loop ends here unless told otherwise).
    pub converged: bool,
}

/// A relaxation that ended without blowing up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relaxed {
    /// Why it ended.
    pub end: End,
    /// Its state at the end (to go on from at a checkpoint).
    pub state: RelaxState,
    /// The force-imbalance ratio at the end.
    pub residual: f64,
}

/// Relax at fixed cell from the current state (forces are evaluated first), under both blow-up
/// guards (non-finite state; kinetic energy above ten times the starting energy). `control` is
/// called at every check and may stop the loop or change the step; a checkpoint ends it as a
/// stop does (go on with [`relax_from`]).
pub fn relax<L: ContactLaw>(
    sys: &mut System,
    c: &mut Contacts<L>,
    s: &RelaxSettings,
    control: impl FnMut(&mut Check<'_, L>) -> Control,
) -> Result<RelaxOutcome, Blowup> {
    sys.compute_forces(c, s.dt, false);
    // Damping only removes energy: kinetic energy above ten times the energy at the start (normal
    // springs plus motion; tangential springs hold less than the normal ones) is a blow-up.
    let energy0 = kinetic_energy(sys, L::FRICTIONAL) + normal_elastic_energy(sys, c).0;
    let state = RelaxState::new(Fire::new(s.dt, s.dt * s.fire_dt_max));
    let r = run(sys, c, s, state, Some(energy0), control)?;
    Ok(RelaxOutcome {
        steps: r.state.steps,
        residual: r.residual,
        converged: r.end == End::Converged,
    })
}

/// Go on with a relaxation from `state` (a fresh [`RelaxState`] or one saved at a checkpoint);
/// forces must be current. Only the non-finite guard runs: the energy at the start of an
/// interrupted relaxation is not known. `s.dt` and `s.fire_dt_max` are not used (the state has
/// the step); `s.max_steps` counts `state.steps` too.
pub fn relax_from<L: ContactLaw>(
    sys: &mut System,
    c: &mut Contacts<L>,
    s: &RelaxSettings,
    state: RelaxState,
    control: impl FnMut(&mut Check<'_, L>) -> Control,
) -> Result<Relaxed, Blowup> {
    run(sys, c, s, state, None, control)
}

/// The loop: at each check the residual, the control, the tolerance and the budget, then
/// `check_every` steps and the guards.
fn run<L: ContactLaw>(
    sys: &mut System,
    c: &mut Contacts<L>,
    s: &RelaxSettings,
    mut state: RelaxState,
    energy0: Option<f64>,
    mut control: impl FnMut(&mut Check<'_, L>) -> Control,
) -> Result<Relaxed, Blowup> {
    loop {
        let residual = imbalance(sys, c);
        let converged = residual < s.tol;
        let asked = control(&mut Check {
            sys,
            contacts: c,
            state: &mut state,
            residual,
            converged,
        });
        let end = match asked {
            Control::Stop => Some(End::Stopped),
            Control::Checkpoint => Some(End::Checkpoint),
            Control::Go if converged => Some(End::Converged),
            Control::Go if state.steps >= s.max_steps => Some(End::Budget),
            Control::Go => None,
        };
        if let Some(end) = end {
            return Ok(Relaxed {
                end,
                state,
                residual,
            });
        }
        for _ in 0..s.check_every {
            match s.method {
                RelaxMethod::Fire => state.fire.step(sys, c),
                RelaxMethod::Damped(d) => verlet_step(sys, c, state.fire.dt, d),
            }
        }
        state.steps += s.check_every;
        let steps = state.steps;
        if let Some(b) =
            find_blowup(sys, steps).or_else(|| energy0.and_then(|e| energy_blowup(sys, e, steps)))
        {
            return Err(b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::fcc;
    use crate::material::Material;
    use crate::measure::frictionless_dt_crit;
    use crate::physics::Hertz;

    /// A compressed FCC crystal with its grains pushed off their sites, forces evaluated, and
    /// FIRE settings at half the stable limit.
    fn shaken() -> (System, Contacts<Hertz>, RelaxSettings) {
        let mut p = fcc(2, 1e-4, 1e-3);
        for (i, x) in p.pos.iter_mut().enumerate() {
            x.x += 1e-8 * (1.3 * i as f64).sin();
            x.y += 1e-8 * (0.7 * i as f64).cos();
        }
        let m = Material::default();
        let mut sys = System::from_packing(&p, &m, 1e-5);
        let mut c = Contacts::new(Hertz::from_material(&m));
        sys.compute_forces(&mut c, 0.0, false);
        let dt = 0.5 * frictionless_dt_crit(&sys, &c);
        let s = RelaxSettings {
            method: RelaxMethod::Fire,
            tol: 1e-9,
            max_steps: 100_000,
            dt,
            fire_dt_max: 4.0,
            check_every: 10,
        };
        (sys, c, s)
    }

    #[test]
    fn a_relaxation_ended_at_checkpoints_and_resumed_gives_the_same_bits() {
        let (mut a, mut ca, s) = shaken();
        let start = RelaxState::new(Fire::new(s.dt, s.dt * s.fire_dt_max));
        let whole = relax_from(&mut a, &mut ca, &s, start, |_| Control::Go).unwrap();
        assert_eq!(whole.end, End::Converged);
        let (mut b, mut cb, _) = shaken();
        let mut state = start;
        let mut legs = 0;
        let last = loop {
            let from = state.steps;
            let r = relax_from(&mut b, &mut cb, &s, state, |at| {
                if at.state.steps > from && at.state.steps.is_multiple_of(50) {
                    Control::Checkpoint
                } else {
                    Control::Go
                }
            })
            .unwrap();
            if r.end != End::Checkpoint {
                break r;
            }
            legs += 1;
            state = r.state;
        };
        assert!(
            legs >= 3,
            "only {legs} checkpoints in {} steps",
            whole.state.steps
        );
        assert_eq!(last, whole);
        assert_eq!(a.pos, b.pos);
    }

    #[test]
    fn the_control_stops_the_loop_and_caps_the_step() {
        let (mut sys, mut c, s) = shaken();
        let cap = 1.5 * s.dt;
        let mut seen = Vec::new();
        let out = relax(&mut sys, &mut c, &s, |at| {
            assert!(at.state.fire.dt <= cap || at.state.steps == 0);
            at.state.fire.dt_max = cap;
            seen.push(at.state.steps);
            if at.state.steps == 60 {
                Control::Stop
            } else {
                Control::Go
            }
        })
        .unwrap();
        assert_eq!((out.steps, out.converged), (60, false));
        assert_eq!(seen, [0, 10, 20, 30, 40, 50, 60]);
    }
}
