//! Shared pieces of the command line: flag checks and exit codes.

use crate::codes::{self, ReferenceCode, TestSpec};
use crate::harness::scene::Scene;
use crate::io::physics::{from_sidecar, resolve, LawName, Origin, Physics, PhysicsPatch};
use crate::io::{InputError, Packing};
use std::path::{Path, PathBuf};

/// Exit code for an error: 2 for a user's mistake (input, flags, run set-up), 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    if e.downcast_ref::<InputError>().is_some() {
        2
    } else if let Some(f) = e.downcast_ref::<Failed>() {
        f.code
    } else {
        2
    }
}

/// A command that ran but whose result is a failure (not converged, a check failed): exit `code`.
#[derive(Debug)]
pub struct Failed {
    /// Exit code.
    pub code: i32,
    /// What failed.
    pub message: String,
}

impl std::fmt::Display for Failed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Failed {}

/// Check a flag value lies in a range, naming the flag.
pub fn check_range(flag: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<(), InputError> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(InputError::flag(flag, format!("{what}, got {v}")));
    }
    Ok(())
}

/// Create the output folder `--out` (after every input was read and checked).
pub fn create_out(out: &std::path::Path) -> Result<(), InputError> {
    std::fs::create_dir_all(out).map_err(|e| {
        InputError::field(
            out,
            "--out",
            format!("cannot create the output folder: {e} (give another --out)"),
        )
    })
}

/// How the reference codes are run by `validate` and `strain-sweep`: the launcher, the time limit
/// and the MPI processes.
#[derive(clap::Args, Debug)]
pub struct CodeRunArgs {
    /// Command that starts LAMMPS and LIGGGHTS (e.g. `srun -n 64`); default `mpirun
    /// --allow-run-as-root -np N` when --np N > 1.
    #[arg(long, value_name = "CMD")]
    pub launcher: Option<String>,
    /// Wall-clock limit per reference code run, s.
    #[arg(long, default_value_t = 1800.0)]
    pub timeout: f64,
    /// MPI processes for LAMMPS and LIGGGHTS.
    #[arg(long, default_value_t = 1)]
    pub np: usize,
}

impl CodeRunArgs {
    /// Check `--timeout` and `--np`; the launcher.
    pub fn launcher(&self) -> Result<codes::Launcher, InputError> {
        check_runs(self.timeout, self.np)?;
        codes::Launcher::from_flags(self.launcher.as_deref(), self.np)
    }

    /// `--timeout` as a duration.
    pub fn timeout(&self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(self.timeout)
    }
}

/// Check `--timeout` (1 s to 10^7 s) and `--np` (1 to 1024) of the commands that run codes.
pub fn check_runs(timeout: f64, np: usize) -> Result<(), InputError> {
    check_range("--timeout", timeout, 1.0, 1e7, "need 1 to 1e7 s")?;
    check_range("--np", np as f64, 1.0, 1024.0, "need 1 to 1024 processes")
}

/// Parse `--strain E|auto`.
pub fn parse_strain(s: &str) -> Result<Option<f64>, InputError> {
    if s == "auto" {
        return Ok(None);
    }
    let v: f64 = s.parse().map_err(|_| {
        InputError::flag(
            "--strain",
            format!("expected a number or `auto`, got {s:?}"),
        )
    })?;
    if !(v > 0.0 && v < 0.1) {
        return Err(InputError::flag(
            "--strain",
            format!("must be in (0, 0.1), got {v}"),
        ));
    }
    Ok(Some(v))
}

/// Check `--tol` (1e-16 to 1) and give it back.
pub fn check_tol(tol: f64) -> Result<f64, InputError> {
    check_range("--tol", tol, 1e-16, 1.0, "tol must be in [1e-16, 1]")?;
    Ok(tol)
}

/// `--strain` of the commands that compare codes.
#[derive(clap::Args, Debug, Clone)]
pub struct StrainFlag {
    /// Strain amplitude or `auto`.
    #[arg(long, default_value = "auto")]
    pub strain: String,
}

impl StrainFlag {
    /// The amplitude, `None` for `auto` ([`parse_strain`]).
    pub fn value(&self) -> Result<Option<f64>, InputError> {
        parse_strain(&self.strain)
    }
}

/// `--tol` of the commands that run every code with one stopping rule.
#[derive(clap::Args, Debug, Clone)]
pub struct TolFlag {
    /// Relaxation stopping tolerance on the force-imbalance ratio, for every code.
    #[arg(long, default_value_t = 1e-8)]
    pub tol: f64,
}

impl TolFlag {
    /// The tolerance, checked ([`check_tol`]).
    pub fn value(&self) -> Result<f64, InputError> {
        check_tol(self.tol)
    }
}

/// Check the common physics flags: alpha >= 0, friction >= 0.
pub fn check_law(alpha: f64, friction: f64) -> Result<(), InputError> {
    check_range("--alpha", alpha, 0.0, 1e6, "alpha must be >= 0")?;
    check_range("--friction", friction, 0.0, 1e6, "friction must be >= 0")?;
    Ok(())
}

/// The material and contact law of a run, shared by every command that runs the tests. Each of
/// `--law`, `--kn`, `--kt` and the material flags left out comes from `--scene`'s `[material]`
/// and `[law]` tables, else from the packing's sidecar JSON, else the paper's glass and
/// Hertz-Mindlin ([`crate::io::physics::resolve`]).
#[derive(clap::Args, Debug, Clone)]
pub struct PhysicsArgs {
    /// Tangential stiffness multiplier alpha (0: the law's frictionless form, no history, no
    /// rotations): k_t = alpha 8 G* sqrt(R* delta) for hertz-mindlin, alpha kt for hooke.
    #[arg(long, default_value_t = 1.0)]
    pub alpha: f64,
    /// Coulomb friction coefficient.
    #[arg(long, default_value_t = 0.3)]
    pub friction: f64,
    /// Contact law (default: the scene's, else the sidecar's, else hertz-mindlin).
    #[arg(long, value_enum)]
    pub law: Option<LawName>,
    /// Normal stiffness of hooke, N/m: F_n = kn delta.
    #[arg(long, value_name = "N_PER_M")]
    pub kn: Option<f64>,
    /// Tangential stiffness of hooke at alpha = 1, N/m (default 2/7 kn, as LAMMPS
    /// gran/hooke/history).
    #[arg(long, value_name = "N_PER_M")]
    pub kt: Option<f64>,
    /// Grain shear modulus G, Pa (default: scene, sidecar, else 29e9, the paper's glass).
    #[arg(long, value_name = "PA")]
    pub shear_modulus: Option<f64>,
    /// Grain Poisson ratio nu (default: scene, sidecar, else 0.2).
    #[arg(long, value_name = "NU")]
    pub poisson: Option<f64>,
    /// Grain density, kg/m^3 (default: scene, sidecar, else 2500).
    #[arg(long, value_name = "KG_M3")]
    pub density: Option<f64>,
    /// Scene file whose [material] and [law] tables give the same as these flags (flags win).
    #[arg(long, value_name = "FILE.toml")]
    pub scene: Option<PathBuf>,
}

impl PhysicsArgs {
    /// What the flags give.
    fn patch(&self) -> PhysicsPatch {
        let mut p = PhysicsPatch::default();
        p.material.shear_modulus = self.shear_modulus;
        p.material.poisson = self.poisson;
        p.material.density = self.density;
        p.law.name = self.law;
        p.law.kn = self.kn;
        p.law.kt = self.kt;
        p
    }

    /// Check alpha, friction and the scene file (before a packing is read).
    pub fn check(&self) -> Result<(), InputError> {
        check_law(self.alpha, self.friction)?;
        if let Some(s) = &self.scene {
            Scene::read_physics(s)?;
        }
        Ok(())
    }

    /// The material and law for a packing read from `path` (None: no packing yet, no sidecar):
    /// flags, then the scene, then the packing's sidecar, then the paper's glass and
    /// Hertz-Mindlin.
    pub fn resolve(&self, packing: Option<(&Packing, &Path)>) -> Result<Physics, InputError> {
        let mut layers = vec![(self.patch(), Origin::Flags)];
        if let Some(s) = &self.scene {
            layers.push((Scene::read_physics(s)?, Origin::File(s.clone())));
        }
        if let Some((p, path)) = packing {
            let sidecar = path.with_extension("json");
            layers.push((from_sidecar(&p.meta, &sidecar)?, Origin::File(sidecar)));
        }
        resolve(&layers)
    }

    /// The tests' spec for a packing under the resolved material and law.
    pub fn spec(
        &self,
        packing: &Packing,
        path: &Path,
        strain: Option<f64>,
    ) -> Result<TestSpec, InputError> {
        let ph = self.resolve(Some((packing, path)))?;
        Ok(TestSpec::with_law(
            packing,
            ph.material,
            ph.law,
            (self.alpha, self.friction),
            strain,
        ))
    }
}

/// A command-line usage error as one line naming the flag: `<command line>: field `--x`: ...`.
pub fn usage_error(e: &clap::Error) -> InputError {
    use clap::error::{ContextKind, ContextValue};
    let text = e.to_string();
    let head: Vec<&str> = text
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let first = head.join(" ");
    let first = first.trim_start_matches("error: ");
    let name = |s: &str| {
        s.split_whitespace()
            .next()
            .unwrap_or("arguments")
            .to_string()
    };
    let field = match e.get(ContextKind::InvalidArg) {
        Some(ContextValue::String(s)) => name(s),
        Some(ContextValue::Strings(v)) if !v.is_empty() => name(&v[0]),
        _ => "arguments".to_string(),
    };
    InputError::flag(&field, format!("{first} (see --help)"))
}

/// `--lmp`, `--liggghts`, `--yade`: the executables of the reference codes, for a self-built
/// program that is not on PATH (each sets `CROSSDEM_LMP`, `CROSSDEM_LIGGGHTS`, `CROSSDEM_YADE`
/// for this run, which may also be set in the environment).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct Executables {
    /// LAMMPS executable (otherwise $CROSSDEM_LMP, else `lmp` on PATH).
    #[arg(long, value_name = "PATH")]
    pub lmp: Option<std::path::PathBuf>,
    /// LIGGGHTS executable (otherwise $CROSSDEM_LIGGGHTS, else `liggghts` on PATH).
    #[arg(long, value_name = "PATH")]
    pub liggghts: Option<std::path::PathBuf>,
    /// YADE executable (otherwise $CROSSDEM_YADE, else `yade` on PATH).
    #[arg(long, value_name = "PATH")]
    pub yade: Option<std::path::PathBuf>,
}

impl Executables {
    /// Check that each given path is an executable file, then use it for this run.
    pub fn apply(&self) -> Result<(), InputError> {
        let given = [
            (&codes::lammps::Lammps as &dyn ReferenceCode, &self.lmp),
            (&codes::liggghts::Liggghts, &self.liggghts),
            (&codes::yade::Yade, &self.yade),
        ];
        for (code, path) in given {
            let Some(path) = path else { continue };
            std::env::set_var(codes::runner::executable_var(code), path);
            if path.components().count() < 2 || !codes::is_installed(code) {
                return Err(InputError::flag(
                    &format!("--{}", code.program()),
                    format!(
                        "{} is not an executable file: give the path of a built `{}` (or leave \
                         the flag out to use `{}` on PATH)",
                        path.display(),
                        code.program(),
                        code.program()
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The codes of `all` whose names are in `names`.
pub fn named<C: ?Sized + ReferenceCode>(all: Vec<&'static C>, names: &[&str]) -> Vec<&'static C> {
    all.into_iter()
        .filter(|c| names.contains(&c.name()))
        .collect()
}

/// What `--codes` asked for: every installed code (`all`), none, or the codes it names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CodeChoice {
    names: Vec<&'static str>,
    explicit: bool,
}

/// Parse `--codes all|none|CODE,CODE,...` (CODE: lammps, liggghts, yade).
pub fn parse_codes(s: &str) -> Result<CodeChoice, InputError> {
    let every: Vec<&'static str> = codes::all().iter().map(|c| c.name()).collect();
    match s.trim() {
        "all" => {
            return Ok(CodeChoice {
                names: every,
                explicit: false,
            })
        }
        "none" => {
            return Ok(CodeChoice {
                names: Vec::new(),
                explicit: true,
            })
        }
        _ => {}
    }
    let mut names = Vec::new();
    for n in s.split(',').map(str::trim) {
        let Some(&name) = every.iter().find(|c| **c == n) else {
            return Err(InputError::flag(
                "--codes",
                format!(
                    "unknown code {n:?}: give all, none or a comma list of lammps, liggghts, yade"
                ),
            ));
        };
        if !names.contains(&name) {
            names.push(name);
        }
    }
    Ok(CodeChoice {
        names,
        explicit: true,
    })
}

impl CodeChoice {
    /// The installed codes to run, and with `all` one line for each code left out because it is
    /// not installed; a code named explicitly that is not installed is an error (exit 2).
    pub fn installed(&self) -> Result<(Vec<&'static str>, Vec<String>), InputError> {
        let mut run = Vec::new();
        let mut missing = Vec::new();
        for code in codes::all()
            .into_iter()
            .filter(|c| self.names.contains(&c.name()))
        {
            if codes::is_installed(code) {
                run.push(code.name());
            } else if self.explicit {
                return Err(InputError::flag(
                    "--codes",
                    format!(
                        "{} (or leave it out of --codes)",
                        codes::not_installed(code)
                    ),
                ));
            } else {
                missing.push(codes::not_installed(code));
            }
        }
        Ok((run, missing))
    }
}
