//! Relaxation at fixed cell to static equilibrium, by damped dynamics or FIRE, with a stopping
//! rule on the force-imbalance ratio and a guard that stops a blow-up with the step and grain.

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

/// Relax at fixed cell from the current state (forces are evaluated first). `observe` is called
/// after every check with the step number.
pub fn relax<L: ContactLaw>(
    sys: &mut System,
    c: &mut Contacts<L>,
    s: &RelaxSettings,
    mut observe: impl FnMut(u64, &System, &Contacts<L>),
) -> Result<RelaxOutcome, Blowup> {
    sys.compute_forces(c, s.dt, false);
    let mut residual = imbalance(sys, c);
    // Damping only removes energy: kinetic energy above ten times the energy at the start (normal
    // springs plus motion; tangential springs hold less than the normal ones) is a blow-up.
    let energy0 = kinetic_energy(sys, L::FRICTIONAL) + normal_elastic_energy(sys, c).0;
    observe(0, sys, c);
    let mut fire = Fire::new(s.dt, s.dt * s.fire_dt_max);
    let mut steps = 0;
    while residual >= s.tol && steps < s.max_steps {
        for _ in 0..s.check_every {
            match s.method {
                RelaxMethod::Fire => fire.step(sys, c),
                RelaxMethod::Damped(d) => verlet_step(sys, c, s.dt, d),
            }
        }
        steps += s.check_every;
        if let Some(b) = find_blowup(sys, steps).or_else(|| energy_blowup(sys, energy0, steps)) {
            return Err(b);
        }
        residual = imbalance(sys, c);
        observe(steps, sys, c);
    }
    Ok(RelaxOutcome {
        steps,
        residual,
        converged: residual < s.tol,
    })
}
