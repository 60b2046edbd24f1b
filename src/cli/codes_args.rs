//! The flag groups of the commands that run crossdem and the reference codes on one packing:
//! [`CodesArgs`] (validate, strain-sweep, bench, speed-vs-error) and [`CrossCodeArgs`] (validate
//! and strain-sweep, which compare the codes' moduli).

use super::common::{parse_codes, CodeChoice, CodeRunArgs, Executables, PhysicsArgs, TolFlag};
use super::convert_cmd::PackingFormat;
use crate::io::InputError;

/// How `--packing` is read, which reference codes run (and their executables), the material and
/// the contact law.
#[derive(clap::Args, Debug)]
pub struct CodesArgs {
    /// How --packing is read (any format of `crossdem convert`).
    #[command(flatten)]
    pub format: PackingFormat,
    /// Reference codes: `all` (every installed one; the others are listed), `none` (crossdem
    /// alone) or a comma list of lammps, liggghts, yade (each must be installed).
    #[arg(long, default_value = "all")]
    pub codes: String,
    /// Executables of self-built codes.
    #[command(flatten)]
    pub executables: Executables,
    /// Material and contact law.
    #[command(flatten)]
    pub physics: PhysicsArgs,
}

impl CodesArgs {
    /// What `--codes` asks for, once `--lmp`, `--liggghts`, `--yade` are checked and in effect.
    pub fn choice(&self) -> Result<CodeChoice, InputError> {
        self.executables.apply()?;
        parse_codes(&self.codes)
    }

    /// The installed codes to run, and a line for each code `all` leaves out
    /// ([`CodeChoice::installed`]).
    pub fn to_run(&self) -> Result<(Vec<&'static str>, Vec<String>), InputError> {
        self.choice()?.installed()
    }
}

/// [`CodesArgs`], how the codes are run and the one stopping tolerance of every code: the flags
/// validate and strain-sweep share.
#[derive(clap::Args, Debug)]
pub struct CrossCodeArgs {
    /// The packing's format, the codes, the material and law.
    #[command(flatten)]
    pub codes: CodesArgs,
    /// How the codes are run.
    #[command(flatten)]
    pub run: CodeRunArgs,
    /// `--tol`.
    #[command(flatten)]
    pub tol: TolFlag,
}
