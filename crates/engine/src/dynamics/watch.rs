//! A watch over one relaxation at fixed cell: the contacts that opened, closed or slid at any check
//! (not only at the end), and the rise of the mechanical energy above its start, which a
//! relaxation can only lose (a rise means the integration fed energy in: a step above the stable
//! limit). See `docs/fire_friction.md`; the checks on the resulting moduli are in
//! `crossdem_compare::verdict`.

use crate::measure::{kinetic_energy, normal_elastic_energy};
use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use std::collections::HashSet;

/// An energy rise above this fraction of the energy the relaxation has to release (the affine
/// step's second-order work plus what it did release) means the dynamics fed energy in: an
/// integration above its stable step, not a relaxation. Measured stable runs never rise at all.
pub const ENERGY_RISE_LIMIT: f64 = 0.1;

/// Kinetic energy (with spins for a frictional law) plus the elastic energy of the normal springs
/// and of the tangential springs (|F_t|^2 / 2 k_t), J.
pub fn mechanical_energy<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> f64 {
    let mut e = kinetic_energy(sys, L::FRICTIONAL) + normal_elastic_energy(sys, c).0;
    if L::FRICTIONAL {
        for (k, f) in c.pair_forces().enumerate() {
            if f.norm_squared() == 0.0 {
                continue;
            }
            let p = &sys.nl.pairs[k];
            let (ri, rj) = (sys.radius[p.i as usize], sys.radius[p.j() as usize]);
            let d = sys.separation(k);
            let n = d / d.norm();
            let f_t = f + n * (-f.dot(&n));
            let k_t = c
                .law
                .tangential_stiffness(ri + rj - d.norm(), ri * rj / (ri + rj));
            if k_t > 0.0 {
                e += 0.5 * f_t.norm_squared() / k_t;
            }
        }
    }
    e
}

/// A pair of grain indices.
type Pair = (usize, usize);

/// Touching pairs and, of them, those whose tangential force sits at the Coulomb cap (to 1e-9
/// relative).
fn touching_and_sliding<L: ContactLaw>(
    sys: &System,
    c: &Contacts<L>,
) -> (HashSet<Pair>, Vec<Pair>) {
    let (mut touching, mut sliding) = (HashSet::new(), Vec::new());
    for (k, f) in c.pair_forces().enumerate() {
        if f.norm_squared() == 0.0 {
            continue;
        }
        let p = &sys.nl.pairs[k];
        let key = (p.i as usize, p.j() as usize);
        touching.insert(key);
        if L::FRICTIONAL {
            let d = sys.separation(k);
            let n = d / d.norm();
            let f_n = -f.dot(&n);
            let f_t = (f + n * f_n).norm();
            if f_t > 0.0 && f_t >= (1.0 - 1e-9) * c.law.friction_cap(f_n) {
                sliding.push(key);
            }
        }
    }
    (touching, sliding)
}

/// Contact events and the energy over one relaxation, fed at every check.
#[derive(Debug, Clone)]
pub struct Watch {
    base: HashSet<Pair>,
    opened: HashSet<Pair>,
    closed: HashSet<Pair>,
    slid: HashSet<Pair>,
    energy0: Option<f64>,
    energy_now: f64,
    rise: f64,
}

impl Watch {
    /// A watch against the reference state's touching pairs.
    pub fn new(base_pairs: &[Pair]) -> Self {
        Watch {
            base: base_pairs.iter().copied().collect(),
            opened: HashSet::new(),
            closed: HashSet::new(),
            slid: HashSet::new(),
            energy0: None,
            energy_now: 0.0,
            rise: 0.0,
        }
    }

    /// Record the state at one check (the first call sets the starting energy).
    pub fn observe<L: ContactLaw>(&mut self, sys: &System, c: &Contacts<L>) {
        let (now, sliding) = touching_and_sliding(sys, c);
        self.opened.extend(self.base.difference(&now));
        self.closed.extend(now.difference(&self.base));
        self.slid.extend(sliding);
        let e = mechanical_energy(sys, c);
        let e0 = *self.energy0.get_or_insert(e);
        self.energy_now = e;
        self.rise = self.rise.max(e - e0);
    }

    /// Reference contacts that were open at any check.
    pub fn opened(&self) -> usize {
        self.opened.len()
    }

    /// New contacts that touched at any check.
    pub fn closed(&self) -> usize {
        self.closed.len()
    }

    /// Contacts at the Coulomb cap at any check.
    pub fn slid(&self) -> usize {
        self.slid.len()
    }

    /// The largest rise of the mechanical energy above its start, J.
    pub fn energy_rise(&self) -> f64 {
        self.rise
    }

    /// Why the relaxation did not end where it started from, if it did not: the energy rose by
    /// more than [`ENERGY_RISE_LIMIT`] of `released_scale` (J) plus what it did release.
    pub fn drift(&self, released_scale: f64) -> Option<String> {
        let released = (self.energy0.unwrap_or(0.0) - self.energy_now).max(0.0);
        let scale = released_scale.abs() + released;
        (self.rise > ENERGY_RISE_LIMIT * scale || (scale == 0.0 && self.rise > 0.0)).then(|| {
            format!(
                "the energy rose by {:.3e} J during the relaxation ({:.1e} of the {:.3e} J it \
                 had to release): the dynamics fed energy in and ended in another state",
                self.rise,
                self.rise / scale,
                scale
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_watch_reports_a_rise_of_energy_as_drift_and_a_fall_as_none() {
        let mut w = Watch::new(&[]);
        w.energy0 = Some(1.0);
        w.energy_now = 0.9;
        assert!(w.drift(0.0).is_none());
        w.rise = 0.5;
        w.energy_now = 1.2;
        let why = w.drift(1e-3).expect("a rise of half a joule is drift");
        assert!(why.contains("energy rose"), "{why}");
    }
}
