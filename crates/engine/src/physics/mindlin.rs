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
    #[inline]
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
        let k_t = self.tangential_stiffness(geo.delta, geo.r_star);
        spring_step(ft, geo, du, twist, k_t, self.friction_cap(f_n))
    }
    #[inline]
    fn friction_cap(&self, f_n: f64) -> f64 {
        self.friction * f_n
    }
    #[inline]
    fn stored_tangential(&self, ft: &Vector3<f64>) -> Vector3<f64> {
        *ft
    }
}

/// One increment of an incremental tangential spring of stiffness `k_t` with Coulomb cap `cap`
/// (shared by [`HertzMindlin`] and [`super::HookeHistory`]): the stored force `ft` is carried
/// into the current tangent plane (projected, magnitude kept), turned by the pair's mean spin
/// `twist` about the normal, loaded by `k_t` times the tangential part of `du` and capped.
/// Returns the new force on grain i and whether the contact slid.
#[inline(always)]
pub(crate) fn spring_step(
    ft: &mut Vector3<f64>,
    geo: &Geometry,
    du: &Vector3<f64>,
    twist: f64,
    k_t: f64,
    cap: f64,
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
    *ft += du_t * k_t;
    let m2 = ft.norm_squared();
    if m2 > cap * cap {
        *ft *= cap / m2.sqrt();
        return (*ft, true);
    }
    (*ft, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Glass-like constants: E* and alpha 8 G* at alpha = 1 (nu = 0.2, G = 29 GPa).
    fn law(friction: f64) -> HertzMindlin {
        let (g, nu) = (29e9, 0.2);
        HertzMindlin {
            e_star: g / (1.0 - nu),
            kt_coef: 8.0 * g / (2.0 - nu),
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
        let k_t = hm.kt_coef * (geo.r_star * geo.delta).sqrt();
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
