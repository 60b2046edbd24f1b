//! The reference codes: one module per code, each with the same three verbs: emit a run
//! directory for a packing and the three tests, run the installed program on it, and parse its
//! output into the `crossdem.moduli.v1` schema. Nothing in the engine depends on this module.

pub mod bench;
pub mod lammps;
pub mod liggghts;
pub mod runner;
pub mod yade;

pub use crate::spec::TestSpec;
pub use runner::{assemble_result, executable, is_installed, not_installed, run_code, Launcher};

use crate::compare::ModuliResult;
use crate::io::{InputError, Packing};
use crate::measure::symmetric;
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

/// The linearity error of a test from its +e and -e runs alone (`linearity_affine` and
/// `linearity_relaxed` in each code's result): the even (quadratic) part of the response against
/// the odd part, |s(+e) + s(-e) - 2 s0| / |s(+e) - s(-e)| (Frobenius norms of symmetric parts). The
/// reference codes run only +e and -e; crossdem's own measure compares e with 2e. This one is the
/// order-e term while the central difference's error is order e^2, so tolerances built on it are
/// conservative.
pub fn even_part_linearity(
    plus: &Matrix3<f64>,
    minus: &Matrix3<f64>,
    reference: &Matrix3<f64>,
) -> f64 {
    let (p, m, r) = (symmetric(plus), symmetric(minus), symmetric(reference));
    let den = (p - m).norm();
    if den > 0.0 {
        (p + m - r * 2.0).norm() / den
    } else {
        0.0
    }
}

/// Each grain's row in `p` by its id (a code's output names grains by id).
pub fn id_index(p: &Packing) -> HashMap<u64, usize> {
    p.ids.iter().enumerate().map(|(k, id)| (*id, k)).collect()
}

/// The atom lines of a LAMMPS-style data file, `id type diameter density x y z` with one atom
/// type, each number written by `num`, the positions as `place` puts them.
pub fn atom_lines(
    s: &mut String,
    p: &Packing,
    density: f64,
    num: fn(f64) -> String,
    place: impl Fn(&Vector3<f64>) -> [f64; 3],
) {
    for i in 0..p.len() {
        let [x, y, z] = place(&p.pos[i]);
        let d = num(2.0 * p.radius[i]);
        let _ = writeln!(
            s,
            "{} 1 {d} {} {} {} {}",
            p.ids[i],
            num(density),
            num(x),
            num(y),
            num(z)
        );
    }
}

/// Refuse a 2D packing (`"dim": 2`) for a code whose deck is 3D only ([`ReferenceCode::no_2d`]),
/// naming the packing's sidecar and its `dim` field, with what the code would need.
pub fn refuse_2d(
    code: &dyn ReferenceCode,
    packing: &Packing,
    packing_path: &Path,
) -> Result<(), InputError> {
    match code.no_2d().filter(|_| packing.dim() == 2) {
        None => Ok(()),
        Some(why) => Err(InputError::field(
            &crate::io::packing::sidecar_path(packing_path),
            "dim",
            not_2d(code, why),
        )),
    }
}

/// The line saying that `code` is not run on 2D packings, and why.
pub fn not_2d(code: &dyn ReferenceCode, why: &str) -> String {
    format!(
        "{} is not run on 2D packings: {why}; 2D cross-validation is with LAMMPS",
        code.name()
    )
}

/// The command that runs `code`'s program with `args`, under `launcher` when given (a code
/// without an MPI path passes `None`).
pub fn launch(code: &dyn ReferenceCode, launcher: Option<&Launcher>, args: &[&str]) -> Command {
    let program = runner::executable(code);
    let mut c = match launcher {
        Some(l) => l.command(&program),
        None => Command::new(program),
    };
    c.args(args);
    c
}

/// What a code's run is made of: the packing, the file it was read from (named in the inputs and
/// in the result) and the tests to run on it.
#[derive(Clone, Copy)]
pub struct Job<'a> {
    /// The packing.
    pub packing: &'a Packing,
    /// The file the packing was read from.
    pub packing_path: &'a Path,
    /// The tests, the law and the run settings.
    pub spec: &'a TestSpec,
}

impl Job<'_> {
    /// The packing file's name (`fallback` when the path has none), as the inputs cite it.
    pub fn source_name(&self, fallback: &str) -> String {
        self.packing_path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| fallback.into())
    }
}

/// A reference code's names.
pub struct Names {
    /// Short name used on the command line and in results: `lammps`, `liggghts`, `yade`.
    pub name: &'static str,
    /// The program that runs an input (looked up on PATH unless `CROSSDEM_<PROGRAM>` names one:
    /// see [`runner::executable`]).
    pub program: &'static str,
    /// The Debian package that installs it.
    pub apt_package: &'static str,
}

impl Names {
    /// The names in the order of the fields: command-line name, program, Debian package.
    pub const fn new(name: &'static str, program: &'static str, apt_package: &'static str) -> Self {
        Names {
            name,
            program,
            apt_package,
        }
    }
}

/// One reference code.
pub trait ReferenceCode: Sync {
    /// The code's names.
    fn names(&self) -> &'static Names;
    /// Short name used on the command line and in results: `lammps`, `liggghts`, `yade`.
    fn name(&self) -> &'static str {
        self.names().name
    }
    /// The program that runs an input.
    fn program(&self) -> &'static str {
        self.names().program
    }
    /// The Debian package that installs it.
    fn apt_package(&self) -> &'static str {
        self.names().apt_package
    }
    /// Why its deck does not take a 2D packing (`"dim": 2`), or None when it does.
    fn no_2d(&self) -> Option<&'static str> {
        None
    }
    /// Write a self-contained run directory for `job` into `dir`.
    fn emit(&self, job: &Job, dir: &Path) -> anyhow::Result<()>;
    /// The command that runs an emitted directory, under `launcher` where the code has MPI. It is
    /// started with `dir` as its working directory; stdout and stderr go to `dir/log.txt`.
    fn command(&self, dir: &Path, launcher: &Launcher) -> Command;
    /// Read a finished run directory of `job` into a result (`wall_s` is set by the runner).
    fn parse(&self, dir: &Path, job: &Job) -> anyhow::Result<ModuliResult>;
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
