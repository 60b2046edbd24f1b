//! `crossdem validate`: run crossdem and each requested installed reference code on one packing,
//! compare every quantity with its tolerance, and write the reports; or, with `--against`, check
//! crossdem's fresh results against a stored golden result (regression mode). Each code's result
//! is kept in the output folder with a fingerprint of its inputs (and of the executable), so a
//! killed validation resumes: a finished result is reused, never recomputed.

use super::common::{check_law, parse_strain, Failed};
use crate::codes::{self, is_installed, run_code, ReferenceCode, TestSpec};
use crate::compare::{self, ModuliResult, Run};
use crate::io::{reuse, write_atomic, InputError, Packing, PackingFile};
use crate::material::Material;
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
    /// Codes to run beside crossdem: `all`, `none` (crossdem alone, nothing compared) or a comma
    /// list of lammps, liggghts, yade.
    #[arg(long, default_value = "all")]
    pub codes: String,
    /// Tangential stiffness multiplier alpha.
    #[arg(long, default_value_t = 1.0)]
    pub alpha: f64,
    /// Coulomb friction coefficient.
    #[arg(long, default_value_t = 0.3)]
    pub friction: f64,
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
    /// Output directory.
    #[arg(long, default_value = "out/validate")]
    pub out: PathBuf,
}

/// The codes named by `--codes` (`none`: crossdem alone).
fn requested(list: &str) -> Result<Vec<&'static dyn ReferenceCode>, InputError> {
    match list {
        "all" => return Ok(codes::all()),
        "none" => return Ok(Vec::new()),
        _ => {}
    }
    list.split(',')
        .map(|n| {
            codes::by_name(n.trim()).map_err(|_| {
                InputError::flag(
                    "--codes",
                    format!(
                        "unknown code {n:?}: expected all, none or a list of lammps, liggghts, yade"
                    ),
                )
            })
        })
        .collect()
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
    let done = prepare(&job)
        .map_err(anyhow::Error::msg)?
        .context("the preparation stopped early")?;
    Ok(done.path)
}

/// The key of a result's fingerprint: what a rerun must match to reuse the result.
const FINGERPRINT: &str = "validate_fingerprint";

/// A digest of everything a code's result depends on: the executable, the packing, the spec and
/// the code.
fn fingerprint(packing: &Packing, spec: &TestSpec, code: &str) -> String {
    reuse::fingerprint(packing, &format!("{spec:?} {code}"))
}

/// Reuse the result at `path` if an earlier run finished it with these inputs, else compute it
/// and save it (atomically) with its fingerprint.
fn cached(
    path: &Path,
    fingerprint: &str,
    label: &str,
    compute: impl FnOnce() -> anyhow::Result<ModuliResult>,
) -> anyhow::Result<ModuliResult> {
    reuse::cached(path, FINGERPRINT, fingerprint, label, || {
        compute().map_err(|e| format!("{e:#}"))
    })
    .map_err(anyhow::Error::msg)
}

/// Run the validation.
pub fn validate(a: ValidateArgs) -> anyhow::Result<()> {
    check_law(a.alpha, a.friction)?;
    let strain = parse_strain(&a.strain)?;
    let wanted = if a.against.is_some() {
        Vec::new()
    } else {
        requested(&a.codes)?
    };
    let golden = match &a.against {
        Some(g) => {
            let text = std::fs::read_to_string(g)
                .map_err(|e| InputError::file(g, format!("cannot read: {e}")))?;
            Some(ModuliResult::from_json(&text).map_err(|e| InputError::file(g, e))?)
        }
        None => None,
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    let packing_path = match (&a.packing, &golden) {
        (Some(p), _) => p.clone(),
        (None, Some(g)) => PathBuf::from(&g.packing),
        (None, None) => demo_packing(&a.out)?,
    };
    let packing = Packing::read(&packing_path)?;
    let (alpha, friction, strain) = match &golden {
        Some(g) => (g.alpha, g.friction, Some(g.strain)),
        None => (a.alpha, a.friction, strain),
    };
    let mut spec = TestSpec::for_packing(&packing, Material::default(), alpha, friction, strain);
    spec.tol = a.tol;
    let ours = cached(
        &a.out.join("crossdem.json"),
        &fingerprint(&packing, &spec, "crossdem"),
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
                progress: true,
            };
            Ok(run_moduli(&packing, &packing_path, &settings)
                .map_err(anyhow::Error::msg)?
                .result)
        },
    )?;
    if golden.is_none() && wanted.is_empty() {
        eprintln!(
            "validate: crossdem alone (--codes none): {}; nothing compared",
            a.out.join("crossdem.json").display()
        );
        return Ok(());
    }

    let (comparison, not_run, errors) = if let Some(g) = golden {
        (compare::regression(&ours, &g), Vec::new(), Vec::new())
    } else {
        let mut runs = Vec::new();
        let mut not_run = Vec::new();
        let mut errors = Vec::new();
        for code in wanted {
            if !is_installed(code) {
                not_run.push(format!(
                    "{}: not installed (`{}` not on PATH); install with `apt-get install -y {}`",
                    code.name(),
                    code.program(),
                    code.apt_package()
                ));
                continue;
            }
            let dir = a.out.join(code.name());
            let result = cached(
                &a.out.join(format!("{}.json", code.name())),
                &fingerprint(&packing, &spec, code.name()),
                code.name(),
                || {
                    eprintln!("{}: running...", code.name());
                    run_code(
                        code,
                        &packing,
                        &packing_path,
                        &spec,
                        &dir,
                        Duration::from_secs_f64(a.timeout),
                        a.np,
                    )
                },
            );
            match result {
                Ok(r) => {
                    runs.push(Run {
                        label: code.name().into(),
                        result: r,
                    });
                }
                Err(e) => errors.push(format!("{}: {e:#}", code.name())),
            }
        }
        if runs.is_empty() {
            let why = [not_run.clone(), errors.clone()].concat().join("; ");
            return Err(anyhow::anyhow!("no reference code ran: {why}"));
        }
        (
            compare::compare(
                Run {
                    label: "crossdem".into(),
                    result: ours,
                },
                runs,
            ),
            not_run,
            errors,
        )
    };
    print!("{}", compare::terminal_table(&comparison));
    compare::write_reports(&comparison, &a.out, true)
        .with_context(|| format!("cannot write the reports to {}", a.out.display()))?;
    if !not_run.is_empty() || !errors.is_empty() {
        let report = a.out.join("report.md");
        let mut text = std::fs::read_to_string(&report).unwrap_or_default();
        text.push_str("\n## Codes not run (counted as not run, never as passed)\n\n");
        for line in not_run.iter().chain(&errors) {
            text.push_str(&format!("- {line}\n"));
        }
        write_atomic(&report, text.as_bytes())?;
        for line in not_run.iter().chain(&errors) {
            eprintln!("not run: {line}");
        }
    }
    if !comparison.passed() {
        let failed: usize = comparison.runs.iter().map(|r| r.failed).sum();
        return Err(Failed {
            code: 1,
            message: format!(
                "{failed} checks failed (see {})",
                a.out.join("report.md").display()
            ),
        }
        .into());
    }
    if !errors.is_empty() || !not_run.is_empty() {
        return Err(Failed {
            code: 2,
            message: format!(
                "{} requested codes did not run",
                errors.len() + not_run.len()
            ),
        }
        .into());
    }
    eprintln!(
        "validate: every check passed ({})",
        a.out.join("report.md").display()
    );
    Ok(())
}
