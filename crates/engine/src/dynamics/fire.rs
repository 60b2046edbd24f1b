//! FIRE (Bitzek, Koskinen, Gähler, Moseler, Gumbsch, PRL 97, 170201, 2006): damped dynamics that
//! steers the velocity along the force while the power F.v (plus T.w) is positive, grows the step
//! and stops dead when it turns negative. Velocity Verlet underneath.

use super::verlet::{half_kick, kick_drift, Damping};
use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use rayon::prelude::*;

/// FIRE's largest step as a multiple of the base step (half the stable limit): twice the stable
/// limit of the stiffest contact, which that limit's margin (it assumes 12 such contacts on a
/// grain) still integrates stably; 10x, the textbook value, blows up a frictionless packing.
pub const FIRE_DT_MAX: f64 = 4.0;

/// FIRE state and parameters (the paper's defaults); serialisable so a checkpoint can hold it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fire {
    /// Current step, s.
    pub dt: f64,
    /// Largest step, s.
    pub dt_max: f64,
    /// Current mixing parameter.
    pub alpha: f64,
    /// Mixing parameter at a restart.
    pub alpha_start: f64,
    /// Steps with positive power before the step may grow.
    pub n_min: u32,
    /// Step growth factor.
    pub f_inc: f64,
    /// Step shrink factor at a restart.
    pub f_dec: f64,
    /// Mixing decay factor.
    pub f_alpha: f64,
    n_positive: u32,
    /// Restarts so far (power turned negative).
    pub restarts: u64,
}

impl Fire {
    /// FIRE starting at `dt`, growing up to `dt_max`.
    pub fn new(dt: f64, dt_max: f64) -> Self {
        Fire {
            dt,
            dt_max,
            alpha: 0.1,
            alpha_start: 0.1,
            n_min: 5,
            f_inc: 1.1,
            f_dec: 0.5,
            f_alpha: 0.99,
            n_positive: 0,
            restarts: 0,
        }
    }

    /// One FIRE step; forces must be current on entry and are on exit.
    pub fn step<L: ContactLaw>(&mut self, sys: &mut System, c: &mut Contacts<L>) {
        let mut power: f64 = sys.force.iter().zip(&sys.vel).map(|(f, v)| f.dot(v)).sum();
        if L::FRICTIONAL {
            power += sys
                .torque
                .iter()
                .zip(&sys.omega)
                .map(|(t, w)| t.dot(w))
                .sum::<f64>();
        }
        if power > 0.0 {
            let a = self.alpha;
            mix(&mut sys.vel, &sys.force, a);
            if L::FRICTIONAL {
                mix(&mut sys.omega, &sys.torque, a);
            }
            self.n_positive += 1;
            if self.n_positive > self.n_min {
                self.dt = (self.dt * self.f_inc).min(self.dt_max);
                self.alpha *= self.f_alpha;
            }
        } else {
            sys.vel.par_iter_mut().for_each(|v| v.fill(0.0));
            if L::FRICTIONAL {
                sys.omega.par_iter_mut().for_each(|w| w.fill(0.0));
            }
            self.dt *= self.f_dec;
            self.alpha = self.alpha_start;
            self.n_positive = 0;
            self.restarts += 1;
        }
        let dt = self.dt;
        kick_drift::<L>(sys, dt, Damping::None);
        sys.compute_forces(c, dt, true);
        half_kick::<L>(sys, dt, Damping::None);
    }
}

/// v <- (1 - a) v + a |v| F/|F|, with the norms over the whole system.
fn mix(v: &mut [nalgebra::Vector3<f64>], f: &[nalgebra::Vector3<f64>], a: f64) {
    let vn: f64 = v.iter().map(|x| x.norm_squared()).sum::<f64>().sqrt();
    let fn_: f64 = f.iter().map(|x| x.norm_squared()).sum::<f64>().sqrt();
    if fn_ == 0.0 {
        return;
    }
    let scale = a * vn / fn_;
    v.par_iter_mut()
        .zip(f.par_iter())
        .for_each(|(x, g)| *x = *x * (1.0 - a) + g * scale);
}
