//! A survey of a packing's contacts: how many, how deep, how stiff under the run's law. It sets
//! the strain amplitude (`--strain auto`, geometric: a fraction of the mean overlap ratio, for any
//! law) and the time step (from the stiffest contact of the law) for every code.

use crate::material::Material;
use crate::measure;
use crate::packing::Packing;
use crate::physics::{timestep, ContactLaw, Hertz, Law, WithLaw};
use crate::system::{Contacts, System};

/// Contact statistics of a packing.
#[derive(Debug, Clone, Copy)]
pub struct Survey {
    /// Touching pairs.
    pub contacts: usize,
    /// Mean delta / (r_i + r_j) over touching pairs.
    pub mean_overlap_ratio: f64,
    /// Smallest delta / (r_i + r_j) over touching pairs (0 without contacts).
    pub min_overlap_ratio: f64,
    /// delta / (r_i + r_j) averaged with the law's tangential stiffness as weight (0 for a
    /// frictionless law): the relative size of an error delta in a tangential lever arm.
    pub tangential_overlap_ratio: f64,
    /// Largest contact frequency (translational or rolling) under the law with its alpha.
    pub omega_max: f64,
    /// Stable step limit from the stiffest contact, s.
    pub dt_crit: f64,
}

/// Survey a packing for a tangential multiplier `alpha` under the paper's law.
pub fn survey(p: &Packing, m: &Material, alpha: f64) -> Survey {
    survey_law(p, m, &Law::HertzMindlin, alpha)
}

/// Survey a packing under a law with tangential multiplier `alpha`: the contacts are found with
/// the frictionless normal law, the stiffnesses k_n, k_t of each from `law` itself (constants for
/// a linear law, sqrt(R* delta) for Hertz-Mindlin).
pub fn survey_law(p: &Packing, m: &Material, law: &Law, alpha: f64) -> Survey {
    law.with(m, alpha, 1.0, Surveyed { p, m })
}

struct Surveyed<'a> {
    p: &'a Packing,
    m: &'a Material,
}

impl WithLaw for Surveyed<'_> {
    type Out = Survey;
    fn run<L: ContactLaw + Copy + 'static>(self, law: L) -> Survey {
        let (p, m) = (self.p, self.m);
        let mut sys = System::from_packing(p, m, 0.1 * p.max_radius());
        let mut c = Contacts::new(Hertz::from_material(m));
        sys.compute_forces(&mut c, 0.0, false);
        let mut omega_max: f64 = 0.0;
        let (mut kt_ratio, mut kt_sum, mut min_ratio) = (0.0, 0.0, f64::INFINITY);
        for t in sys.touching(&c) {
            let kn = law.normal_stiffness(t.delta, t.r_star);
            let kt = law.tangential_stiffness(t.delta, t.r_star);
            let ratio = t.delta / (sys.radius[t.i] + sys.radius[t.j]);
            min_ratio = min_ratio.min(ratio);
            kt_ratio += kt * ratio;
            kt_sum += kt;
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
            min_overlap_ratio: if min_ratio.is_finite() {
                min_ratio
            } else {
                0.0
            },
            tangential_overlap_ratio: if kt_sum > 0.0 { kt_ratio / kt_sum } else { 0.0 },
            omega_max,
            dt_crit: if omega_max > 0.0 {
                timestep::critical_step(omega_max)
            } else {
                f64::INFINITY
            },
        }
    }
}

/// The automatic strain amplitude: 1e-3 of the mean overlap ratio, so that no contact opens and
/// the response stays linear at every pressure (for a linear law the contacts that open or close
/// are the only nonlinearity, and they too scale with the overlap).
pub fn auto_strain(s: &Survey) -> f64 {
    1e-3 * s.mean_overlap_ratio
}

/// The automatic strain amplitude under `law`. Hertz-Mindlin: [`auto_strain`] (its
/// nonlinearity, delta^(3/2) at every contact, is of relative size e / overlap ratio). A linear
/// law (hooke) is exactly linear while no contact opens, closes or slides, and a contact opens
/// first where its overlap is smallest: the affine step changes each overlap by e (n . eps n)
/// (r_i + r_j) with |n . eps n| <= 1 for the three tests, so e = half the smallest overlap ratio
/// opens none (the other half left to the relaxation's non-affine motion). It is kept between
/// 1e-4 of the mean overlap ratio, below which a relaxation to imbalance 1e-8 (validate's `--tol`)
/// leaves an error above 1e-4 of the response (the affine step's force imbalance is about e /
/// mean overlap ratio, and the relaxation removes all but residual / that of it), and
/// [`auto_strain`], the Hertz amplitude.
pub fn auto_strain_law(s: &Survey, law: &Law) -> f64 {
    match law {
        Law::HertzMindlin => auto_strain(s),
        Law::Hooke { .. } => {
            (0.5 * s.min_overlap_ratio).clamp(1e-4 * s.mean_overlap_ratio, auto_strain(s))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_linear_laws_strain_is_half_the_smallest_overlap_within_its_bounds() {
        let at = |min_overlap_ratio: f64| Survey {
            contacts: 10,
            mean_overlap_ratio: 1e-3,
            min_overlap_ratio,
            tangential_overlap_ratio: 1e-3,
            omega_max: 1.0,
            dt_crit: 1.0,
        };
        let hooke = Law::Hooke { kn: 1e5, kt: 3e4 };
        assert_eq!(auto_strain_law(&at(4e-7), &hooke), 2e-7);
        // a pair at the edge of touching: the relaxation floor, 1e-4 of the mean
        assert_eq!(auto_strain_law(&at(1e-16), &hooke), 1e-4 * 1e-3);
        // every overlap large: no more than Hertz's amplitude
        assert_eq!(auto_strain_law(&at(1e-3), &hooke), 1e-3 * 1e-3);
        assert_eq!(auto_strain_law(&at(4e-7), &Law::HertzMindlin), 1e-3 * 1e-3);
    }
}
