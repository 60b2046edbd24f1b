//! A consistent synthetic result for the tests: an isotropic elastic response with affine and
//! relaxed moduli of the size the paper's packings give at 100 kPa, and helpers to plant faults.

use crate::quantity::{Stage, TestName};
use crate::schema::{Moduli, ModuliResult, Tensor, TestResult, Tests, SCHEMA};
use crate::tolerance::{KEY_INITIAL_IMBALANCE, KEY_LINEARITY_AFFINE, KEY_LINEARITY_RELAXED};
use serde_json::{json, Map, Value};

/// Strain amplitude.
pub const E: f64 = 1e-6;
/// Pressure, Pa.
pub const P: f64 = 1e5;
/// Number of grains and of contacts.
pub const N: usize = 1000;
/// Number of contacts (Z = 6).
pub const CONTACTS: usize = 3000;
/// Affine bulk and shear moduli, Pa (K/mu = 0.72).
pub const K_AFFINE: f64 = 1.5e8;
/// Affine shear modulus, Pa.
pub const MU_AFFINE: f64 = 2.08e8;
/// Relaxed bulk modulus, Pa.
pub const K_RELAXED: f64 = 1.3e8;
/// Relaxed shear modulus, Pa.
pub const MU_RELAXED: f64 = 1.35e8;
/// Reported linearity errors.
pub const LIN_AFFINE: f64 = 3e-4;
/// Reported relaxed linearity error.
pub const LIN_RELAXED: f64 = 1e-3;
/// Force-imbalance ratio after the affine step and at the end of relaxation.
pub const IMBALANCE: f64 = 1e-2;
/// Final residual.
pub const RESIDUAL: f64 = 1e-9;

fn isotropic_response(test: TestName, k: f64, mu: f64) -> Tensor {
    let lambda = k - 2.0 / 3.0 * mu;
    // Small off-axis parts, as a finite packing gives, so that no component is exactly zero.
    let s = 1e-3 * mu * E;
    match test {
        TestName::Uniaxial => [
            [(lambda + 2.0 * mu) * E, s, -s],
            [s, lambda * E, 0.5 * s],
            [-s, 0.5 * s, lambda * E],
        ],
        TestName::PureShear => [
            [s, 2.0 * mu * E, 0.3 * s],
            [2.0 * mu * E, -s, s],
            [0.3 * s, s, 0.2 * s],
        ],
        TestName::Biaxial => [
            [-2.0 * mu * E, s, 0.4 * s],
            [s, 2.0 * mu * E, -0.2 * s],
            [0.4 * s, -0.2 * s, 0.1 * s],
        ],
    }
}

fn test(t: TestName) -> TestResult {
    let mut extra = Map::new();
    extra.insert(KEY_LINEARITY_AFFINE.into(), json!(LIN_AFFINE));
    extra.insert(KEY_LINEARITY_RELAXED.into(), json!(LIN_RELAXED));
    extra.insert(KEY_INITIAL_IMBALANCE.into(), json!(IMBALANCE));
    extra.insert("contacts_opened".into(), json!(0));
    extra.insert("contacts_slid".into(), json!(0));
    TestResult {
        affine_dstress: isotropic_response(t, K_AFFINE, MU_AFFINE),
        relaxed_dstress: isotropic_response(t, K_RELAXED, MU_RELAXED),
        relax_steps: 2000,
        residual: RESIDUAL,
        extra,
    }
}

/// The consistent base result, code `crossdem`.
pub fn base() -> ModuliResult {
    let tests = Tests {
        uniaxial: Some(test(TestName::Uniaxial)),
        pure_shear: Some(test(TestName::PureShear)),
        biaxial: Some(test(TestName::Biaxial)),
    };
    let stress = [
        [1.01 * P, 300.0, -120.0],
        [300.0, 0.99 * P, 80.0],
        [-120.0, 80.0, P],
    ];
    let mut extra = Map::new();
    extra.insert("relax_method".into(), Value::from("fire"));
    ModuliResult {
        schema: SCHEMA.into(),
        code: "crossdem".into(),
        code_version: "0.1.0".into(),
        packing: "synthetic.csv".into(),
        n: N,
        contacts: CONTACTS,
        z: 2.0 * CONTACTS as f64 / N as f64,
        z_no_rattlers: 6.2,
        rattlers: 30,
        phi: 0.638,
        pressure: (stress[0][0] + stress[1][1] + stress[2][2]) / 3.0,
        stress,
        alpha: 1.0,
        friction: 0.3,
        strain: E,
        moduli: Moduli::from_tests(&tests, E),
        tests,
        wall_s: 1.0,
        unavailable: Map::new(),
        extra,
    }
}

/// The base result relabelled as another code's.
pub fn as_code(code: &str) -> ModuliResult {
    let mut r = base();
    r.code = code.into();
    r
}

/// Change one test's stress change at one stage, then recompute the moduli from the tests.
pub fn plant(r: &mut ModuliResult, t: TestName, stage: Stage, f: impl Fn(&mut Tensor)) {
    let tr = match t {
        TestName::Uniaxial => r.tests.uniaxial.as_mut(),
        TestName::PureShear => r.tests.pure_shear.as_mut(),
        TestName::Biaxial => r.tests.biaxial.as_mut(),
    };
    if let Some(tr) = tr {
        match stage {
            Stage::Affine => f(&mut tr.affine_dstress),
            Stage::Relaxed => f(&mut tr.relaxed_dstress),
        }
    }
    r.moduli = Moduli::from_tests(&r.tests, r.strain);
}

/// Multiply every stress and stress change by `factor` (a material constant off, or, with -1,
/// tension-positive stress) and recompute the moduli.
pub fn scale_all_stresses(r: &mut ModuliResult, factor: f64) {
    let scale = |t: &mut Tensor| t.iter_mut().flatten().for_each(|v| *v *= factor);
    scale(&mut r.stress);
    r.pressure *= factor;
    for t in TestName::ALL {
        for s in Stage::ALL {
            plant(r, t, s, scale);
        }
    }
}
