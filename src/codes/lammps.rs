//! Lammps generator, runner and parser (in progress).

use super::{ReferenceCode, TestSpec};
use crate::compare::ModuliResult;
use crate::io::Packing;
use std::path::Path;
use std::process::Command;

/// Lammps.
pub struct Lammps;

impl ReferenceCode for Lammps {
    fn name(&self) -> &'static str {
        "lammps"
    }
    fn program(&self) -> &'static str {
        "lmp"
    }
    fn apt_package(&self) -> &'static str {
        "lammps"
    }
    fn emit(&self, _: &Packing, _: &Path, _: &TestSpec, _: &Path) -> anyhow::Result<()> {
        anyhow::bail!("the lammps generator is not written yet")
    }
    fn command(&self, _: &Path, _: usize) -> Command {
        Command::new("lmp")
    }
    fn parse(&self, _: &Path, _: &Packing, _: &Path, _: &TestSpec) -> anyhow::Result<ModuliResult> {
        anyhow::bail!("the lammps parser is not written yet")
    }
}
