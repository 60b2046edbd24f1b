//! `crossdem validate`: run crossdem and each requested installed reference code on one packing,
//! compare every quantity with its tolerance, and write the reports; or, with `--against`, check
//! crossdem's fresh results against a stored golden result (regression mode). Each code's result
//! is kept in the output folder with a fingerprint of its inputs (and of the executable), so a
//! killed validation resumes: a finished result is reused, never recomputed.

use super::common::{
    check_range, check_runs, named, parse_codes, parse_strain, Executables, Failed, PhysicsArgs,
};
use crate::codes::{self, run_code, ReferenceCode, TestSpec};
use crate::compare::{self, ModuliResult, Run};
use crate::io::{reuse, write_atomic, InputError, Packing, PackingFile};
use crate::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice};
use crate::protocol::prepare::{prepare, Method, PrepareJob};
use anyhow::Context;
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// `crossdem validate` flags.
#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// Packing CSV; without it `prepare` makes 250 grains at 100 kPa first (in DIR/prepare/).
    #[arg(long)]
    pub packing: Option<PathBuf>,
    /// How --packing is read (any format of `crossdem convert`).
    #[command(flatten)]
    pub format: super::convert_cmd::PackingFormat,
    /// Command that starts LAMMPS and LIGGGHTS (e.g. `srun -n 64`); default `mpirun
    /// --allow-run-as-root -np N` when --np N > 1.
    #[arg(long, value_name = "CMD")]
    pub launcher: Option<String>,
    /// Codes to run beside crossdem: `all` (every installed one; the others are listed), `none`
    /// (crossdem alone, nothing compared) or a comma list of lammps, liggghts, yade (each must be
    /// installed).
    #[arg(long, default_value = "all")]
    pub codes: String,
    /// Material and contact law.
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Strain amplitude or `auto`.
    #[arg(long, default_value = "auto")]
    pub strain: String,
    /// Relaxation stopping tolerance on the force-imbalance ratio, for every code.
    #[arg(long, default_value_t = 1e-8)]
    pub tol: f64,
    /// Compare crossdem's fresh results with this golden result instead of running other codes.
    #[arg(long)]
    pub against: Option<PathBuf>,
    /// Wall-clock limit per reference code, s.
    #[arg(long, default_value_t = 1800.0)]
    pub timeout: f64,
    /// MPI processes for LAMMPS and LIGGGHTS.
    #[arg(long, default_value_t = 1)]
    pub np: usize,
    /// Output directory (a validation found there resumes).
    #[arg(long, default_value = "out/validate")]
    pub out: PathBuf,
    /// Executables of self-built codes.
    #[command(flatten)]
    pub executables: Executables,
}

/// The demonstration packing: `crossdem prepare` of 250 grains at 100 kPa (FIRE scaling steps,
/// static to a force imbalance of 1e-10 so the reference state is far quieter than the tests'
/// tolerance), in DIR/prepare/: small enough for all four codes in a minute or two.
fn demo_packing(dir: &Path) -> anyhow::Result<PathBuf> {
    let mut job = PrepareJob::paper(250, 1e5, 1, Method::Fire, dir.join("prepare"));
    job.settings.tol_imbalance = 1e-10;
    let path = job.dir.join("packing.csv");
    if Packing::read(&path).is_ok() {
        return Ok(path);
    }
    eprintln!("preparing a packing of 250 grains at 100 kPa (crossdem prepare --method fire)...");
    let done = prepare(&job)?.context("the preparation stopped early")?;
    Ok(done.path)
}

/// The key of a result's fingerprint: what a rerun must match to reuse the result.
const FINGERPRINT: &str = "validate_fingerprint";

/// A digest of everything a code's result depends on: crossdem's executable, the packing, the
/// spec, the code and the code's executable.
fn fingerprint(packing: &Packing, spec: &TestSpec, code: &dyn ReferenceCode) -> String {
    let exe = codes::executable(code);
    reuse::fingerprint(
        packing,
        &format!("{spec:?} {} {}", code.name(), exe.display()),
    )
}

/// Reuse the result at `path` if an earlier run finished it with these inputs, else compute it
/// and save it (atomically) with its fingerprint.
fn cached(
    path: &Path,
    fingerprint: &str,
    label: &str,
    compute: impl FnOnce() -> anyhow::Result<ModuliResult>,
) -> anyhow::Result<ModuliResult> {
    let bars = super::progress::Bars::default();
    reuse::cached(path, FINGERPRINT, fingerprint, (label, &bars), compute)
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

/// Read and check every input: flags, codes, the golden result and the packing.
fn inputs(a: &ValidateArgs) -> anyhow::Result<Inputs> {
    a.physics.check()?;
    parse_strain(&a.strain)?;
    check_range("--tol", a.tol, 1e-16, 1.0, "tol must be in [1e-16, 1]")?;
    check_runs(a.timeout, a.np)?;
    codes::Launcher::from_flags(a.launcher.as_deref(), a.np)?;
    a.executables.apply()?;
    let choice = parse_codes(&a.codes)?;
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
        Some(p) => Some((a.format.read(&p)?, p)),
        None => None,
    };
    Ok(Inputs {
        wanted,
        missing,
        golden,
        packing,
    })
}

/// Run each code (reusing a finished result); the results, and a line for each code that failed.
fn run_codes(
    a: &ValidateArgs,
    wanted: &[&'static dyn ReferenceCode],
    (packing, packing_path): (&Packing, &Path),
    spec: &TestSpec,
) -> (Vec<Run>, Vec<String>) {
    let mut runs = Vec::new();
    let mut errors = Vec::new();
    for &code in wanted {
        let dir = a.out.join(code.name());
        let result = cached(
            &a.out.join(format!("{}.json", code.name())),
            &fingerprint(packing, spec, code),
            code.name(),
            || {
                eprintln!("{}: running...", code.name());
                run_code(
                    code,
                    packing,
                    packing_path,
                    spec,
                    &dir,
                    Duration::from_secs_f64(a.timeout),
                    &codes::Launcher::from_flags(a.launcher.as_deref(), a.np)?,
                )
            },
        );
        match result {
            Ok(r) => runs.push(Run {
                label: code.name().into(),
                result: r,
            }),
            Err(e) => errors.push(format!("{}: {e:#}", code.name())),
        }
    }
    (runs, errors)
}

/// Append the codes that did not run to report.md and print them.
fn report_not_run(out: &Path, lines: &[String]) -> anyhow::Result<()> {
    if lines.is_empty() {
        return Ok(());
    }
    let report = out.join("report.md");
    let mut text = std::fs::read_to_string(&report).unwrap_or_default();
    text.push_str("\n## Codes not run (counted as not run, never as passed)\n\n");
    for line in lines {
        text.push_str(&format!("- {line}\n"));
    }
    write_atomic(&report, text.as_bytes())?;
    for line in lines {
        eprintln!("not run: {line}");
    }
    Ok(())
}

/// Run the validation: exit 0 when every check passed, 1 when one failed, 2 on bad input or when
/// an installed code failed to run. Codes `--codes all` found not installed are listed, not failed.
pub fn validate(a: ValidateArgs) -> anyhow::Result<()> {
    let inputs = inputs(&a)?;
    let _lock = crate::io::lock::lock_folder(&a.out)?;
    let (packing, packing_path) = match inputs.packing {
        Some(pp) => pp,
        None => {
            let p = demo_packing(&a.out)?;
            (Packing::read(&p)?, p)
        }
    };
    let mut physics = a.physics.clone();
    let strain = match &inputs.golden {
        Some(g) => {
            (physics.alpha, physics.friction) = (g.alpha, g.friction);
            Some(g.strain)
        }
        None => parse_strain(&a.strain)?,
    };
    let mut spec = physics.spec(&packing, &packing_path, strain)?;
    spec.tol = a.tol;
    let ours = cached(
        &a.out.join("crossdem.json"),
        &reuse::fingerprint(&packing, &format!("{spec:?} crossdem")),
        "crossdem",
        || {
            eprintln!(
                "crossdem: moduli on {} ({} grains)",
                packing_path.display(),
                packing.len()
            );
            let settings = ModuliSettings {
                spec,
                relax: RelaxChoice::Auto,
                linearity: true,
                record: None,
                progress: super::progress::Bars::reporter(),
            };
            Ok(run_moduli(&packing, &packing_path, &settings)?.result)
        },
    )?;
    if inputs.golden.is_none() && inputs.wanted.is_empty() {
        eprintln!(
            "validate: crossdem alone (--codes none): {}; nothing compared",
            a.out.join("crossdem.json").display()
        );
        return Ok(());
    }
    let (comparison, errors) = match inputs.golden {
        Some(g) => (compare::regression(&ours, &g), Vec::new()),
        None => {
            let (runs, errors) = run_codes(&a, &inputs.wanted, (&packing, &packing_path), &spec);
            if runs.is_empty() {
                return Err(anyhow::anyhow!(
                    "no reference code ran ({}); see each code's log.txt under {}",
                    errors.join("; "),
                    a.out.display()
                ));
            }
            let ours = Run {
                label: "crossdem".into(),
                result: ours,
            };
            (compare::compare(ours, runs), errors)
        }
    };
    print!("{}", compare::terminal_table(&comparison));
    compare::write_reports(&comparison, &a.out, true)
        .with_context(|| format!("cannot write the reports to {}", a.out.display()))?;
    compare::html::write_comparison(
        &comparison,
        &a.out,
        &[inputs.missing.clone(), errors.clone()].concat(),
    )?;
    report_not_run(&a.out, &[inputs.missing, errors.clone()].concat())?;
    verdict(&comparison, &errors, &a.out)
}

/// The exit: 1 when a check failed, 2 when an installed code failed to run, else 0.
fn verdict(comparison: &compare::Comparison, errors: &[String], out: &Path) -> anyhow::Result<()> {
    let report = out.join("report.md");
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
    eprintln!("validate: every check passed ({})", report.display());
    Ok(())
}
