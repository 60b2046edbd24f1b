//! The quantities a comparison checks, each with a stable id (`pressure`, `uniaxial.affine.xy`,
//! `relaxed.mu_biaxial`, ...) that the catalogue's signatures and the reports refer to.

use crate::schema::{ModuliResult, ModuliSet, Tensor, TestResult, Tests};
use serde::Serialize;

/// One of the paper's three small-strain tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TestName {
    /// eps = diag(e, 0, 0): gives M and K.
    Uniaxial,
    /// eps_xy = eps_yx = e: gives mu_pure_shear.
    PureShear,
    /// eps = diag(-e, +e, 0): gives mu_biaxial.
    Biaxial,
}

impl TestName {
    /// The three tests in schema order.
    pub const ALL: [TestName; 3] = [TestName::Uniaxial, TestName::PureShear, TestName::Biaxial];

    /// The schema key (`uniaxial`, `pure_shear`, `biaxial`).
    pub fn key(self) -> &'static str {
        match self {
            TestName::Uniaxial => "uniaxial",
            TestName::PureShear => "pure_shear",
            TestName::Biaxial => "biaxial",
        }
    }

    /// This test's result, when the code ran it.
    pub fn get(self, tests: &Tests) -> Option<&TestResult> {
        match self {
            TestName::Uniaxial => tests.uniaxial.as_ref(),
            TestName::PureShear => tests.pure_shear.as_ref(),
            TestName::Biaxial => tests.biaxial.as_ref(),
        }
    }
}

/// Right after the affine step, or after relaxation at fixed cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Grains follow the cell.
    Affine,
    /// After relaxation.
    Relaxed,
}

impl Stage {
    /// Both stages.
    pub const ALL: [Stage; 2] = [Stage::Affine, Stage::Relaxed];

    /// `affine` or `relaxed`.
    pub fn key(self) -> &'static str {
        match self {
            Stage::Affine => "affine",
            Stage::Relaxed => "relaxed",
        }
    }

    /// The stress change of a test at this stage.
    pub fn dstress(self, t: &TestResult) -> &Tensor {
        match self {
            Stage::Affine => &t.affine_dstress,
            Stage::Relaxed => &t.relaxed_dstress,
        }
    }

    /// The moduli of a result at this stage.
    pub fn moduli(self, r: &ModuliResult) -> &ModuliSet {
        match self {
            Stage::Affine => &r.moduli.affine,
            Stage::Relaxed => &r.moduli.relaxed,
        }
    }
}

/// A modulus, or a ratio of two moduli.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Modulus {
    /// Uniaxial (P-wave) modulus.
    M,
    /// Bulk modulus.
    K,
    /// Shear modulus from pure shear.
    MuPureShear,
    /// Shear modulus from the biaxial test.
    MuBiaxial,
    /// K / mu_pure_shear.
    KOverMuPureShear,
    /// K / mu_biaxial.
    KOverMuBiaxial,
}

impl Modulus {
    /// All of them, moduli first.
    pub const ALL: [Modulus; 6] = [
        Modulus::M,
        Modulus::K,
        Modulus::MuPureShear,
        Modulus::MuBiaxial,
        Modulus::KOverMuPureShear,
        Modulus::KOverMuBiaxial,
    ];

    /// The schema's name (`M`, `K`, `mu_pure_shear`, `mu_biaxial`) or `K/mu_...` for a ratio.
    pub fn key(self) -> &'static str {
        match self {
            Modulus::M => "M",
            Modulus::K => "K",
            Modulus::MuPureShear => "mu_pure_shear",
            Modulus::MuBiaxial => "mu_biaxial",
            Modulus::KOverMuPureShear => "K/mu_pure_shear",
            Modulus::KOverMuBiaxial => "K/mu_biaxial",
        }
    }

    /// The tests this quantity is measured from (a ratio uses two).
    pub fn tests(self) -> &'static [TestName] {
        match self {
            Modulus::M | Modulus::K => &[TestName::Uniaxial],
            Modulus::MuPureShear => &[TestName::PureShear],
            Modulus::MuBiaxial => &[TestName::Biaxial],
            Modulus::KOverMuPureShear => &[TestName::Uniaxial, TestName::PureShear],
            Modulus::KOverMuBiaxial => &[TestName::Uniaxial, TestName::Biaxial],
        }
    }

    /// For a ratio, its numerator and denominator.
    pub fn parts(self) -> Option<(Modulus, Modulus)> {
        match self {
            Modulus::KOverMuPureShear => Some((Modulus::K, Modulus::MuPureShear)),
            Modulus::KOverMuBiaxial => Some((Modulus::K, Modulus::MuBiaxial)),
            _ => None,
        }
    }

    /// The value in a moduli set (a ratio from its parts), Pa or dimensionless.
    pub fn value(self, m: &ModuliSet) -> Option<f64> {
        match self {
            Modulus::M => m.m,
            Modulus::K => m.k,
            Modulus::MuPureShear => m.mu_pure_shear,
            Modulus::MuBiaxial => m.mu_biaxial,
            Modulus::KOverMuPureShear | Modulus::KOverMuBiaxial => {
                let (a, b) = self.parts()?;
                Some(a.value(m)? / b.value(m)?)
            }
        }
    }
}

/// Names of the six independent components of a symmetric tensor, with their indices.
pub const COMPONENTS: [(&str, usize, usize); 6] = [
    ("xx", 0, 0),
    ("yy", 1, 1),
    ("zz", 2, 2),
    ("xy", 0, 1),
    ("xz", 0, 2),
    ("yz", 1, 2),
];

/// How a quantity is grouped in the reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// Run parameters that must agree for a comparison to mean anything.
    Setup,
    /// The reference state: contacts, coordination, volume fraction, pressure.
    State,
    /// Components of the reference-state stress tensor.
    Stress,
    /// Components of a test's stress change.
    Dstress,
    /// The moduli and their ratios.
    Moduli,
    /// A result's agreement with itself (symmetry, formulas).
    Consistency,
}

/// A quantity compared between two results.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Quantity {
    /// Number of grains.
    N,
    /// Tangential stiffness multiplier.
    Alpha,
    /// Coulomb friction coefficient.
    Friction,
    /// Strain amplitude of the tests.
    Strain,
    /// Number of contacts.
    Contacts,
    /// Mean coordination number.
    Z,
    /// Coordination number without rattlers.
    ZNoRattlers,
    /// Number of rattlers.
    Rattlers,
    /// Solid volume fraction.
    Phi,
    /// Pressure, Pa.
    Pressure,
    /// A component of the reference-state stress, Pa.
    Stress(usize, usize),
    /// A component of a test's stress change, Pa.
    Dstress(TestName, Stage, usize, usize),
    /// A modulus or a ratio at one stage.
    Modulus(Stage, Modulus),
}

impl Quantity {
    /// Every quantity, in report order.
    pub fn all() -> Vec<Quantity> {
        use Quantity::*;
        let mut v = vec![N, Alpha, Friction, Strain, Contacts];
        v.extend([Z, ZNoRattlers, Rattlers, Phi, Pressure]);
        v.extend(COMPONENTS.iter().map(|&(_, i, j)| Stress(i, j)));
        for t in TestName::ALL {
            for s in Stage::ALL {
                v.extend(COMPONENTS.iter().map(|&(_, i, j)| Dstress(t, s, i, j)));
            }
        }
        for s in Stage::ALL {
            v.extend(self::Modulus::ALL.iter().map(|&m| Quantity::Modulus(s, m)));
        }
        v
    }

    /// The stable id used by the catalogue and the reports.
    pub fn id(&self) -> String {
        use Quantity::*;
        match *self {
            N => "n".into(),
            Alpha => "alpha".into(),
            Friction => "friction".into(),
            Strain => "strain".into(),
            Contacts => "contacts".into(),
            Z => "z".into(),
            ZNoRattlers => "z_no_rattlers".into(),
            Rattlers => "rattlers".into(),
            Phi => "phi".into(),
            Pressure => "pressure".into(),
            Stress(i, j) => format!("stress.{}", component_name(i, j)),
            Dstress(t, s, i, j) => format!("{}.{}.{}", t.key(), s.key(), component_name(i, j)),
            Modulus(s, m) => format!("{}.{}", s.key(), m.key()),
        }
    }

    /// The report group.
    pub fn group(&self) -> Group {
        use Quantity::*;
        match self {
            N | Alpha | Friction | Strain => Group::Setup,
            Contacts | Z | ZNoRattlers | Rattlers | Phi | Pressure => Group::State,
            Stress(..) => Group::Stress,
            Dstress(..) => Group::Dstress,
            Modulus(..) => Group::Moduli,
        }
    }

    /// The tensor this quantity is a component of, when it is one.
    pub fn tensor<'a>(&self, r: &'a ModuliResult) -> Option<&'a Tensor> {
        match *self {
            Quantity::Stress(..) => Some(&r.stress),
            Quantity::Dstress(t, s, ..) => t.get(&r.tests).map(|tr| s.dstress(tr)),
            _ => None,
        }
    }

    /// The value in a result; `None` when the result cannot give it.
    pub fn value(&self, r: &ModuliResult) -> Option<f64> {
        use Quantity::*;
        match *self {
            N => Some(r.n as f64),
            Alpha => Some(r.alpha),
            Friction => Some(r.friction),
            Strain => Some(r.strain),
            Contacts => Some(r.contacts as f64),
            Z => Some(r.z),
            ZNoRattlers => Some(r.z_no_rattlers),
            Rattlers => Some(r.rattlers as f64),
            Phi => Some(r.phi),
            Pressure => Some(r.pressure),
            Stress(i, j) | Dstress(_, _, i, j) => self.tensor(r).map(|t| t[i][j]),
            Modulus(s, m) => m.value(s.moduli(r)),
        }
    }

    /// The scale a difference is divided by: the largest |component| of the tensor for a tensor
    /// component (so that components near zero are judged against the tensor's size), |value|
    /// otherwise.
    pub fn scale(&self, r: &ModuliResult) -> Option<f64> {
        match self.tensor(r) {
            Some(t) => Some(max_abs(t)),
            None => self.value(r).map(f64::abs),
        }
    }

    /// Keys under which a result's `unavailable` map may give the reason this quantity is
    /// missing: the quantity id, then the modulus name, then the test names it comes from.
    pub fn unavailable_keys(&self) -> Vec<String> {
        let mut keys = vec![self.id()];
        match *self {
            Quantity::Dstress(t, ..) => keys.push(t.key().into()),
            Quantity::Modulus(_, m) => {
                if let Some((a, b)) = m.parts() {
                    keys.extend([a.key().to_string(), b.key().to_string()]);
                } else {
                    keys.push(m.key().into());
                }
                keys.extend(m.tests().iter().map(|t| t.key().to_string()));
            }
            _ => {}
        }
        keys
    }
}

/// `xx`, `xy`, ... for indices (i, j).
pub fn component_name(i: usize, j: usize) -> &'static str {
    const NAMES: [[&str; 3]; 3] = [["xx", "xy", "xz"], ["yx", "yy", "yz"], ["zx", "zy", "zz"]];
    NAMES[i][j]
}

/// The largest |component| of a tensor.
pub fn max_abs(t: &Tensor) -> f64 {
    t.iter().flatten().fold(0.0, |m, v| m.max(v.abs()))
}

/// The largest |a_ij - b_ij|.
pub fn max_abs_diff(a: &Tensor, b: &Tensor) -> f64 {
    let mut m: f64 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            m = m.max((a[i][j] - b[i][j]).abs());
        }
    }
    m
}

/// Does `id` match `pattern`, where `*` stands for any run of characters?
pub fn glob_match(pattern: &str, id: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == id;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !id.starts_with(first) || id.len() < first.len() + last.len() || !id.ends_with(last) {
        return false;
    }
    let mut rest = &id[first.len()..id.len() - last.len()];
    for p in &parts[1..parts.len() - 1] {
        match rest.find(p) {
            Some(k) => rest = &rest[k + p.len()..],
            None => return false,
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_unique_and_named_as_documented() {
        let ids: Vec<String> = Quantity::all().iter().map(Quantity::id).collect();
        let mut sorted = ids.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), ids.len());
        assert!(ids.contains(&"pure_shear.affine.xy".to_string()));
        assert!(ids.contains(&"relaxed.K/mu_biaxial".to_string()));
        assert!(ids.contains(&"stress.yz".to_string()));
        assert_eq!(ids.len(), 10 + 6 + 36 + 12);
    }

    #[test]
    fn globs_match_prefixes_suffixes_and_middles() {
        assert!(glob_match("affine.mu_*", "affine.mu_biaxial"));
        assert!(!glob_match("affine.mu_*", "affine.K/mu_biaxial"));
        assert!(glob_match("*.affine.xy", "pure_shear.affine.xy"));
        assert!(glob_match("*.affine.*", "biaxial.affine.zz"));
        assert!(!glob_match("*.affine.*", "affine.K"));
        assert!(glob_match("pressure", "pressure"));
        assert!(!glob_match("pressure", "pressures"));
        assert!(glob_match("a*a", "aa"));
        assert!(!glob_match("ab*ba", "aba"));
    }

    #[test]
    fn ratios_come_from_their_parts_and_missing_parts_give_none() {
        let m = ModuliSet {
            m: Some(4.0),
            k: Some(3.0),
            mu_pure_shear: None,
            mu_biaxial: Some(2.0),
        };
        assert_eq!(Modulus::KOverMuBiaxial.value(&m), Some(1.5));
        assert_eq!(Modulus::KOverMuPureShear.value(&m), None);
        let keys = Quantity::Modulus(Stage::Relaxed, Modulus::KOverMuPureShear).unavailable_keys();
        assert!(keys.contains(&"mu_pure_shear".to_string()));
        assert!(keys.contains(&"pure_shear".to_string()));
    }
}
