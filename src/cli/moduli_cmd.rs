//! `crossdem moduli`: the paper's three small-strain tests on a static packing, as JSON on stdout.

use super::common::{check_range, check_tol, parse_strain, Failed, PhysicsArgs};
use crate::dynamics::Damping;
use crate::io::InputError;
use crate::physics::timestep::check_step;
use crate::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice};
use crate::protocol::strain_search::run_moduli_auto_strain;
use clap::Args;
use std::path::{Path, PathBuf};

/// `crossdem moduli` flags.
#[derive(Args, Debug)]
pub struct ModuliArgs {
    /// Packing CSV (with its JSON sidecar beside it), static and frictionless-prepared.
    #[arg(long)]
    pub packing: PathBuf,
    /// How --packing is read (any format of `crossdem convert`).
    #[command(flatten)]
    pub format: super::convert_cmd::PackingFormat,
    /// Material and contact law.
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Strain amplitude (tensor strain, compression positive) or `auto` (1e-3 x mean overlap ratio,
    /// halved while any contact opens, closes or slides, at most six times).
    #[arg(long, default_value = "auto")]
    pub strain: String,
    /// Relaxation: auto, damped, fire, or exact (linear response from the stiffness matrix).
    #[arg(long, default_value = "auto")]
    pub relax: String,
    /// Damping for `--relax damped`: `local:C` (Cundall, C in [0,1)) or `viscous:GAMMA` (1/s).
    #[arg(long, default_value = "local:0.7")]
    pub damping: String,
    /// Stop relaxing when the force-imbalance ratio is below this.
    #[arg(long, default_value_t = 1e-8)]
    pub tol: f64,
    /// Relaxation step budget per run.
    #[arg(long, default_value_t = 2_000_000)]
    pub max_steps: u64,
    /// Time step as a fraction of the stable limit of the stiffest contact.
    #[arg(long, default_value_t = 0.5)]
    pub dt_factor: f64,
    /// Skip the +-2e runs (no linearity error; half the work).
    #[arg(long)]
    pub no_linearity: bool,
    /// Worker threads (default: all cores). Results are bitwise the same for any number.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also write the JSON to this file (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Parse `--damping`.
pub fn parse_damping(s: &str) -> Result<Damping, InputError> {
    let bad = || {
        InputError::flag(
            "--damping",
            format!("expected local:C or viscous:GAMMA, got {s:?}"),
        )
    };
    let (kind, v) = s.split_once(':').ok_or_else(bad)?;
    let v: f64 = v.parse().map_err(|_| bad())?;
    match kind {
        "local" if (0.0..1.0).contains(&v) => Ok(Damping::Local { coefficient: v }),
        "viscous" if v >= 0.0 && v.is_finite() => Ok(Damping::Viscous { gamma: v }),
        _ => Err(bad()),
    }
}

/// Parse `--relax`.
pub fn parse_relax(s: &str, damping: Damping) -> Result<RelaxChoice, InputError> {
    match s {
        "auto" => Ok(RelaxChoice::Auto),
        "fire" => Ok(RelaxChoice::Fire),
        "damped" => Ok(RelaxChoice::Damped(damping)),
        "exact" => Ok(RelaxChoice::Exact),
        _ => Err(InputError::flag(
            "--relax",
            format!("expected auto, damped, fire or exact, got {s:?}"),
        )),
    }
}

/// Set the worker threads once for the process.
pub fn set_threads(threads: Option<usize>) -> Result<(), InputError> {
    if let Some(t) = threads {
        if t == 0 {
            return Err(InputError::flag("--threads", "must be >= 1"));
        }
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global();
    }
    Ok(())
}

/// Run the tests and print the result.
pub fn moduli(a: ModuliArgs) -> anyhow::Result<()> {
    let (json, why) = compute(&a, super::progress::Bars::reporter())?;
    println!("{json}");
    if !why.is_empty() {
        return Err(Failed {
            code: 1,
            message: why.join("; "),
        }
        .into());
    }
    Ok(())
}

/// Run the tests: the result as the pretty JSON `moduli` prints (also written to `--out`) and the
/// reasons it is a failure (empty when it converged). `progress`: show progress bars. The Python
/// module calls this, so that its numbers are the command's.
pub fn compute(
    a: &ModuliArgs,
    progress: crate::progress::Reporter,
) -> anyhow::Result<(String, Vec<String>)> {
    a.physics.check()?;
    let strain = parse_strain(&a.strain)?;
    check_tol(a.tol)?;
    check_range(
        "--dt-factor",
        a.dt_factor,
        1e-6,
        1.0,
        "dt-factor must be in (0, 1]: above 1 the step exceeds the stable limit",
    )?;
    let relax = parse_relax(&a.relax, parse_damping(&a.damping)?)?;
    set_threads(a.threads)?;
    let packing = a.format.read(&a.packing)?;
    let mut spec = a.physics.spec(&packing, &a.packing, strain)?;
    spec.tol = a.tol;
    spec.max_steps = a.max_steps;
    spec.dt = a.dt_factor * spec.dt_crit;
    if !spec.dt.is_finite() {
        return Err(
            InputError::file(&a.packing, "no grain touches another: not a static packing").into(),
        );
    }
    check_step(spec.dt, spec.dt_crit).map_err(|m| InputError::flag("--dt-factor", m))?;
    let out_error = |e: std::io::Error| {
        let out = a.out.as_deref().unwrap_or(Path::new("<none>"));
        InputError::field(out, "--out", format!("cannot write the result: {e}"))
    };
    if let Some(d) = a.out.as_ref().and_then(|o| o.parent()) {
        if !d.as_os_str().is_empty() {
            std::fs::create_dir_all(d).map_err(out_error)?;
        }
    }
    let settings = ModuliSettings {
        spec,
        relax,
        linearity: !a.no_linearity,
        record: None,
        progress,
    };
    let run = if strain.is_none() {
        let (run, search) = run_moduli_auto_strain(&packing, &a.packing, &settings)?;
        if !search.clean {
            let events = search.tried.iter().map(|t| t.1).min().unwrap_or(0);
            let why = if search.stopped == "plateau" {
                "they do not fall with the strain, so the strain does not cause them (pairs at the \
                 edge of touching in the reference state)"
            } else {
                "the strain search reached its floor"
            };
            let secant = crate::protocol::strain_search::secant_line(
                &run.result.extra["strain_search"]["secant"],
            );
            eprintln!(
                "moduli: --strain auto: {events} contact events remain at strain {:e}: {why} \
                 (see strain_search; contacts_opened/closed/slid per test); {secant}",
                search.chosen
            );
        }
        run
    } else {
        run_moduli(&packing, &a.packing, &settings)?
    };
    let json = serde_json::to_string_pretty(&run.result)?;
    if let Some(out) = &a.out {
        crate::io::write_atomic(out, json.as_bytes()).map_err(out_error)?;
    }
    let mut why = Vec::new();
    if !run.unconverged.is_empty() {
        let list: Vec<String> = run
            .unconverged
            .iter()
            .map(|(t, e, steps, r)| {
                format!("{t} at strain {e:e}: residual {r:.3e} after {steps} steps")
            })
            .collect();
        why.push(format!(
            "relaxation did not reach tol {:e}: {}",
            a.tol,
            list.join("; ")
        ));
    }
    let failures = crate::compare::verdict::failures(&run.result);
    if !failures.is_empty() {
        why.push(format!("not converged: {}", failures.join("; ")));
    }
    Ok((json, why))
}
