//! The stable time step of a state from its stiffest current contact.

use crate::physics::{timestep, ContactLaw};
use crate::system::{Contacts, System};
use rayon::prelude::*;

/// The stable step of a frictionless law (Hertz or Hooke) for the current contacts of `sys`
/// (forces current).
/// A parallel maximum: the same bits on any number of threads.
pub fn frictionless_dt_crit<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> f64 {
    let w = (0..c.pair_count())
        .into_par_iter()
        .filter(|&k| c.pair_force(k).norm_squared() > 0.0)
        .map(|k| {
            let t = sys.touch(k);
            let kn = c.law.normal_stiffness(t.delta, t.r_star);
            timestep::contact_omega(kn, 0.0, sys.mass[t.i], sys.mass[t.j])
        })
        .reduce(|| 0.0, f64::max);
    if w > 0.0 {
        timestep::critical_step(w)
    } else {
        f64::INFINITY
    }
}
