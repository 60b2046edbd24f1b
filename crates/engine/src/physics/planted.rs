//! A planted fault (`crossdem validate --plant lever-arm`): a law whose lever arm is the full
//! radius r instead of the paper's r - delta/2, in the contact-point velocity and in the torque.
//! It wraps any law and changes nothing else; the pair loop gets it by static dispatch (its own
//! compiled copy), so no real run pays for it.

use super::{ContactLaw, Geometry};
use nalgebra::Vector3;

/// `L` with the lever arm r (the mistake of a code that takes the radius for the distance from
/// the centre to the contact point).
#[derive(Debug, Clone, Copy)]
pub struct FullRadiusArm<L>(pub L);

impl<L: ContactLaw> ContactLaw for FullRadiusArm<L> {
    type History = L::History;
    const FRICTIONAL: bool = L::FRICTIONAL;
    #[inline(always)]
    fn normal_force(&self, delta: f64, r_star: f64) -> f64 {
        self.0.normal_force(delta, r_star)
    }
    fn normal_stiffness(&self, delta: f64, r_star: f64) -> f64 {
        self.0.normal_stiffness(delta, r_star)
    }
    fn tangential_stiffness(&self, delta: f64, r_star: f64) -> f64 {
        self.0.tangential_stiffness(delta, r_star)
    }
    #[inline(always)]
    fn tangential(
        &self,
        hist: &mut Self::History,
        geo: &Geometry,
        du: &Vector3<f64>,
        twist: f64,
        f_n: f64,
    ) -> (Vector3<f64>, bool) {
        self.0.tangential(hist, geo, du, twist, f_n)
    }
    fn friction_cap(&self, f_n: f64) -> f64 {
        self.0.friction_cap(f_n)
    }
    fn stored_tangential(&self, hist: &Self::History) -> Vector3<f64> {
        self.0.stored_tangential(hist)
    }
    /// Nothing: the lever arm is the radius.
    #[inline(always)]
    fn lever_offset(&self, _delta: f64) -> f64 {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::HookeHistory;

    #[test]
    fn only_the_lever_arm_differs() {
        let law = HookeHistory::new(1e5, 3e4, 1.0, 0.3);
        let planted = FullRadiusArm(law);
        assert_eq!(law.lever_offset(2e-7), 1e-7);
        assert_eq!(planted.lever_offset(2e-7), 0.0);
        assert_eq!(
            planted.normal_force(2e-7, 1e-4),
            law.normal_force(2e-7, 1e-4)
        );
        assert_eq!(planted.friction_cap(1.0), law.friction_cap(1.0));
        const { assert!(<FullRadiusArm<HookeHistory> as ContactLaw>::FRICTIONAL) };
    }
}
