//! The stress test's dynamical checks: undamped runs around the stable time step, and the cell
//! list and its skin against a brute-force contact search after grains have moved.

use crate::dynamics::fire::FIRE_DT_MAX;
use crate::dynamics::{relax, Control, Damping, RelaxMethod, RelaxSettings};
use crate::io::Packing;
use crate::material::Material;
use crate::measure::frictionless_dt_crit;
use crate::measure::{self, kinetic_energy, normal_elastic_energy};
use crate::physics::Hertz;
use crate::space::brute_force;
use crate::system::{Contacts, System};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use std::collections::BTreeSet;

/// How an undamped run at a given time step went.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRun {
    /// The stable limit of the stiffest contact, s.
    pub dt_crit: f64,
    /// Steps run (up to the blow-up).
    pub steps: u64,
    /// Largest |E - E0| / E0 over the checks (every 10 steps).
    pub max_energy_error: f64,
    /// The blow-up guard's message, when it stopped the run.
    pub blowup: Option<String>,
}

/// A static packing set moving: random velocities with kinetic energy `ke_fraction` of its elastic
/// energy, then `steps` undamped velocity-Verlet steps at `factor` times the stable limit, under
/// the relaxation's blow-up guard (non-finite state, or kinetic energy above ten times the start).
pub fn undamped_run(p: &Packing, m: &Material, factor: f64, steps: u64) -> StepRun {
    let mut sys = System::from_packing(p, m, 0.1 * p.max_radius());
    let mut c = Contacts::new(Hertz::from_material(m));
    sys.compute_forces(&mut c, 0.0, false);
    let dt_crit = frictionless_dt_crit(&sys, &c);
    let (e_el, _) = normal_elastic_energy(&sys, &c);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for v in sys.vel.iter_mut() {
        *v = Vector3::new(rng.gen(), rng.gen(), rng.gen()) - Vector3::repeat(0.5);
    }
    let scale = (0.01 * e_el / kinetic_energy(&sys, false)).sqrt();
    sys.vel.iter_mut().for_each(|v| *v *= scale);
    let e0 = kinetic_energy(&sys, false) + e_el;
    let settings = RelaxSettings {
        method: RelaxMethod::Damped(Damping::None),
        tol: 0.0,
        max_steps: steps,
        dt: factor * dt_crit,
        fire_dt_max: 1.0,
        check_every: 10,
    };
    let mut max_err: f64 = 0.0;
    let out = relax(&mut sys, &mut c, &settings, |at| {
        let e = kinetic_energy(at.sys, false) + normal_elastic_energy(at.sys, at.contacts).0;
        max_err = max_err.max((e / e0 - 1.0).abs());
        Control::Go
    });
    match out {
        Ok(o) => StepRun {
            dt_crit,
            steps: o.steps,
            max_energy_error: max_err,
            blowup: None,
        },
        Err(b) => StepRun {
            dt_crit,
            steps: b.step,
            max_energy_error: max_err,
            blowup: Some(b.to_string()),
        },
    }
}

/// The cell list against brute force after grains have moved.
#[derive(Debug, Clone, PartialEq)]
pub struct ListCheck {
    /// Contacts the engine's list found.
    pub list_contacts: usize,
    /// Contacts the O(N^2) search found.
    pub brute_contacts: usize,
    /// Pairs in one set and not the other.
    pub mismatched: usize,
    /// Largest |F_engine - F_brute| per grain over the mean contact force.
    pub force_error: f64,
    /// Neighbor-list builds during the run.
    pub builds: u64,
}

/// Strain a packing affinely by `eps`, relax it frictionless by FIRE for up to `steps` (the list
/// kept across the motion, rebuilt only when its skin says so), then compare its contacts and
/// per-grain forces with the brute-force search on the final positions.
pub fn list_after_motion(p: &Packing, m: &Material, eps: &Matrix3<f64>, steps: u64) -> ListCheck {
    let mut sys = System::from_packing(p, m, 0.1 * p.max_radius());
    let mut c = Contacts::new(Hertz::from_material(m));
    sys.compute_forces(&mut c, 0.0, false);
    let builds0 = sys.nl.builds;
    let dt = 0.5 * frictionless_dt_crit(&sys, &c);
    let _ = sys.affine_strain(&mut c, eps);
    let settings = RelaxSettings {
        method: RelaxMethod::Fire,
        tol: 1e-10,
        max_steps: steps,
        dt,
        fire_dt_max: FIRE_DT_MAX,
        check_every: 10,
    };
    let _ = relax(&mut sys, &mut c, &settings, |_| Control::Go);
    let listed: BTreeSet<(usize, usize)> = measure::contact_pairs(&sys, &c)
        .into_iter()
        .map(|(i, j)| (i.min(j), i.max(j)))
        .collect();
    let brute: BTreeSet<(usize, usize)> =
        brute_force::touching_pairs(&sys.pos, &sys.radius, &sys.cell)
            .into_iter()
            .map(|(i, j, _)| (i, j))
            .collect();
    let forces = brute_force::hertz_forces(&sys.pos, &sys.radius, &sys.cell, m.e_star());
    let fc = measure::mean_contact_force(&c);
    let force_error = sys
        .force
        .iter()
        .zip(&forces)
        .map(|(a, b)| (a - b).norm() / fc)
        .fold(0.0, f64::max);
    ListCheck {
        list_contacts: listed.len(),
        brute_contacts: brute.len(),
        mismatched: listed.symmetric_difference(&brute).count(),
        force_error,
        builds: sys.nl.builds - builds0,
    }
}
