//! The linear spring law `hooke` (LAMMPS `gran/hooke/history`, LIGGGHTS `hooke/stiffness`, YADE
//! `FrictPhys` with `Law2_ScGeom_FrictPhys_CundallStrack`): F_n = k_n delta, and an incremental
//! tangential spring dF_t = alpha k_t d(xi) with Coulomb cap |F_t| <= mu_f F_n: the spring of
//! [`Frictional`], as in [`super::HertzMindlin`] (the same lever arms, the same transport), with a
//! constant stiffness. alpha scales k_t as it scales the Mindlin stiffness: alpha = 1 is the given
//! k_t, alpha = 0 no tangential spring ([`Hooke`], without history). k_n and k_t are constants,
//! N/m: no material constant enters the forces (the material gives the grains' masses only).

use super::{ContactLaw, Frictional, TangentialStiffness};

/// The linear normal spring alone; no history, no torques.
#[derive(Debug, Clone, Copy)]
pub struct Hooke {
    /// Normal stiffness k_n, N/m.
    pub kn: f64,
}

/// A constant tangential stiffness.
#[derive(Debug, Clone, Copy)]
pub struct LinearTangential {
    /// Tangential stiffness alpha k_t, N/m.
    pub kt: f64,
}

/// The linear normal spring with an incremental tangential spring and Coulomb sliding.
pub type HookeHistory = Frictional<Hooke, LinearTangential>;

impl HookeHistory {
    /// The law with normal stiffness `kn`, tangential stiffness `alpha kt` (N/m) and Coulomb
    /// coefficient `friction`.
    pub fn new(kn: f64, kt: f64, alpha: f64, friction: f64) -> Self {
        HookeHistory {
            normal: Hooke { kn },
            tangential: LinearTangential { kt: alpha * kt },
            friction,
        }
    }
}

impl ContactLaw for Hooke {
    type History = ();
    const FRICTIONAL: bool = false;
    #[inline(always)]
    fn normal_force(&self, delta: f64, _: f64) -> f64 {
        self.kn * delta
    }
    #[inline]
    fn normal_stiffness(&self, _: f64, _: f64) -> f64 {
        self.kn
    }
}

impl TangentialStiffness for LinearTangential {
    #[inline(always)]
    fn stiffness(&self, _: f64, _: f64) -> f64 {
        self.kt
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::Geometry;
    use nalgebra::Vector3;

    fn geometry() -> Geometry {
        Geometry {
            n: Vector3::z(),
            delta: 1e-7,
            r_star: 5e-5,
        }
    }

    #[test]
    fn the_normal_force_is_linear_and_the_stiffness_constant() {
        let h = HookeHistory::new(2e5, 2e5 * 2.0 / 7.0, 1.0, 0.3);
        assert_eq!(h.normal_force(2e-7, 1.0), 2.0 * h.normal_force(1e-7, 7.0));
        assert_eq!(h.normal_stiffness(1e-9, 1e-4), 2e5);
        assert_eq!(Hooke { kn: 2e5 }.normal_force(1e-7, 1e-4), 2e5 * 1e-7);
    }

    #[test]
    fn the_tangential_spring_loads_by_alpha_k_t_and_caps_at_coulomb() {
        let (kn, kt) = (2e5, 5e4);
        let geo = geometry();
        let f_n = kn * geo.delta;
        for alpha in [1.0, 0.5] {
            let h = HookeHistory::new(kn, kt, alpha, 0.3);
            let mut ft = Vector3::zeros();
            // the normal part of the displacement does not load the spring
            let du = Vector3::new(1e-12, -2e-12, 5e-12);
            let (f, slid) = h.tangential(&mut ft, &geo, &du, 0.0, f_n);
            assert!(!slid);
            let want = Vector3::new(1e-12, -2e-12, 0.0) * (alpha * kt);
            assert!((f - want).norm() <= 1e-15 * want.norm(), "{f} != {want}");
            // a large displacement slides: |F_t| = mu F_n along it
            let (f, slid) = h.tangential(&mut ft, &geo, &Vector3::new(0.0, 1e-3, 0.0), 0.0, f_n);
            assert!(slid);
            assert!((f.norm() / (0.3 * f_n) - 1.0).abs() < 1e-14);
        }
    }
}
