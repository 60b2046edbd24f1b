//! Hertz-Mindlin with an incremental tangential spring and Coulomb sliding (the paper's law):
//! the Hertz normal force and dF_t = alpha 8 G* sqrt(R* delta) d(xi), |F_t| <= mu_f F_n, the
//! spring of [`Frictional`] with Mindlin's stiffness.

use super::{Frictional, Hertz, TangentialStiffness};
use crate::material::Material;

/// Mindlin's tangential stiffness k_t = kt_coef sqrt(R* delta), which grows as the contact radius.
#[derive(Debug, Clone, Copy)]
pub struct Mindlin {
    /// alpha 8 G*, Pa.
    pub kt_coef: f64,
}

impl TangentialStiffness for Mindlin {
    #[inline(always)]
    fn stiffness(&self, delta: f64, r_star: f64) -> f64 {
        self.kt_coef * (r_star * delta).sqrt()
    }
}

/// Hertz normal force with an incremental Mindlin tangential spring.
pub type HertzMindlin = Frictional<Hertz, Mindlin>;

impl HertzMindlin {
    /// The law of a grain material with tangential stiffness ratio `alpha` (1 is Mindlin's,
    /// 0 no tangential spring) and Coulomb coefficient `friction`: E* = G / (1 - nu),
    /// k_t = alpha 8 G* sqrt(R* delta) with G* = G / (2 (2 - nu)).
    pub fn from_material(m: &Material, alpha: f64, friction: f64) -> Self {
        HertzMindlin {
            normal: Hertz::from_material(m),
            tangential: Mindlin {
                kt_coef: alpha * 8.0 * m.g_star(),
            },
            friction,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::{ContactLaw, Geometry};
    use nalgebra::Vector3;

    /// Glass-like constants: E* and alpha 8 G* at alpha = 1 (nu = 0.2, G = 29 GPa).
    fn law(friction: f64) -> HertzMindlin {
        let (g, nu) = (29e9, 0.2);
        HertzMindlin {
            normal: Hertz {
                e_star: g / (1.0 - nu),
            },
            tangential: Mindlin {
                kt_coef: 8.0 * g / (2.0 - nu),
            },
            friction,
        }
    }

    fn geometry(n: Vector3<f64>) -> Geometry {
        Geometry {
            n: n.normalize(),
            delta: 1e-7,
            r_star: 5e-5,
        }
    }

    #[test]
    fn a_displacement_loads_the_spring_by_k_t_times_its_tangential_part() {
        let (hm, geo) = (law(0.3), geometry(Vector3::x()));
        let k_t = hm.tangential.kt_coef * (geo.r_star * geo.delta).sqrt();
        let f_n = hm.normal_force(geo.delta, geo.r_star);
        let mut ft = Vector3::zeros();
        // the normal part of the displacement does not load the tangential spring
        let du = Vector3::new(3e-12, 2e-12, -1e-12);
        let (f, slid) = hm.tangential(&mut ft, &geo, &du, 0.0, f_n);
        assert!(!slid);
        let want = Vector3::new(0.0, 2e-12, -1e-12) * k_t;
        assert!((f - want).norm() <= 1e-15 * want.norm(), "{f} != {want}");
        assert_eq!(f, ft);
        // increments add: a second equal step doubles the force
        let (f2, _) = hm.tangential(&mut ft, &geo, &du, 0.0, f_n);
        assert!((f2 - want * 2.0).norm() <= 1e-15 * want.norm());
    }

    #[test]
    fn the_force_is_capped_at_coulomb_along_the_displacement() {
        let (hm, geo) = (law(0.3), geometry(Vector3::z()));
        let f_n = hm.normal_force(geo.delta, geo.r_star);
        let mut ft = Vector3::zeros();
        let du = Vector3::new(3e-6, -4e-6, 0.0);
        let (f, slid) = hm.tangential(&mut ft, &geo, &du, 0.0, f_n);
        assert!(slid);
        assert!((f.norm() / (0.3 * f_n) - 1.0).abs() < 1e-14);
        assert!((f.normalize() - du.normalize()).norm() < 1e-14);
        // frictionless: no tangential force at all
        let mut ft0 = Vector3::zeros();
        let (f0, _) = law(0.0).tangential(&mut ft0, &geo, &du, 0.0, f_n);
        assert_eq!(f0, Vector3::zeros());
    }

    #[test]
    fn the_stored_force_is_carried_into_the_new_tangent_plane_with_its_magnitude() {
        let hm = law(0.3);
        let f_n = hm.normal_force(1e-7, 5e-5);
        let stored = Vector3::new(0.0, 3e-4, 4e-4);
        // the normal turns by 0.1 rad in the x-y plane: the force is projected and rescaled
        let geo = geometry(Vector3::new(0.1f64.cos(), 0.1f64.sin(), 0.0));
        let mut ft = stored;
        let (f, slid) = hm.tangential(&mut ft, &geo, &Vector3::zeros(), 0.0, f_n);
        assert!(!slid);
        assert!((f.norm() / stored.norm() - 1.0).abs() < 1e-14);
        assert!(f.dot(&geo.n).abs() < 1e-16 * f.norm());
        // a twist about the normal turns it by 2 atan(twist / 2), magnitude kept
        let geo = geometry(Vector3::x());
        let twist = 0.02;
        let mut ft = stored;
        let (f, _) = hm.tangential(&mut ft, &geo, &Vector3::zeros(), twist, f_n);
        assert!((f.norm() / stored.norm() - 1.0).abs() < 1e-14);
        let angle = stored.cross(&f).dot(&geo.n).atan2(stored.dot(&f));
        assert!(
            (angle - 2.0 * (0.5 * twist).atan()).abs() < 1e-14,
            "{angle}"
        );
    }
}
