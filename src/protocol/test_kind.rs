//! The paper's three small-strain tests (uniaxial, pure shear, biaxial): their strain tensors
//! (tensor strain, compression positive) and the modulus each measures from a stress difference.

use nalgebra::Matrix3;

/// The three tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TestKind {
    /// eps = diag(e, 0, 0).
    Uniaxial,
    /// eps_xy = eps_yx = e.
    PureShear,
    /// eps = diag(-e, e, 0).
    Biaxial,
}

impl TestKind {
    /// All three, in the schema's order.
    pub const ALL: [TestKind; 3] = [TestKind::Uniaxial, TestKind::PureShear, TestKind::Biaxial];

    /// The schema key.
    pub fn key(&self) -> &'static str {
        match self {
            TestKind::Uniaxial => "uniaxial",
            TestKind::PureShear => "pure_shear",
            TestKind::Biaxial => "biaxial",
        }
    }

    /// The strain tensor of amplitude `e`.
    pub fn strain(&self, e: f64) -> Matrix3<f64> {
        let mut m = Matrix3::zeros();
        match self {
            TestKind::Uniaxial => m[(0, 0)] = e,
            TestKind::PureShear => {
                m[(0, 1)] = e;
                m[(1, 0)] = e;
            }
            TestKind::Biaxial => {
                m[(0, 0)] = -e;
                m[(1, 1)] = e;
            }
        }
        m
    }

    /// The stress-change component whose ratio to strain is this test's modulus (times a constant).
    pub(crate) fn signal(&self, d: &Matrix3<f64>) -> f64 {
        match self {
            TestKind::Uniaxial => d[(0, 0)],
            TestKind::PureShear => d[(0, 1)],
            TestKind::Biaxial => d[(1, 1)] - d[(0, 0)],
        }
    }
}
