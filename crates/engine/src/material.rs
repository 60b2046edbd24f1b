//! Grain material: the paper's elastic constants and the Hertz-Mindlin prefactors derived from them.

use crate::EngineError;
use serde::{Deserialize, Serialize};

/// The paper's bidisperse radii, m: half the grains 0.105 mm, half 0.095 mm.
pub const PAPER_RADII: [f64; 2] = [0.105e-3, 0.095e-3];

/// The radii of a 2D preparation, m: half the disks 0.14 mm, half 0.10 mm, the size ratio 1.4 of
/// the 50:50 bidisperse disks that do not crystallise (O'Hern et al., PRE 68, 011306, 2003);
/// the paper's ratio of 1.1 lets disks order into hexagonal patches.
pub const DISK_RADII: [f64; 2] = [0.14e-3, 0.10e-3];

/// Elastic grain material (SI units). Defaults are the paper's glass: G = 29 GPa, nu = 0.2, with a
/// glass density of 2500 kg/m^3 (the paper gives none; the static moduli do not depend on it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// Shear modulus G of the grain material, Pa.
    pub shear_modulus: f64,
    /// Poisson ratio nu of the grain material.
    pub poisson: f64,
    /// Density, kg/m^3.
    pub density: f64,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            shear_modulus: 29e9,
            poisson: 0.2,
            density: 2500.0,
        }
    }
}

impl Material {
    /// Young's modulus E = 2 G (1 + nu).
    pub fn youngs(&self) -> f64 {
        2.0 * self.shear_modulus * (1.0 + self.poisson)
    }
    /// Effective contact modulus for two equal materials, E* = G / (1 - nu) = E / (2 (1 - nu^2)).
    pub fn e_star(&self) -> f64 {
        self.shear_modulus / (1.0 - self.poisson)
    }
    /// Effective shear modulus for two equal materials, G* = G / (2 (2 - nu)).
    pub fn g_star(&self) -> f64 {
        self.shear_modulus / (2.0 * (2.0 - self.poisson))
    }
    /// The paper's normal prefactor C_n = 4 G / (1 - nu) = 4 E*.
    pub fn c_n(&self) -> f64 {
        4.0 * self.shear_modulus / (1.0 - self.poisson)
    }
    /// The paper's tangential prefactor C_t = 8 G / (2 - nu) = 16 G*.
    pub fn c_t(&self) -> f64 {
        8.0 * self.shear_modulus / (2.0 - self.poisson)
    }
    /// Check the constants are physical: G > 0, -1 < nu < 0.5, rho > 0, all finite.
    pub fn validate(&self) -> Result<(), EngineError> {
        let finite =
            self.shear_modulus.is_finite() && self.poisson.is_finite() && self.density.is_finite();
        if !finite {
            return Err(EngineError::Material(
                "material constants must be finite".into(),
            ));
        }
        if self.shear_modulus <= 0.0 {
            return Err(EngineError::Material(format!(
                "shear_modulus must be > 0, got {}",
                self.shear_modulus
            )));
        }
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(EngineError::Material(format!(
                "poisson must be in (-1, 0.5), got {}",
                self.poisson
            )));
        }
        if self.density <= 0.0 {
            return Err(EngineError::Material(format!(
                "density must be > 0, got {}",
                self.density
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glass_constants_match_reference_codes_md() {
        let m = Material::default();
        assert!((m.youngs() - 69.6e9).abs() < 1.0);
        assert!((m.e_star() - 36.25e9).abs() < 1.0);
        assert!((8.0 * m.g_star() - 64.444e9).abs() < 1e6);
        // The paper's (2/3) C_n R^(1/2) w^(3/2) with R = 2R*, w = delta/2 equals (4/3) E* sqrt(R*) delta^(3/2).
        let (rs, delta) = (5e-5_f64, 1e-8_f64);
        let paper = 2.0 / 3.0 * m.c_n() * (2.0 * rs).sqrt() * (delta / 2.0_f64).powf(1.5);
        let std = 4.0 / 3.0 * m.e_star() * rs.sqrt() * delta.powf(1.5);
        assert!((paper / std - 1.0).abs() < 1e-12);
        // The paper's dF_t = C_t (R w)^(1/2) ds with ds = d(xi)/2 equals 8 G* sqrt(R* delta) d(xi).
        let paper_kt = m.c_t() * (2.0 * rs * delta / 2.0).sqrt() / 2.0;
        let std_kt = 8.0 * m.g_star() * (rs * delta).sqrt();
        assert!((paper_kt / std_kt - 1.0).abs() < 1e-12);
    }
}
