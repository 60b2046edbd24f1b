//! `crossdem emit` and `crossdem run`: the reference codes from the command line.

use super::common::{check_runs, parse_strain, Executables, Failed, PhysicsArgs};
use super::convert_cmd::PackingFormat;
use crate::codes::runner::write_run_script;
use crate::codes::{by_name, is_installed, not_installed, run_code, Job, Launcher, TestSpec};
use crate::compare::ModuliResult;
use crate::io::{InputError, Packing};
use clap::Args;
use std::path::PathBuf;
use std::time::Duration;

/// Flags shared by `emit` and `run`.
#[derive(Args, Debug, Clone)]
pub struct CodeArgs {
    /// Reference code: lammps, liggghts or yade.
    #[arg(long)]
    pub code: String,
    /// Packing: a CSV (with its JSON sidecar beside it) or a file of `--from`'s formats.
    #[arg(long)]
    pub packing: PathBuf,
    /// How --packing is read.
    #[command(flatten)]
    pub format: PackingFormat,
    /// Command that starts LAMMPS and LIGGGHTS (e.g. `srun -n 64`); default `mpirun
    /// --allow-run-as-root -np N` when --np N > 1, else none. Written into DIR/run.sh.
    #[arg(long, value_name = "CMD")]
    pub launcher: Option<String>,
    /// Material and contact law.
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Strain amplitude (tensor strain, compression positive), or `auto`.
    #[arg(long, default_value = "auto")]
    pub strain: String,
    /// Relaxation stopping tolerance on the force-imbalance ratio.
    #[arg(long, default_value_t = 1e-8)]
    pub tol: f64,
    /// Relaxation step budget per run.
    #[arg(long, default_value_t = 2_000_000)]
    pub max_steps: u64,
    /// YADE: keep its default avoidGranularRatcheting=True (to show the difference).
    #[arg(long)]
    pub yade_ratcheting: bool,
    /// Output directory: the run directory (input, log, raw output); `run` adds result.json.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
}

/// `crossdem emit` flags.
#[derive(Args, Debug)]
pub struct EmitArgs {
    /// Shared flags.
    #[command(flatten)]
    pub common: CodeArgs,
}

/// `crossdem run` flags.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Shared flags.
    #[command(flatten)]
    pub common: CodeArgs,
    /// Wall-clock limit for the code, s.
    #[arg(long, default_value_t = 3600.0)]
    pub timeout: f64,
    /// MPI processes (LAMMPS and LIGGGHTS run under `mpirun -np N` when N > 1).
    #[arg(long, default_value_t = 1)]
    pub np: usize,
    /// Executables of self-built codes.
    #[command(flatten)]
    pub executables: Executables,
}

fn prepare(a: &CodeArgs) -> anyhow::Result<(Packing, TestSpec)> {
    a.physics.check()?;
    let strain = parse_strain(&a.strain)?;
    super::common::check_tol(a.tol)?;
    if a.max_steps == 0 {
        return Err(InputError::flag("--max-steps", "must be >= 1").into());
    }
    let packing = a.format.read(&a.packing)?;
    let mut spec = a.physics.spec(&packing, &a.packing, strain)?;
    spec.tol = a.tol;
    spec.max_steps = a.max_steps;
    spec.yade_ratcheting = a.yade_ratcheting;
    Ok((packing, spec))
}

/// Write the run directory.
pub fn emit(a: EmitArgs) -> anyhow::Result<()> {
    let code = by_name(&a.common.code)?;
    let (packing, spec) = prepare(&a.common)?;
    std::fs::create_dir_all(&a.common.out)?;
    let job = Job {
        packing: &packing,
        packing_path: &a.common.packing,
        spec: &spec,
    };
    code.emit(&job, &a.common.out)?;
    let launcher = Launcher::from_flags(a.common.launcher.as_deref(), 1)?;
    write_run_script(&a.common.out, &code.command(&a.common.out, &launcher))?;
    eprintln!(
        "wrote {} run directory {}",
        code.name(),
        a.common.out.display()
    );
    Ok(())
}

/// Emit, run, print the JSON result and write it to `DIR/result.json`; exit 1 when a relaxation
/// did not reach the tolerance.
pub fn run(a: RunArgs) -> anyhow::Result<()> {
    let code = by_name(&a.common.code)?;
    check_runs(a.timeout, a.np)?;
    a.executables.apply()?; // sets CROSSDEM_* before any worker thread starts
    let (packing, spec) = prepare(&a.common)?;
    if !is_installed(code) {
        return Err(InputError::flag("--code", not_installed(code)).into());
    }
    let r = run_code(
        code,
        &packing,
        &a.common.packing,
        &spec,
        &a.common.out,
        Duration::from_secs_f64(a.timeout),
        &Launcher::from_flags(a.common.launcher.as_deref(), a.np)?,
    )?;
    let json = serde_json::to_string_pretty(&r)?;
    crate::io::write_atomic(&a.common.out.join("result.json"), json.as_bytes())?;
    println!("{json}");
    let open = unconverged(&r, spec.tol);
    if !open.is_empty() {
        return Err(Failed {
            code: 1,
            message: format!(
                "{} did not converge to tol {:e}: {} (result in {})",
                code.name(),
                spec.tol,
                open.join("; "),
                a.common.out.join("result.json").display()
            ),
        }
        .into());
    }
    Ok(())
}

/// The tests of a result whose relaxation did not reach `tol` (by the code's own `converged`
/// flags or its residual), each as `test: residual R after S steps`.
pub fn unconverged(r: &ModuliResult, tol: f64) -> Vec<String> {
    let flag_false = |m: &serde_json::Map<String, serde_json::Value>, k: &str| {
        m.get(k).and_then(|v| v.as_bool()) == Some(false)
    };
    let tests = [
        ("uniaxial", &r.tests.uniaxial),
        ("pure_shear", &r.tests.pure_shear),
        ("biaxial", &r.tests.biaxial),
    ];
    tests
        .into_iter()
        .filter_map(|(name, t)| Some((name, t.as_ref()?)))
        .filter(|(_, t)| {
            t.residual.is_nan()
                || t.residual >= tol
                || ["converged", "converged_plus", "converged_minus"]
                    .iter()
                    .any(|k| flag_false(&t.extra, k))
        })
        .map(|(name, t)| {
            format!(
                "{name}: residual {:.3e} after {} steps",
                t.residual, t.relax_steps
            )
        })
        .collect()
}
