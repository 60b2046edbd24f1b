//! A frictional law built from parts, as LAMMPS's granular models are: a frictionless normal law
//! (its force and stiffness) and a tangential stiffness rule, joined by the one incremental
//! tangential spring with Coulomb cap (`tangential`), so [`super::HertzMindlin`] and
//! [`super::HookeHistory`] share every line but their stiffnesses. The stored force is carried
//! into the current tangent plane each step (projected, magnitude kept) and turned with the
//! pair's mean spin about the normal, so a rigidly rotating pair keeps its force (objectivity).

use super::{ContactLaw, Geometry};
use nalgebra::Vector3;

/// The tangential stiffness of a frictional law at an overlap (Mindlin's grows as the contact
/// radius, hooke's is constant).
pub trait TangentialStiffness: Copy + Send + Sync {
    /// k_t at overlap `delta` and effective radius `r_star`, N/m.
    fn stiffness(&self, delta: f64, r_star: f64) -> f64;
}

/// Normal law `N` (frictionless: its force and stiffness) with an incremental tangential spring of
/// stiffness `T` and Coulomb sliding, |F_t| <= mu_f F_n.
#[derive(Debug, Clone, Copy)]
pub struct Frictional<N, T> {
    /// The normal law.
    pub normal: N,
    /// The tangential stiffness rule.
    pub tangential: T,
    /// Coulomb friction coefficient mu_f.
    pub friction: f64,
}

impl<N: ContactLaw<History = ()>, T: TangentialStiffness> ContactLaw for Frictional<N, T> {
    /// The tangential force on grain i.
    type History = Vector3<f64>;
    const FRICTIONAL: bool = true;
    #[inline(always)]
    fn normal_force(&self, delta: f64, r_star: f64) -> f64 {
        self.normal.normal_force(delta, r_star)
    }
    #[inline]
    fn normal_stiffness(&self, delta: f64, r_star: f64) -> f64 {
        self.normal.normal_stiffness(delta, r_star)
    }
    #[inline(always)]
    fn tangential_stiffness(&self, delta: f64, r_star: f64) -> f64 {
        self.tangential.stiffness(delta, r_star)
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

/// One increment of an incremental tangential spring of stiffness `k_t` with Coulomb cap `cap`:
/// the stored force `ft` is carried into the current tangent plane (projected, magnitude kept),
/// turned by the pair's mean spin `twist` about the normal, loaded by `k_t` times the tangential
/// part of `du` and capped. Returns the new force on grain i and whether the contact slid.
#[inline(always)]
fn spring_step(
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
