//! The reference codes: one module per code, each with the same three verbs: emit a run
//! directory for a packing and the three tests, run the installed program on it, and parse its
//! output into the `crossdem.moduli.v1` schema. Nothing in the engine depends on this module.

pub mod bench;
pub mod lammps;
pub mod liggghts;
pub mod runner;
pub mod spec;
pub mod yade;

pub use runner::{assemble_result, is_installed, run_code};
pub use spec::TestSpec;

use crate::compare::ModuliResult;
use crate::io::{InputError, Packing};
use std::path::Path;
use std::process::Command;

/// One reference code.
pub trait ReferenceCode: Sync {
    /// Short name used on the command line and in results: `lammps`, `liggghts`, `yade`.
    fn name(&self) -> &'static str;
    /// The program that runs an input (looked up on PATH).
    fn program(&self) -> &'static str;
    /// The Debian package that installs it.
    fn apt_package(&self) -> &'static str;
    /// Write a self-contained run directory for `packing` (read from `packing_path`) into `dir`.
    fn emit(
        &self,
        packing: &Packing,
        packing_path: &Path,
        spec: &TestSpec,
        dir: &Path,
    ) -> anyhow::Result<()>;
    /// The command that runs an emitted directory, with `np` MPI processes where the code has MPI.
    /// It is started with `dir` as its working directory; stdout and stderr go to `dir/log.txt`.
    fn command(&self, dir: &Path, np: usize) -> Command;
    /// Read a finished run directory into a result (`wall_s` is set by the runner).
    fn parse(
        &self,
        dir: &Path,
        packing: &Packing,
        packing_path: &Path,
        spec: &TestSpec,
    ) -> anyhow::Result<ModuliResult>;
}

/// Every reference code.
pub fn all() -> Vec<&'static dyn ReferenceCode> {
    vec![&lammps::Lammps, &liggghts::Liggghts, &yade::Yade]
}

/// A code by its command-line name.
pub fn by_name(name: &str) -> Result<&'static dyn ReferenceCode, InputError> {
    all().into_iter().find(|c| c.name() == name).ok_or_else(|| {
        InputError::flag(
            "--code",
            format!("unknown code {name:?}: expected lammps, liggghts or yade"),
        )
    })
}
