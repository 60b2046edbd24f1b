//! YADE (2023.02a): a Python input that runs the reference state and the three tests with
//! `FrictMat` + `Ip2_FrictMat_FrictMat_MindlinPhys` + `Law2_ScGeom_MindlinPhys_Mindlin` in a
//! periodic cell, and a parser of the raw numbers it writes.
//!
//! The emitted run directory holds `packing.csv` / `packing.json` (the packing as crossdem read
//! it, which the input reads directly), `moduli.py` (a parameter block generated from the
//! [`TestSpec`](super::TestSpec) followed by the fixed procedure in `moduli_body.py`) and `README.md`. The input
//! writes `reference.txt`, `contacts.txt` and one `<test>_<plus|minus>.txt` per run.

mod bench;
mod input;
mod law;
mod output;

use super::{Job, Names, ReferenceCode};
use crate::compare::ModuliResult;
use crate::io::{write_atomic, PackingFile};
use anyhow::Context;
use std::path::Path;
use std::process::Command;

/// Why the YADE deck does not take a 2D packing.
const NO_2D: &str = "YADE has no 2D mode (its periodic cell is 3D); disks would need every body's \
    `state.blockedDOFs = 'zXY'` and the stress over the cell's thickness, which crossdem's YADE \
    script does not do yet";

/// The input file name inside a run directory.
pub const INPUT: &str = "moduli.py";

/// YADE, run as `yade -j1 -n -x moduli.py`.
pub struct Yade;

/// Its names.
static NAMES: Names = Names::new("yade", "yade", "yade");

impl ReferenceCode for Yade {
    fn names(&self) -> &'static Names {
        &NAMES
    }
    fn no_2d(&self) -> Option<&'static str> {
        Some(NO_2D)
    }
    fn emit(&self, job: &Job, dir: &Path) -> anyhow::Result<()> {
        let (packing, spec) = (job.packing, job.spec);
        super::refuse_2d(self, packing, job.packing_path)?;
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        packing
            .write(&dir.join("packing.csv"))
            .with_context(|| format!("cannot write the packing into {}", dir.display()))?;
        let name = job.source_name("packing.csv");
        let script = input::script(packing, &name, spec)?;
        write_atomic(&dir.join(INPUT), script.as_bytes())?;
        write_atomic(
            &dir.join("README.md"),
            input::readme(packing, &name, spec).as_bytes(),
        )?;
        Ok(())
    }
    /// YADE has no MPI path here (the launcher is not used); one OpenMP thread keeps runs
    /// deterministic.
    fn command(&self, _dir: &Path, _launcher: &crate::codes::Launcher) -> Command {
        super::launch(self, None, &["-j1", "-n", "-x", INPUT])
    }
    fn parse(&self, dir: &Path, job: &Job) -> anyhow::Result<ModuliResult> {
        output::parse(dir, job.packing, job.packing_path, job.spec)
    }
}
