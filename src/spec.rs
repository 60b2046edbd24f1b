//! What every code is asked to run: the law's parameters, the strain, the time step and the
//! relaxation's stopping rule, all derived once from the packing so every code gets the same.

use crate::io::Packing;
use crate::material::Material;
use crate::measure::survey::{auto_strain_law, survey_law};
use crate::physics::Law;
use nalgebra::Matrix3;

/// The tests to run on one packing, shared by crossdem and the reference codes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestSpec {
    /// Grain material.
    pub material: Material,
    /// Contact law.
    pub law: Law,
    /// Tangential stiffness multiplier alpha: k_t = alpha 8 G* sqrt(R* delta) (Hertz-Mindlin) or
    /// alpha kt (hooke).
    pub alpha: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Strain amplitude e (tensor strain, compression positive).
    pub strain: f64,
    /// Relaxation stops when the force-imbalance ratio is below this.
    pub tol: f64,
    /// Relaxation step budget per run.
    pub max_steps: u64,
    /// Time step, s: half the stable limit of the stiffest contact.
    pub dt: f64,
    /// The stable limit it was derived from, s.
    pub dt_crit: f64,
    /// Neighbor skin, m.
    pub skin: f64,
    /// Steps over which a code applies the affine strain with affine velocities.
    pub affine_steps: u64,
    /// YADE only: keep its default `avoidGranularRatcheting=True` (to show the difference).
    pub yade_ratcheting: bool,
    /// A planted mistake in the code's input (`validate --plant`); None for every real run.
    pub fault: Option<Fault>,
}

/// The label of crossdem's run with a planted fault (`--plant lever-arm`), beside the true one.
pub const PLANTED_CROSSDEM: &str = "crossdem-planted";

/// A known mistake planted in one reference code's input (`validate --plant FAULT`), so that the
/// comparison must catch it with its cause. Never active by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// LAMMPS: the affine step by `fix deform ... remap x` with the grains at rest, so the
    /// tangential springs are not loaded by the affine motion.
    LammpsRemapX,
    /// LAMMPS: the off-diagonal stress taken unsymmetrised (sum d_x f_y, as `compute pressure`'s
    /// pxy), not the symmetric part.
    LammpsPxy,
    /// YADE: its default `avoidGranularRatcheting=True`.
    YadeRatcheting,
    /// The time step twice the stable limit (four times the spec's step).
    DoubleStep,
    /// Relaxation stopped at a force-imbalance ratio of 1e-4.
    LooseRelaxation,
    /// Poisson ratio 0.3 instead of the material's.
    Poisson03,
    /// LAMMPS: the radii written in the data file's diameter column (grains half as big).
    RadiiAsDiameters,
    /// crossdem: the lever arm r instead of r - delta/2 in the contact-point velocity and the
    /// torque (no code's input can express it, so it is planted in crossdem's own dynamics, run
    /// as a second crossdem beside the true one).
    LeverArm,
}

impl Fault {
    /// Every fault, in `--plant` order.
    pub const ALL: [Fault; 8] = [
        Fault::LammpsRemapX,
        Fault::LammpsPxy,
        Fault::YadeRatcheting,
        Fault::DoubleStep,
        Fault::LooseRelaxation,
        Fault::Poisson03,
        Fault::RadiiAsDiameters,
        Fault::LeverArm,
    ];

    /// The `--plant` name.
    pub fn id(self) -> &'static str {
        match self {
            Fault::LammpsRemapX => "lammps-remap-x",
            Fault::LammpsPxy => "lammps-pxy",
            Fault::YadeRatcheting => "yade-ratcheting",
            Fault::DoubleStep => "double-step",
            Fault::LooseRelaxation => "loose-relaxation",
            Fault::Poisson03 => "poisson-0.3",
            Fault::RadiiAsDiameters => "radii-as-diameters",
            Fault::LeverArm => "lever-arm",
        }
    }

    /// The fault of a `--plant` name.
    pub fn parse(id: &str) -> Option<Fault> {
        Fault::ALL.into_iter().find(|f| f.id() == id)
    }

    /// The code the fault belongs to (None: any code, the first one run).
    pub fn code(self) -> Option<&'static str> {
        match self {
            Fault::LammpsRemapX | Fault::LammpsPxy | Fault::RadiiAsDiameters => Some("lammps"),
            Fault::YadeRatcheting => Some("yade"),
            Fault::LeverArm => Some(PLANTED_CROSSDEM),
            _ => None,
        }
    }

    /// The spec a code is given with this fault planted: the spec-level mistakes are made here,
    /// the others are read by the code's emitter or parser from `fault`.
    pub fn plant(self, spec: &TestSpec) -> TestSpec {
        let mut s = TestSpec {
            fault: Some(self),
            ..*spec
        };
        match self {
            Fault::YadeRatcheting => s.yade_ratcheting = true,
            Fault::DoubleStep => s.dt = 2.0 * s.dt_crit,
            Fault::LooseRelaxation => s.tol = 1e-4,
            Fault::Poisson03 => s.material.poisson = 0.3,
            Fault::LammpsRemapX | Fault::LammpsPxy | Fault::RadiiAsDiameters | Fault::LeverArm => {}
        }
        s
    }
}

impl TestSpec {
    /// The spec for a packing under the paper's law, with `strain = None` for the automatic
    /// amplitude.
    pub fn for_packing(
        p: &Packing,
        material: Material,
        alpha: f64,
        friction: f64,
        strain: Option<f64>,
    ) -> TestSpec {
        TestSpec::with_law(p, material, Law::HertzMindlin, (alpha, friction), strain)
    }

    /// The spec for a packing under `law` with (alpha, friction): the time step from the law's
    /// stiffest contact (at alpha >= 1), the automatic strain a fraction of the mean overlap.
    pub fn with_law(
        p: &Packing,
        material: Material,
        law: Law,
        (alpha, friction): (f64, f64),
        strain: Option<f64>,
    ) -> TestSpec {
        let s = survey_law(p, &material, &law, alpha.max(1.0));
        TestSpec {
            material,
            law,
            alpha,
            friction,
            strain: strain.unwrap_or_else(|| auto_strain_law(&s, &law)),
            tol: 1e-8,
            max_steps: 2_000_000,
            dt: 0.5 * s.dt_crit,
            dt_crit: s.dt_crit,
            skin: 0.1 * p.max_radius(),
            affine_steps: 10,
            yade_ratcheting: false,
            fault: None,
        }
    }

    /// Record the material and the law's constants in a result's extensions (`"material"`:
    /// shear_modulus, poisson, density; `"contact_law"`: name and, for hooke, kn and kt in N/m).
    pub fn record(&self, extra: &mut serde_json::Map<String, serde_json::Value>) {
        extra.insert("material".into(), serde_json::json!(self.material));
        extra.insert("contact_law".into(), serde_json::json!(self.law));
    }
}

/// The paper's three small-strain tests: their strain tensors (tensor strain, compression
/// positive) and the modulus each measures from a stress difference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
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
