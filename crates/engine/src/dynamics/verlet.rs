//! Velocity Verlet with the paper's global viscous damping, Cundall's local damping (YADE's
//! `NewtonIntegrator(damping=...)`) or none.

use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How motion is damped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Damping {
    /// No damping (energy-conserving).
    None,
    /// Global viscous damping F -= gamma m v, T -= gamma I w (gamma in 1/s), as in the paper.
    Viscous {
        /// Rate gamma, 1/s.
        gamma: f64,
    },
    /// Cundall local damping: each force component is reduced by c |F| against the velocity.
    Local {
        /// Coefficient c in [0, 1).
        coefficient: f64,
    },
}

/// The damped force on one degree of freedom set (force or torque, with mass or inertia).
#[inline(always)]
fn damped(f: &Vector3<f64>, v: &Vector3<f64>, m: f64, d: Damping) -> Vector3<f64> {
    match d {
        Damping::None => *f,
        Damping::Viscous { gamma } => f - v * (gamma * m),
        Damping::Local { coefficient } => Vector3::from_fn(|k, _| {
            let s = if v[k] > 0.0 {
                1.0
            } else if v[k] < 0.0 {
                -1.0
            } else {
                0.0
            };
            f[k] - coefficient * f[k].abs() * s
        }),
    }
}

/// Half a kick: v += dt/2 F_damped / m (and the same for spins with a frictional law).
pub fn half_kick<L: ContactLaw>(sys: &mut System, dt: f64, damping: Damping) {
    let (force, mass) = (&sys.force, &sys.mass);
    if L::FRICTIONAL {
        let (torque, inertia) = (&sys.torque, &sys.inertia);
        sys.vel
            .par_iter_mut()
            .zip(sys.omega.par_iter_mut())
            .enumerate()
            .for_each(|(i, (v, w))| {
                *v += damped(&force[i], v, mass[i], damping) * (0.5 * dt / mass[i]);
                *w += damped(&torque[i], w, inertia[i], damping) * (0.5 * dt / inertia[i]);
            });
    } else {
        sys.vel.par_iter_mut().enumerate().for_each(|(i, v)| {
            *v += damped(&force[i], v, mass[i], damping) * (0.5 * dt / mass[i]);
        });
    }
}

/// Half a kick then a drift, in one pass over the grains: v += dt/2 F_damped / m, x += dt v
/// (and the half kick of the spins with a frictional law).
pub fn kick_drift<L: ContactLaw>(sys: &mut System, dt: f64, damping: Damping) {
    let (force, mass) = (&sys.force, &sys.mass);
    if L::FRICTIONAL {
        let (torque, inertia) = (&sys.torque, &sys.inertia);
        sys.vel
            .par_iter_mut()
            .zip(sys.pos.par_iter_mut())
            .zip(sys.omega.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((v, x), w))| {
                *v += damped(&force[i], v, mass[i], damping) * (0.5 * dt / mass[i]);
                *x += *v * dt;
                *w += damped(&torque[i], w, inertia[i], damping) * (0.5 * dt / inertia[i]);
            });
    } else {
        sys.vel
            .par_iter_mut()
            .zip(sys.pos.par_iter_mut())
            .enumerate()
            .for_each(|(i, (v, x))| {
                *v += damped(&force[i], v, mass[i], damping) * (0.5 * dt / mass[i]);
                *x += *v * dt;
            });
    }
}

/// One velocity-Verlet step at fixed cell; forces must be current on entry and are on exit.
pub fn verlet_step<L: ContactLaw>(
    sys: &mut System,
    c: &mut Contacts<L>,
    dt: f64,
    damping: Damping,
) {
    kick_drift::<L>(sys, dt, damping);
    sys.compute_forces(c, dt, true);
    half_kick::<L>(sys, dt, damping);
}
