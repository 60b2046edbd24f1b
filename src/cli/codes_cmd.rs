//! `crossdem emit` and `crossdem run`: the reference codes from the command line.

use super::common::{check_law, parse_strain};
use crate::codes::{by_name, run_code, TestSpec};
use crate::io::{Packing, PackingFile};
use crate::material::Material;
use clap::Args;
use std::path::PathBuf;
use std::time::Duration;

/// Flags shared by `emit` and `run`.
#[derive(Args, Debug, Clone)]
pub struct CodeArgs {
    /// Reference code: lammps, liggghts or yade.
    #[arg(long)]
    pub code: String,
    /// Packing CSV (with its JSON sidecar beside it).
    #[arg(long)]
    pub packing: PathBuf,
    /// Tangential stiffness multiplier alpha.
    #[arg(long, default_value_t = 1.0)]
    pub alpha: f64,
    /// Coulomb friction coefficient.
    #[arg(long, default_value_t = 0.3)]
    pub friction: f64,
    /// Strain amplitude (tensor strain, compression positive), or `auto`.
    #[arg(long, default_value = "auto")]
    pub strain: String,
    /// Relaxation stopping tolerance on the force-imbalance ratio.
    #[arg(long, default_value_t = 1e-8)]
    pub tol: f64,
    /// YADE: keep its default avoidGranularRatcheting=True (to show the difference).
    #[arg(long)]
    pub yade_ratcheting: bool,
    /// Output directory.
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
}

fn prepare(a: &CodeArgs) -> anyhow::Result<(Packing, TestSpec)> {
    check_law(a.alpha, a.friction)?;
    let strain = parse_strain(&a.strain)?;
    super::common::check_range("--tol", a.tol, 1e-16, 1.0, "tol must be in [1e-16, 1]")?;
    let packing = Packing::read(&a.packing)?;
    let mut spec =
        TestSpec::for_packing(&packing, Material::default(), a.alpha, a.friction, strain);
    spec.tol = a.tol;
    spec.yade_ratcheting = a.yade_ratcheting;
    Ok((packing, spec))
}

/// Write the run directory.
pub fn emit(a: EmitArgs) -> anyhow::Result<()> {
    let code = by_name(&a.common.code)?;
    let (packing, spec) = prepare(&a.common)?;
    std::fs::create_dir_all(&a.common.out)?;
    code.emit(&packing, &a.common.packing, &spec, &a.common.out)?;
    eprintln!(
        "wrote {} run directory {}",
        code.name(),
        a.common.out.display()
    );
    Ok(())
}

/// Emit, run and print the JSON result.
pub fn run(a: RunArgs) -> anyhow::Result<()> {
    let code = by_name(&a.common.code)?;
    let (packing, spec) = prepare(&a.common)?;
    if a.np == 0 {
        return Err(crate::io::InputError::flag("--np", "must be >= 1").into());
    }
    let r = run_code(
        code,
        &packing,
        &a.common.packing,
        &spec,
        &a.common.out,
        Duration::from_secs_f64(a.timeout),
        a.np,
    )?;
    let json = serde_json::to_string_pretty(&r)?;
    crate::io::write_atomic(&a.common.out.join("result.json"), json.as_bytes())?;
    println!("{json}");
    Ok(())
}
