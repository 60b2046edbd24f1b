//! A survey of a packing's contacts under the frictionless Hertz law: how many, how deep, how stiff.
//! It sets the strain amplitude (`--strain auto`) and the time step for every code.

use crate::material::Material;
use crate::measure;
use crate::packing::Packing;
use crate::physics::{timestep, ContactLaw, Hertz};
use crate::system::{Contacts, System};

/// Contact statistics of a packing.
#[derive(Debug, Clone, Copy)]
pub struct Survey {
    /// Touching pairs.
    pub contacts: usize,
    /// Mean delta / (r_i + r_j) over touching pairs.
    pub mean_overlap_ratio: f64,
    /// Largest contact frequency (translational or rolling) with tangential stiffness alpha 8 G* a.
    pub omega_max: f64,
    /// Stable step limit from the stiffest contact, s.
    pub dt_crit: f64,
}

/// Survey a packing for a tangential multiplier `alpha`.
pub fn survey(p: &Packing, m: &Material, alpha: f64) -> Survey {
    let mut sys = System::from_packing(p, m, 0.1 * p.max_radius());
    let law = Hertz::from_material(m);
    let mut c = Contacts::new(law);
    sys.compute_forces(&mut c, 0.0, false);
    let mut omega_max: f64 = 0.0;
    let kt_coef = alpha * 8.0 * m.g_star();
    for t in sys.touching(&c) {
        let kn = law.normal_stiffness(t.delta, t.r_star);
        let kt = kt_coef * (t.r_star * t.delta).sqrt();
        omega_max = omega_max.max(timestep::contact_omega(
            kn,
            kt,
            sys.mass[t.i],
            sys.mass[t.j],
        ));
    }
    let contacts = measure::contact_pairs(&sys, &c).len();
    Survey {
        contacts,
        mean_overlap_ratio: measure::mean_overlap_ratio(&sys, &c),
        omega_max,
        dt_crit: if omega_max > 0.0 {
            timestep::critical_step(omega_max)
        } else {
            f64::INFINITY
        },
    }
}

/// The automatic strain amplitude: 1e-3 of the mean overlap ratio, so that no contact opens and
/// the Hertz response stays linear at every pressure.
pub fn auto_strain(s: &Survey) -> f64 {
    1e-3 * s.mean_overlap_ratio
}
