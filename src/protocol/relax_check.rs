//! What makes a relaxed modulus trustworthy, shared by crossdem's runs and the reference codes'
//! parsed results: a watch over one relaxation (contacts that opened, closed or slid at any check,
//! not only at the end; the rise of the mechanical energy above its start, which a relaxation at
//! fixed cell can only lose), and the physical checks on the moduli (a relaxed modulus above its
//! affine value, or a negative one with friction, is a failure). See `docs/fire_friction.md`.

use crate::compare::{ModuliResult, ModuliSet};
use crate::measure::{kinetic_energy, normal_elastic_energy};
use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use serde_json::{json, Value};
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
        for (k, f) in c.pair_force.iter().enumerate() {
            if f.norm_squared() == 0.0 {
                continue;
            }
            let p = &sys.nl.pairs[k];
            let (ri, rj) = (sys.radius[p.i as usize], sys.radius[p.j as usize]);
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
    for (k, f) in c.pair_force.iter().enumerate() {
        if f.norm_squared() == 0.0 {
            continue;
        }
        let p = &sys.nl.pairs[k];
        let key = (p.i as usize, p.j as usize);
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

/// The physical checks on a result's moduli: a relaxed modulus above its affine value (by more
/// than the pressure: the pre-stress terms of the Cauchy stress are of order p), or, with friction
/// (alpha > 0), a relaxed modulus below -p. Each failure as a sentence.
pub fn physical_failures(r: &ModuliResult) -> Vec<String> {
    let slack = r.pressure.abs();
    let named = |m: &ModuliSet| {
        [
            ("M", m.m),
            ("K", m.k),
            ("mu_pure_shear", m.mu_pure_shear),
            ("mu_biaxial", m.mu_biaxial),
        ]
    };
    let mut out = Vec::new();
    for ((name, rel), (_, aff)) in named(&r.moduli.relaxed)
        .into_iter()
        .zip(named(&r.moduli.affine))
    {
        let (Some(rel), Some(aff)) = (rel, aff) else {
            continue;
        };
        if !rel.is_finite() {
            out.push(format!("relaxed {name} is {rel}"));
        } else if rel > aff + slack {
            out.push(format!(
                "relaxed {name} {rel:.4e} Pa is above its affine value {aff:.4e} Pa (relaxation \
                 can only soften)"
            ));
        } else if r.alpha > 0.0 && rel < -slack {
            out.push(format!(
                "relaxed {name} {rel:.4e} Pa is negative with friction (alpha {})",
                r.alpha
            ));
        }
    }
    out
}

/// Record the verdict in a result: `failures` (the physical checks' sentences and the caller's
/// own `reasons`) and `converged`, true only when `reached` (every relaxation reached its
/// tolerance) and nothing failed. Keys are added, none renamed (`crossdem.moduli.v1`).
pub fn record_verdict(r: &mut ModuliResult, reached: bool, reasons: Vec<String>) {
    let mut failures = reasons;
    failures.extend(physical_failures(r));
    let ok = reached && failures.is_empty();
    r.extra.insert("converged".into(), Value::Bool(ok));
    r.extra.insert("failures".into(), json!(failures));
}

/// The failures a result records (empty when none, or for a result written before the key).
pub fn failures(r: &ModuliResult) -> Vec<String> {
    r.extra
        .get("failures")
        .and_then(|v| v.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default()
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

    #[test]
    fn relaxed_above_affine_or_negative_with_friction_fails_the_verdict() {
        let text = include_str!("../../reference_inputs/golden/fcc.json");
        let good = ModuliResult::from_json(text).unwrap();
        assert!(physical_failures(&good).is_empty());
        let mut r = good.clone();
        r.moduli.relaxed.k = Some(2.0 * good.moduli.affine.k.unwrap());
        r.moduli.relaxed.mu_biaxial = Some(-1e8);
        record_verdict(&mut r, true, Vec::new());
        assert_eq!(r.extra["converged"], false);
        let why = failures(&r).join("; ");
        assert!(
            why.contains("relaxed K") && why.contains("above its affine"),
            "{why}"
        );
        assert!(
            why.contains("mu_biaxial") && why.contains("negative"),
            "{why}"
        );
    }
}
