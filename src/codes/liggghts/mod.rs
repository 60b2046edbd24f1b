//! LIGGGHTS-PUBLIC 3.8 (`pair_style gran`): emit a run directory for the moduli tests, run it
//! with `liggghts -in in.moduli` (under `mpirun` for several processes) and read its raw output.
//!
//! The law is `model hertz/stiffness tangential history` with `kn = 4/3 Y*` and
//! `kt = alpha 8 G*` set through `fix property/global ... peratomtypepair`, which gives the
//! paper's normal force and tangential stiffness for any alpha (the Poisson ratio cannot: 3.8
//! keeps it in [0, 0.5]). Triclinic cells lose periodic contacts in this build, so only the two
//! orthorhombic tests (uniaxial and biaxial) are run; pure shear is reported unavailable.

mod bench;
mod emit;
mod law;
mod parse;

use super::{Job, Names, ReferenceCode};
use crate::compare::ModuliResult;
use std::path::Path;
use std::process::Command;

/// Why the LIGGGHTS deck does not take a 2D packing.
const NO_2D: &str = "LIGGGHTS has LAMMPS's `dimension 2` and `fix enforce2d`, but crossdem's \
    LIGGGHTS deck (its cell deformation in z and the 3D box) has not been made or checked for 2D";

/// The input script of a run directory.
pub const INPUT: &str = "in.moduli";
/// The packing as a LIGGGHTS data file.
pub const DATA: &str = "packing.data";
/// The log LIGGGHTS writes (`-log`).
pub const LOG: &str = "log.liggghts";

/// Why the pure-shear test is not run (the text of `unavailable["pure_shear"]`).
pub const PURE_SHEAR_UNAVAILABLE: &str = "LIGGGHTS-PUBLIC 3.8.0 silently loses periodic \
contacts in triclinic cells (FCC: 1176 of 1536 contacts), so the xy shear cannot be applied; \
mu comes from the biaxial test";

/// Which of the schema's tests a case belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Test {
    /// eps = diag(e, 0, 0).
    Uniaxial,
    /// eps = diag(-e, e, 0).
    Biaxial,
}

/// One pass of the input script's loop: the reference state or one signed test.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Case {
    /// File prefix and log marker.
    pub name: &'static str,
    /// The test and its sign s, or `None` for the reference state.
    pub test: Option<(Test, f64)>,
    /// Diagonal of s eps / e: the cell is mapped by F = I - s eps.
    pub strain: [f64; 2],
}

/// The passes, in the order the script runs them.
pub(crate) const CASES: [Case; 5] = [
    Case {
        name: "reference",
        test: None,
        strain: [0.0, 0.0],
    },
    Case {
        name: "uniaxial_plus",
        test: Some((Test::Uniaxial, 1.0)),
        strain: [1.0, 0.0],
    },
    Case {
        name: "uniaxial_minus",
        test: Some((Test::Uniaxial, -1.0)),
        strain: [-1.0, 0.0],
    },
    Case {
        name: "biaxial_plus",
        test: Some((Test::Biaxial, 1.0)),
        strain: [-1.0, 1.0],
    },
    Case {
        name: "biaxial_minus",
        test: Some((Test::Biaxial, -1.0)),
        strain: [1.0, -1.0],
    },
];

/// LIGGGHTS-PUBLIC.
pub struct Liggghts;

/// Its names.
static NAMES: Names = Names::new("liggghts", "liggghts", "liggghts");

impl ReferenceCode for Liggghts {
    fn names(&self) -> &'static Names {
        &NAMES
    }
    fn no_2d(&self) -> Option<&'static str> {
        Some(NO_2D)
    }
    fn emit(&self, job: &Job, dir: &Path) -> anyhow::Result<()> {
        super::refuse_2d(self, job.packing, job.packing_path)?;
        emit::write_run_dir(job.packing, job.packing_path, job.spec, dir)
    }
    fn command(&self, _dir: &Path, launcher: &crate::codes::Launcher) -> Command {
        super::launch(self, Some(launcher), &["-in", INPUT, "-log", LOG])
    }
    fn parse(&self, dir: &Path, job: &Job) -> anyhow::Result<ModuliResult> {
        parse::read_run(dir, job.packing, job.packing_path, job.spec)
    }
}
