//! Frictionless Hertz law: F_n = (4/3) E* sqrt(R*) delta^(3/2), the paper's (2/3) C_n R^(1/2) w^(3/2).

use super::ContactLaw;
use crate::material::Material;

/// Hertz normal force only; no history, no torques (the normal part of [`super::HertzMindlin`]).
#[derive(Debug, Clone, Copy)]
pub struct Hertz {
    /// E* = G / (1 - nu), Pa.
    pub e_star: f64,
}

impl Hertz {
    /// The law of a grain material: E* = G / (1 - nu).
    pub fn from_material(m: &Material) -> Self {
        Hertz { e_star: m.e_star() }
    }
}

impl ContactLaw for Hertz {
    type History = ();
    const FRICTIONAL: bool = false;
    #[inline(always)]
    fn normal_force(&self, delta: f64, r_star: f64) -> f64 {
        4.0 / 3.0 * self.e_star * (r_star * delta).sqrt() * delta
    }
    #[inline]
    fn normal_stiffness(&self, delta: f64, r_star: f64) -> f64 {
        2.0 * self.e_star * (r_star * delta).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stiffness_is_the_derivative_of_the_force() {
        let h = Hertz { e_star: 36.25e9 };
        let (d, r) = (3e-8, 5e-5);
        let num = (h.normal_force(d * (1.0 + 1e-6), r) - h.normal_force(d * (1.0 - 1e-6), r))
            / (2e-6 * d);
        assert!((num / h.normal_stiffness(d, r) - 1.0).abs() < 1e-9);
    }
}
