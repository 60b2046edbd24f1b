//! The `crossdem.moduli.v1` JSON schema: one result of the three small-strain tests on one packing.
//!
//! Pa throughout, compression positive; `pressure = tr(sigma)/3`; every `dstress` is the symmetric
//! part of the stress change, taken as a central difference `(sigma(+e) - sigma(-e)) / 2`.
//! Required keys are plain fields; optional extensions are `Option`s that are omitted when absent,
//! and any key this version does not know is kept in `extra` so that rewriting a file loses nothing.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// The schema name every result carries in its `schema` key.
pub const SCHEMA: &str = "crossdem.moduli.v1";

/// A 3x3 tensor as rows, `t[row][col]`.
pub type Tensor = [[f64; 3]; 3];

/// One result file: the state of the packing, the three tests and the moduli derived from them.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ModuliResult {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// Which code produced it: `crossdem`, `lammps`, `liggghts`, `yade`.
    pub code: String,
    /// The code's version as the code itself states it.
    pub code_version: String,
    /// Path of the packing CSV the run used.
    pub packing: String,
    /// Number of grains.
    pub n: usize,
    /// Number of contacts (pairs with positive overlap) in the reference state.
    pub contacts: usize,
    /// Mean coordination number 2 contacts / n.
    pub z: f64,
    /// Coordination number without rattlers (grains with fewer than 4 contacts removed iteratively).
    pub z_no_rattlers: f64,
    /// Number of rattlers.
    pub rattlers: usize,
    /// Solid volume fraction.
    pub phi: f64,
    /// Pressure tr(sigma)/3 of the reference state, Pa, compression positive.
    pub pressure: f64,
    /// Symmetric Love-Weber stress of the reference state, Pa, compression positive.
    pub stress: Tensor,
    /// Tangential stiffness multiplier alpha (the paper's).
    pub alpha: f64,
    /// Coulomb friction coefficient mu_f.
    pub friction: f64,
    /// Strain amplitude e of the tests (tensor strain, compression positive).
    pub strain: f64,
    /// The three tests.
    pub tests: Tests,
    /// Moduli derived from the tests.
    pub moduli: Moduli,
    /// Wall time of the whole run, s.
    pub wall_s: f64,
    /// Quantities this code cannot give, each with the reason (for example LIGGGHTS pure shear).
    #[serde(default, skip_serializing_if = "Map::is_empty")]
    pub unavailable: Map<String, Value>,
    /// Any further keys (extensions such as `relax_method`, `stiffness`, `stress_antisymmetric`).
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// The three tests; a test a code cannot run is `null` (and named in `unavailable`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Tests {
    /// eps = diag(e, 0, 0).
    pub uniaxial: Option<TestResult>,
    /// eps_xy = eps_yx = e.
    pub pure_shear: Option<TestResult>,
    /// eps = diag(-e, +e, 0).
    pub biaxial: Option<TestResult>,
}

/// One test: the affine and the relaxed stress change, and how the relaxation ended.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TestResult {
    /// Symmetric stress change right after the affine step, Pa (central difference).
    pub affine_dstress: Tensor,
    /// Symmetric stress change after relaxation at fixed cell, Pa (central difference).
    pub relaxed_dstress: Tensor,
    /// Relaxation steps (the larger of the +e and -e runs).
    pub relax_steps: u64,
    /// Final force-imbalance ratio (the larger of the +e and -e runs).
    pub residual: f64,
    /// Further keys (linearity errors, contacts opened or slid, wall time per test).
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// Affine and relaxed moduli.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Moduli {
    /// Particles follow the box.
    pub affine: ModuliSet,
    /// After relaxation at fixed cell.
    pub relaxed: ModuliSet,
}

/// The paper's four moduli, Pa. A modulus a code cannot give is `null`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ModuliSet {
    /// Uniaxial (P-wave) modulus M = dsigma_xx / e = K + 4/3 mu.
    #[serde(rename = "M")]
    pub m: Option<f64>,
    /// Bulk modulus K = tr(dsigma) / (3 e) from the uniaxial test.
    #[serde(rename = "K")]
    pub k: Option<f64>,
    /// Shear modulus from pure shear, dsigma_xy / (2 e).
    pub mu_pure_shear: Option<f64>,
    /// Shear modulus from the biaxial test, (dsigma_yy - dsigma_xx) / (4 e).
    pub mu_biaxial: Option<f64>,
}

impl ModuliSet {
    /// The moduli from the three stress changes (any may be missing) at strain amplitude `e`.
    /// This is the one formula every code's results go through.
    pub fn from_dstress(
        uniaxial: Option<&Tensor>,
        pure_shear: Option<&Tensor>,
        biaxial: Option<&Tensor>,
        e: f64,
    ) -> Self {
        Self::from_dstress_in(uniaxial, pure_shear, biaxial, e, 3)
    }

    /// [`ModuliSet::from_dstress`] in `dim` dimensions. In 2D (stress in N/m, so moduli in N/m)
    /// K = (dsigma_xx + dsigma_yy) / (2 e) from the uniaxial test (in the linear limit the
    /// (dsigma_xx + dsigma_yy) / (2 * 2e) of eps = diag(e, e)) and M = dsigma_xx / e = K + mu;
    /// the shear moduli are the 3D formulas.
    pub fn from_dstress_in(
        uniaxial: Option<&Tensor>,
        pure_shear: Option<&Tensor>,
        biaxial: Option<&Tensor>,
        e: f64,
        dim: usize,
    ) -> Self {
        let bulk = |d: &Tensor| {
            if dim == 2 {
                (d[0][0] + d[1][1]) / (2.0 * e)
            } else {
                (d[0][0] + d[1][1] + d[2][2]) / (3.0 * e)
            }
        };
        ModuliSet {
            m: uniaxial.map(|d| d[0][0] / e),
            k: uniaxial.map(bulk),
            mu_pure_shear: pure_shear.map(|d| d[0][1] / (2.0 * e)),
            mu_biaxial: biaxial.map(|d| (d[1][1] - d[0][0]) / (4.0 * e)),
        }
    }
}

impl Moduli {
    /// Affine and relaxed moduli from the tests.
    pub fn from_tests(tests: &Tests, e: f64) -> Self {
        Self::from_tests_in(tests, e, 3)
    }

    /// [`Moduli::from_tests`] in `dim` dimensions (see [`ModuliSet::from_dstress_in`]).
    pub fn from_tests_in(tests: &Tests, e: f64, dim: usize) -> Self {
        let pick = |t: &Option<TestResult>, relaxed: bool| {
            t.as_ref().map(|t| {
                if relaxed {
                    t.relaxed_dstress
                } else {
                    t.affine_dstress
                }
            })
        };
        let set = |relaxed: bool| {
            ModuliSet::from_dstress_in(
                pick(&tests.uniaxial, relaxed).as_ref(),
                pick(&tests.pure_shear, relaxed).as_ref(),
                pick(&tests.biaxial, relaxed).as_ref(),
                e,
                dim,
            )
        };
        Moduli {
            affine: set(false),
            relaxed: set(true),
        }
    }
}

impl ModuliResult {
    /// The dimension of the packing: 2 when `extra` says `"dim": 2` (stress and moduli in N/m),
    /// 3 otherwise.
    pub fn dim(&self) -> usize {
        match self.extra.get("dim").and_then(Value::as_u64) {
            Some(2) => 2,
            _ => 3,
        }
    }

    /// Parse a result from JSON text, checking the schema name.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let r: ModuliResult = serde_json::from_str(text).map_err(|e| e.to_string())?;
        if r.schema != SCHEMA {
            return Err(format!("schema is {:?}, expected {:?}", r.schema, SCHEMA));
        }
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moduli_formulas_follow_the_issue() {
        let e = 1e-6;
        let uni = [[3e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-4]];
        let ps = [[0.0, 2e-4, 0.0], [2e-4, 0.0, 0.0], [0.0, 0.0, 0.0]];
        let bi = [[-4e-4, 0.0, 0.0], [0.0, 4e-4, 0.0], [0.0, 0.0, 0.0]];
        let m = ModuliSet::from_dstress(Some(&uni), Some(&ps), Some(&bi), e);
        assert!((m.m.unwrap() - 300.0).abs() < 1e-9);
        assert!((m.k.unwrap() - 500.0 / 3.0).abs() < 1e-9);
        assert!((m.mu_pure_shear.unwrap() - 100.0).abs() < 1e-9);
        assert!((m.mu_biaxial.unwrap() - 200.0).abs() < 1e-9);
        let none = ModuliSet::from_dstress(Some(&uni), None, Some(&bi), e);
        assert!(none.mu_pure_shear.is_none());
    }

    #[test]
    fn unknown_keys_survive_a_round_trip_and_schema_is_checked() {
        let text = r#"{"schema":"crossdem.moduli.v1","code":"x","code_version":"1","packing":"p",
          "n":2,"contacts":1,"z":1.0,"z_no_rattlers":0.0,"rattlers":2,"phi":0.5,"pressure":1.0,
          "stress":[[1,0,0],[0,1,0],[0,0,1]],"alpha":1.0,"friction":0.3,"strain":1e-7,
          "tests":{"uniaxial":null,"pure_shear":null,"biaxial":null},
          "moduli":{"affine":{"M":null,"K":null,"mu_pure_shear":null,"mu_biaxial":null},
                    "relaxed":{"M":null,"K":null,"mu_pure_shear":null,"mu_biaxial":null}},
          "wall_s":0.1,"relax_method":"fire"}"#;
        let r = ModuliResult::from_json(text).unwrap();
        assert_eq!(r.extra["relax_method"], "fire");
        let again = ModuliResult::from_json(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(r, again);
        let bad = text.replace("crossdem.moduli.v1", "other");
        assert!(ModuliResult::from_json(&bad).is_err());
    }
}
