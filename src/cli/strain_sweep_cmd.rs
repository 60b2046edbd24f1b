//! `crossdem strain-sweep`: read and check the flags, run [`crate::harness::strain_sweep`] and
//! print one line.

use super::codes_args::CrossCodeArgs;
use super::common::{check_range, named};
use crate::codes;
use crate::harness::strain_sweep::{strain_sweep, summary};
use crate::harness::validate::ValidateSettings;
use crate::io::InputError;
use clap::Args;
use std::path::PathBuf;

/// `crossdem strain-sweep` flags.
#[derive(Args, Debug)]
pub struct StrainSweepArgs {
    /// Packing CSV.
    #[arg(long)]
    pub packing: PathBuf,
    /// The packing's format, the codes and how they run, the material and law, `--tol`.
    #[command(flatten)]
    pub cross: CrossCodeArgs,
    /// Strain amplitudes, a comma list (each in (0, 0.1)).
    #[arg(long, default_value = "1e-8,1e-7,1e-6,1e-5")]
    pub strains: String,
    /// Output directory (a sweep found there resumes).
    #[arg(long, default_value = "out/strain-sweep")]
    pub out: PathBuf,
}

/// Parse `--strains E,E,...`.
fn parse_strains(s: &str) -> Result<Vec<f64>, InputError> {
    let mut v = Vec::new();
    for t in s.split(',').map(str::trim) {
        let e: f64 = t
            .parse()
            .map_err(|_| InputError::flag("--strains", format!("expected numbers, got {t:?}")))?;
        check_range(
            "--strains",
            e,
            1e-300,
            0.1,
            "each strain must be in (0, 0.1]",
        )?;
        v.push(e);
    }
    Ok(v)
}

/// Run the sweep; exit 2 on bad input or when a run failed.
pub fn strain_sweep_cmd(a: StrainSweepArgs) -> anyhow::Result<()> {
    let CrossCodeArgs { codes, run, tol } = &a.cross;
    codes.physics.check()?;
    let strains = parse_strains(&a.strains)?;
    let tol = tol.value()?;
    let launcher = run.launcher()?;
    let (names, missing) = codes.to_run()?;
    let packing = codes.format.read(&a.packing)?;
    let physics = codes.physics.resolve(Some((&packing, &a.packing)))?;
    let _lock = crate::io::lock::lock_folder(&a.out)?;
    let settings = ValidateSettings {
        wanted: named(codes::all(), &names),
        missing,
        golden: None,
        packing: Some((packing, a.packing.clone())),
        material: physics.material,
        law: physics.law,
        alpha: codes.physics.alpha,
        friction: codes.physics.friction,
        strain: None,
        tol,
        timeout: run.timeout(),
        launcher,
        out: a.out.clone(),
        plant: None,
        progress: super::progress::Bars::reporter(),
    };
    for line in &settings.missing {
        eprintln!("not run: {line}");
    }
    let sweep = strain_sweep(&settings, &strains)?;
    println!(
        "strain-sweep: {} ({})",
        summary(&sweep),
        a.out.join("strain_sweep.md").display()
    );
    if !sweep.errors.is_empty() {
        return Err(super::common::Failed {
            code: 2,
            message: format!(
                "{} runs failed (see {}; rerun to resume)",
                sweep.errors.len(),
                a.out.join("strain_sweep.md").display()
            ),
        }
        .into());
    }
    Ok(())
}
