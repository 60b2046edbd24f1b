//! The choice of a run's contact law, and the one place a law is built from it: code generic
//! over [`ContactLaw`] implements [`WithLaw`] and is called with the concrete law (static
//! dispatch: each law compiles its own copy, so no law pays for another).

use super::{ContactLaw, Hertz, HertzMindlin, Hooke, HookeHistory};
use crate::material::Material;
use serde::{Deserialize, Serialize};

/// Which contact law a run uses, with the law's own constants (the material gives the rest).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "name", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Law {
    /// The paper's law: Hertz normal force, incremental Mindlin tangential spring.
    #[default]
    HertzMindlin,
    /// Linear springs: F_n = kn delta, dF_t = alpha kt d(xi) (N/m).
    Hooke {
        /// Normal stiffness, N/m.
        kn: f64,
        /// Tangential stiffness at alpha = 1, N/m.
        kt: f64,
    },
}

/// Code generic over the contact law (see [`Law::with`]).
pub trait WithLaw {
    /// What the code returns.
    type Out;
    /// Run with the concrete law.
    fn run<L: ContactLaw + Copy + 'static>(self, law: L) -> Self::Out;
}

impl Law {
    /// The law as results name it, in its frictional form or not (`"law"` of a result).
    pub fn label(&self, frictional: bool) -> &'static str {
        match (self, frictional) {
            (Law::HertzMindlin, true) => "hertz-mindlin",
            (Law::HertzMindlin, false) => "hertz (alpha = 0: frictionless)",
            (Law::Hooke { .. }, true) => "hooke",
            (Law::Hooke { .. }, false) => "hooke (alpha = 0: frictionless)",
        }
    }

    /// Call `f` with this law for a material, tangential multiplier `alpha` and Coulomb
    /// coefficient `friction`; alpha = 0 gives the law's frictionless form (Hertz or Hooke: no
    /// history, no rotations).
    pub fn with<F: WithLaw>(&self, m: &Material, alpha: f64, friction: f64, f: F) -> F::Out {
        match (*self, alpha == 0.0) {
            (Law::HertzMindlin, true) => f.run(Hertz::from_material(m)),
            (Law::HertzMindlin, false) => f.run(HertzMindlin::from_material(m, alpha, friction)),
            (Law::Hooke { kn, .. }, true) => f.run(Hooke { kn }),
            (Law::Hooke { kn, kt }, false) => f.run(HookeHistory::new(kn, kt, alpha, friction)),
        }
    }

    /// Call `f` with this law's frictionless normal part alone (Hertz or Hooke).
    pub fn with_normal<F: WithLaw>(&self, m: &Material, f: F) -> F::Out {
        self.with(m, 0.0, 0.0, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Stiffness(f64, f64);
    impl WithLaw for Stiffness {
        type Out = (bool, f64, f64);
        fn run<L: ContactLaw + Copy + 'static>(self, law: L) -> Self::Out {
            (
                L::FRICTIONAL,
                law.normal_stiffness(self.0, self.1),
                law.tangential_stiffness(self.0, self.1),
            )
        }
    }

    #[test]
    fn each_choice_builds_its_law_and_alpha_zero_is_frictionless() {
        let m = Material::default();
        let hooke = Law::Hooke { kn: 3e5, kt: 1e5 };
        assert_eq!(
            hooke.with(&m, 0.5, 0.3, Stiffness(1e-7, 5e-5)),
            (true, 3e5, 5e4)
        );
        assert_eq!(
            hooke.with(&m, 0.0, 0.3, Stiffness(1e-7, 5e-5)),
            (false, 3e5, 0.0)
        );
        let (fr, kn, kt) = Law::HertzMindlin.with(&m, 1.0, 0.3, Stiffness(1e-7, 5e-5));
        let a = (5e-5f64 * 1e-7).sqrt();
        assert!(fr && kn == 2.0 * m.e_star() * a && kt == 8.0 * m.g_star() * a);
        assert_eq!(hooke.label(false), "hooke (alpha = 0: frictionless)");
    }
}
