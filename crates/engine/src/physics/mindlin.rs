//! Hertz-Mindlin with an incremental tangential spring and Coulomb sliding (the paper's law):
//! dF_t = alpha 8 G* sqrt(R* delta) d(xi), |F_t| <= mu_f F_n. The stored force is carried into the
//! current tangent plane each step (projected, magnitude kept) and turned with the pair's mean spin
//! about the normal, so a rigidly rotating pair keeps its force (objectivity).

use super::{ContactLaw, Geometry, Hertz};
use crate::material::Material;
use nalgebra::Vector3;

/// Hertz normal force with an incremental Mindlin tangential spring.
#[derive(Debug, Clone, Copy)]
pub struct HertzMindlin {
    /// E* = G / (1 - nu), Pa.
    pub e_star: f64,
    /// alpha 8 G*, Pa: k_t = kt_coef sqrt(R* delta).
    pub kt_coef: f64,
    /// Coulomb friction coefficient mu_f.
    pub friction: f64,
}

impl HertzMindlin {
    /// The law of a grain material with tangential stiffness ratio `alpha` (1 is Mindlin's,
    /// 0 no tangential spring) and Coulomb coefficient `friction`: E* = G / (1 - nu),
    /// k_t = alpha 8 G* sqrt(R* delta) with G* = G / (2 (2 - nu)).
    pub fn from_material(m: &Material, alpha: f64, friction: f64) -> Self {
        HertzMindlin {
            e_star: m.e_star(),
            kt_coef: alpha * 8.0 * m.g_star(),
            friction,
        }
    }
}

impl ContactLaw for HertzMindlin {
    /// The tangential force on grain i.
    type History = Vector3<f64>;
    const FRICTIONAL: bool = true;
    #[inline(always)]
    fn normal_force(&self, delta: f64, r_star: f64) -> f64 {
        Hertz::force(self.e_star, delta, r_star)
    }
    fn normal_stiffness(&self, delta: f64, r_star: f64) -> f64 {
        2.0 * self.e_star * (r_star * delta).sqrt()
    }
    #[inline(always)]
    fn tangential_stiffness(&self, delta: f64, r_star: f64) -> f64 {
        self.kt_coef * (r_star * delta).sqrt()
    }
    #[inline(always)]
    fn tangential(
        &self,
        ft: &mut Vector3<f64>,
        geo: &Geometry,
        du: &Vector3<f64>,
        twist: f64,
        f_n: f64,
    ) -> (Vector3<f64>, bool) {
        let n = &geo.n;
        let mag2 = ft.norm_squared();
        if mag2 > 0.0 {
            let mut t = *ft - n * n.dot(ft);
            let t2 = t.norm_squared();
            if t2 > 0.0 {
                t *= (mag2 / t2).sqrt();
            }
            if twist != 0.0 {
                // Cayley rotation about n: keeps |t| exactly, turns by 2 atan(twist/2) (the twist
                // per step is tiny, so this is the rotation to third order) without sin/cos.
                let q = 0.25 * twist * twist;
                t = (t * (1.0 - q) + n.cross(&t) * twist) / (1.0 + q);
            }
            *ft = t;
        }
        let du_t = du - n * n.dot(du);
        *ft += du_t * self.tangential_stiffness(geo.delta, geo.r_star);
        let cap = self.friction_cap(f_n);
        let m2 = ft.norm_squared();
        if m2 > cap * cap {
            *ft *= cap / m2.sqrt();
            return (*ft, true);
        }
        (*ft, false)
    }
    fn friction_cap(&self, f_n: f64) -> f64 {
        self.friction * f_n
    }
    fn stored_tangential(&self, ft: &Vector3<f64>) -> Vector3<f64> {
        *ft
    }
}
