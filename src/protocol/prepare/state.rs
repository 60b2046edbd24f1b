//! What every stage of a preparation shares: the law and the system loaded from a packing, the
//! watched state, the time step, the affine scaling, the step budget and the blow-up guard.

use super::PrepareJob;
use crate::dynamics::relax::find_blowup;
use crate::io::Packing;
use crate::material::Material;
use crate::measure;
use crate::measure::frictionless_dt_crit;
use crate::physics::{timestep, Hertz};
use crate::space::order::morton_order;
use crate::system::{Contacts, System};
use nalgebra::Matrix3;
use rayon::prelude::*;

/// The frictionless Hertz law of the preparation.
pub(super) fn law(job: &PrepareJob) -> Contacts<Hertz> {
    Contacts::new(Hertz::from_material(&job.material))
}

/// The neighbour list's skin: a tenth of the larger radius, m.
pub(super) fn skin(job: &PrepareJob) -> f64 {
    0.1 * job.radii[0].max(job.radii[1])
}

/// A packing as a system at rest, with its contacts and forces evaluated, and the order in which
/// the system lists the packing's grains: Morton order, so that grains near in space are near in
/// memory (1.4x faster FIRE steps at N = 1e5 than in the order of the random gas).
pub(super) fn loaded(job: &PrepareJob, p: &Packing) -> (System, Contacts<Hertz>, Vec<usize>) {
    let order = morton_order(&p.cell, &p.pos);
    let mut sys = System::from_packing(&p.reordered(&order), &job.material, skin(job));
    let mut c = law(job);
    sys.compute_forces(&mut c, 0.0, false);
    (sys, c, order)
}

/// What a stage watches, measured every few steps.
#[derive(Debug, Clone, Copy)]
pub(super) struct Watch {
    pub(super) phi: f64,
    pub(super) pressure: f64,
    pub(super) z: f64,
    pub(super) overlap_ratio: f64,
    pub(super) imbalance: f64,
    /// Kinetic energy per grain over mean elastic energy per contact (infinite with no contacts).
    pub(super) ke_ratio: f64,
}

/// Measure what a stage watches.
pub(super) fn watch(sys: &System, c: &Contacts<Hertz>) -> Watch {
    let stress = measure::stress_tensor(sys, c);
    let (e_el, nc) = measure::normal_elastic_energy(sys, c);
    let ke = measure::kinetic_energy(sys, false) / sys.len() as f64;
    Watch {
        phi: measure::packing_fraction(sys),
        pressure: crate::plane::mean_normal(&stress, sys.dim),
        z: 2.0 * nc as f64 / sys.len() as f64,
        overlap_ratio: measure::mean_overlap_ratio(sys, c),
        imbalance: measure::imbalance(sys, c),
        ke_ratio: if nc > 0 && e_el > 0.0 {
            ke / (e_el / nc as f64)
        } else {
            f64::INFINITY
        },
    }
}

/// The stable time step: `dt_factor` of the smaller of the current stiffest contact's limit and
/// the limit estimated for contacts carrying four times the mean force at the target pressure.
pub(super) fn time_step(job: &PrepareJob, sys: &System, c: &Contacts<Hertz>, p: f64) -> f64 {
    step_for(job, frictionless_dt_crit(sys, c), p)
}

/// The stable time step for a current stable limit `dt_crit` (see `time_step`).
pub(super) fn step_for(job: &PrepareJob, dt_crit: f64, p: f64) -> f64 {
    let p = super::plane::pressure_for_step(job, p);
    job.settings.dt_factor * dt_crit.min(estimated_dt_crit_for(p, &job.material, job.radii))
}

/// The pressure the shared stages size their time step for, in the job's units (Pa; N/m in 2D).
pub(super) fn shared_step_pressure(job: &PrepareJob) -> f64 {
    super::plane::from_step_pressure(job, SHARED_STEP_PRESSURE)
}

/// The pressure the shared stages size their time step for (they do not know the target), Pa.
const SHARED_STEP_PRESSURE: f64 = 1e6;

/// The stable limit at the target pressure: mean contact force f = (4/3) pi r^2 p / (Z phi) with
/// Z = 6, phi = 0.64 (from p = Z phi f d / (6 V_grain)), times four for the stiffest contact.
pub fn estimated_dt_crit_for(p: f64, m: &Material, radii: [f64; 2]) -> f64 {
    let (rs, rl) = (radii[0].min(radii[1]), radii[0].max(radii[1]));
    let f = 4.0 * 4.0 / 3.0 * std::f64::consts::PI * rl * rl * p / (6.0 * 0.64);
    let r_star = 0.5 * rl;
    let delta = (f / (4.0 / 3.0 * m.e_star() * r_star.sqrt())).powf(2.0 / 3.0);
    let kn = 2.0 * m.e_star() * (r_star * delta).sqrt();
    let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * rs.powi(3);
    timestep::critical_step(timestep::contact_omega(kn, 0.0, mass, mass))
}

/// Isotropic affine scaling by linear strain `s` (compression positive): x -> (1 - s) x, cell too.
pub(super) fn scale(sys: &mut System, s: f64) -> anyhow::Result<()> {
    let mut f = Matrix3::identity() * (1.0 - s);
    if sys.dim == 2 {
        f[(2, 2)] = 1.0;
    }
    sys.pos.par_iter_mut().for_each(|x| *x = f * *x);
    Ok(sys.cell.deform(&f)?)
}

/// Steps between the checks of a stage (its watch, its end, the blow-up guard).
pub(super) const CHECK_EVERY: u64 = 10;

/// The error of a stage that ran out of steps.
pub(super) fn over_budget(job: &PrepareJob, what: &str, steps: u64, w: &Watch) -> anyhow::Error {
    anyhow::anyhow!(
        "{what}: no end after {steps} steps (phi {:.4}, p {:.3e} Pa, imbalance {:.2e}); raise \
         prepare.max_steps or change the rates [target {:.3e} Pa]",
        w.phi,
        w.pressure,
        w.imbalance,
        job.pressure
    )
}

/// The blow-up guard: an error naming the step and grain of a blow-up.
pub(super) fn guard(sys: &System, steps: u64) -> anyhow::Result<()> {
    match find_blowup(sys, steps) {
        Some(b) => Err(b.into()),
        None => Ok(()),
    }
}
