//! `crossdem validate`: read and check the flags, run [`crate::harness::validate`], print the
//! table and choose the exit code. With `--against`, crossdem's fresh results are checked against
//! a stored golden result (regression mode).

use super::codes_args::CrossCodeArgs;
use super::common::{named, Failed, StrainFlag};
use crate::codes::{self, ReferenceCode};
use crate::compare::verdict::{self, Overall};
use crate::compare::{self, ModuliResult};
use crate::harness::validate::{self as harness, Outcome, ValidateSettings};
use crate::io::{InputError, Packing};
use crate::spec::Fault;
use clap::Args;
use std::path::{Path, PathBuf};

/// `crossdem validate` flags.
#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// Packing CSV; without it `prepare` makes 250 grains at 100 kPa first (in DIR/prepare/).
    #[arg(long)]
    pub packing: Option<PathBuf>,
    /// The packing's format, the codes and how they run, the material and law, `--tol`.
    #[command(flatten)]
    pub cross: CrossCodeArgs,
    /// `--strain`.
    #[command(flatten)]
    pub strain: StrainFlag,
    /// Compare crossdem's fresh results with this golden result instead of running other codes.
    #[arg(long)]
    pub against: Option<PathBuf>,
    /// Output directory (a validation found there resumes).
    #[arg(long, default_value = "out/validate")]
    pub out: PathBuf,
    /// Plant a known mistake in one reference code's input (its own code, else the first of
    /// --codes), to see the report catch it: lammps-remap-x, lammps-pxy, yade-ratcheting,
    /// double-step, loose-relaxation, poisson-0.3, radii-as-diameters, lever-arm (in a second
    /// crossdem run; works with --codes none) (docs/faults.md).
    #[arg(long, value_name = "FAULT")]
    pub plant: Option<String>,
}

/// The fault of `--plant` and the code it is planted in (which must be among the codes run).
fn planted(
    plant: Option<&str>,
    wanted: &[&'static dyn ReferenceCode],
) -> Result<Option<(Fault, &'static str)>, InputError> {
    let Some(id) = plant else {
        return Ok(None);
    };
    let all: Vec<&str> = Fault::ALL.iter().map(|f| f.id()).collect();
    let fault = Fault::parse(id).ok_or_else(|| {
        InputError::flag(
            "--plant",
            format!("unknown fault {id:?}; one of {}", all.join(", ")),
        )
    })?;
    let code = match fault.code() {
        // planted in a second crossdem run, beside the true one: no reference code needed
        Some(crate::spec::PLANTED_CROSSDEM) => Some(crate::spec::PLANTED_CROSSDEM),
        Some(c) => wanted.iter().find(|w| w.name() == c).map(|w| w.name()),
        None => wanted.first().map(|w| w.name()),
    };
    let code = code.ok_or_else(|| {
        InputError::flag(
            "--plant",
            format!(
                "{id} needs {} among --codes (and installed)",
                fault.code().unwrap_or("a reference code")
            ),
        )
    })?;
    Ok(Some((fault, code)))
}

/// What a validation runs on, read and checked before anything is written.
struct Inputs {
    /// The installed codes to run (empty with `--codes none` or `--against`).
    wanted: Vec<&'static dyn ReferenceCode>,
    /// A line for each code `--codes all` left out because it is not installed.
    missing: Vec<String>,
    /// The golden result of `--against`.
    golden: Option<ModuliResult>,
    /// The packing and its path (None: the demonstration packing, made in DIR/prepare/).
    packing: Option<(Packing, PathBuf)>,
}

/// Leave out, and list as not run, the codes whose decks do not take a 2D packing.
fn skip_2d(
    wanted: Vec<&'static dyn ReferenceCode>,
    mut missing: Vec<String>,
    packing: Option<&Packing>,
) -> (Vec<&'static dyn ReferenceCode>, Vec<String>) {
    if packing.map(|p| p.dim()) != Some(2) {
        return (wanted, missing);
    }
    let (kept, left): (Vec<_>, Vec<_>) = wanted.into_iter().partition(|c| c.no_2d().is_none());
    missing.extend(
        left.iter()
            .map(|c| codes::not_2d(*c, c.no_2d().unwrap_or(""))),
    );
    (kept, missing)
}

/// Read and check every input: flags, codes, the golden result and the packing.
fn inputs(a: &ValidateArgs) -> anyhow::Result<Inputs> {
    let CrossCodeArgs { codes, run, tol } = &a.cross;
    codes.physics.check()?;
    a.strain.value()?;
    tol.value()?;
    run.launcher()?;
    let choice = codes.choice()?;
    let (names, missing) = match &a.against {
        Some(_) => (Vec::new(), Vec::new()),
        None => choice.installed()?,
    };
    if a.against.is_none() && names.is_empty() && !missing.is_empty() {
        return Err(InputError::flag(
            "--codes",
            format!(
                "no reference code is installed ({}); give --codes none to run crossdem alone",
                missing.join("; ")
            ),
        )
        .into());
    }
    let wanted = named(codes::all(), &names);
    let golden = match &a.against {
        Some(g) => {
            let text = std::fs::read_to_string(g)
                .map_err(|e| InputError::file(g, format!("cannot read: {e}")))?;
            Some(ModuliResult::from_json(&text).map_err(|e| InputError::file(g, e))?)
        }
        None => None,
    };
    let path = match (&a.packing, &golden) {
        (Some(p), _) => Some(p.clone()),
        (None, Some(g)) => Some(PathBuf::from(&g.packing)),
        (None, None) => None,
    };
    let packing = match path {
        Some(p) => Some((codes.format.read(&p)?, p)),
        None => None,
    };
    let (wanted, missing) = skip_2d(wanted, missing, packing.as_ref().map(|(p, _)| p));
    Ok(Inputs {
        wanted,
        missing,
        golden,
        packing,
    })
}

/// Run the validation: exit 0 when every check passed, 1 when one failed, 2 on bad input or when
/// an installed code failed to run. Codes `--codes all` found not installed are listed, not failed.
pub fn validate(a: ValidateArgs) -> anyhow::Result<()> {
    let inputs = inputs(&a)?;
    let plant = planted(a.plant.as_deref(), &inputs.wanted)?;
    let CrossCodeArgs { codes, run, tol } = &a.cross;
    let launcher = run.launcher()?;
    let strain = a.strain.value()?;
    let physics = codes
        .physics
        .resolve(inputs.packing.as_ref().map(|(p, path)| (p, path.as_path())))?;
    let _lock = crate::io::lock::lock_folder(&a.out)?;
    let settings = ValidateSettings {
        wanted: inputs.wanted,
        missing: inputs.missing,
        golden: inputs.golden,
        packing: inputs.packing,
        material: physics.material,
        law: physics.law,
        alpha: codes.physics.alpha,
        friction: codes.physics.friction,
        strain,
        tol: tol.tol,
        timeout: run.timeout(),
        launcher,
        out: a.out.clone(),
        plant,
        progress: super::progress::Bars::reporter(),
    };
    match harness::validate(&settings)? {
        Outcome::Alone(path) => {
            eprintln!(
                "validate: crossdem alone (--codes none): {}; nothing compared",
                path.display()
            );
            Ok(())
        }
        Outcome::Compared {
            comparison,
            errors,
            report,
        } => {
            print!("{}", compare::terminal_table(&comparison));
            verdict(&comparison, &errors, &report, &a.out)
        }
    }
}

/// The exit: 1 when a check failed, 2 when an installed code failed to run, 1 when the codes
/// agree but not with the linear limit (`consistent, biased`), else 0.
fn verdict(
    comparison: &compare::Comparison,
    errors: &[String],
    report: &Path,
    out: &Path,
) -> anyhow::Result<()> {
    if !comparison.passed() {
        let failed: usize = comparison.runs.iter().map(|r| r.failed).sum();
        return Err(Failed {
            code: 1,
            message: format!("{failed} checks failed (see {})", report.display()),
        }
        .into());
    }
    if !errors.is_empty() {
        return Err(Failed {
            code: 2,
            message: format!(
                "{} installed codes failed to run (their logs are under {}; rerun to resume)",
                errors.len(),
                out.display()
            ),
        }
        .into());
    }
    if verdict::overall(comparison) == Overall::ConsistentBiased {
        return Err(Failed {
            code: 1,
            message: format!(
                "{} (see {})",
                comparison
                    .summary
                    .as_deref()
                    .unwrap_or("consistent, biased"),
                report.display()
            ),
        }
        .into());
    }
    eprintln!("validate: every check passed ({})", report.display());
    Ok(())
}
