//! `crossdem speed-vs-error`: wall time against the error of K and mu for every route to the
//! relaxed moduli, with the exact linear response as the reference.

use super::codes_args::CodesArgs;
use super::common::{check_runs, named, StrainFlag};
use crate::codes::{all, TestSpec};
use crate::harness::speed::{run_ladder, to_csv, to_markdown, SpeedSettings};
use crate::harness::speed_plot::write_plot;
use crate::io::{write_atomic, InputError, Packing, PackingFile};
use crate::material::PAPER_RADII;
use crate::protocol::jam::{random_packing, relax_frictionless_law};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// `crossdem speed-vs-error` flags.
#[derive(Args, Debug)]
pub struct SpeedArgs {
    /// Packing CSV; without it, a jammed packing of 500 grains at about 1 MPa is made and written
    /// to the output directory.
    #[arg(long)]
    pub packing: Option<PathBuf>,
    /// The packing's format, the codes, the material and law.
    #[command(flatten)]
    pub codes: CodesArgs,
    /// `--strain`.
    #[command(flatten)]
    pub strain: StrainFlag,
    /// Stopping tolerances, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1e-3,1e-4,1e-5,1e-6,1e-7,1e-8,1e-9,1e-10"
    )]
    pub tols: Vec<f64>,
    /// Time steps as fractions of the stable limit, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.5,0.25")]
    pub dt_factors: Vec<f64>,
    /// Relaxation step budget per run.
    #[arg(long, default_value_t = 1_000_000)]
    pub max_steps: u64,
    /// Wall-clock limit of one reference-code run, s.
    #[arg(long, default_value_t = 1800.0)]
    pub timeout: f64,
    /// MPI processes for the reference codes.
    #[arg(long, default_value_t = 1)]
    pub np: usize,
    /// Output directory.
    #[arg(long, default_value = "out/speed")]
    pub out: PathBuf,
}

/// The tests' spec on a packing, refused when no grain touches another.
fn static_spec(
    packing: &Packing,
    path: &Path,
    a: &SpeedArgs,
    strain: Option<f64>,
) -> Result<TestSpec, InputError> {
    let mut spec = a.codes.physics.spec(packing, path, strain)?;
    spec.max_steps = a.max_steps;
    if !spec.dt_crit.is_finite() {
        return Err(InputError::file(
            path,
            "no grain touches another: not a static packing (give a jammed packing, e.g. from \
             crossdem prepare)",
        ));
    }
    Ok(spec)
}

/// Run the ladders and write `speed_vs_error.{png,svg,csv,md}`.
pub fn speed_vs_error(a: SpeedArgs) -> anyhow::Result<()> {
    a.codes.physics.check()?;
    let strain = a.strain.value()?;
    if a.tols.iter().any(|t| !(*t > 0.0 && *t < 1.0)) {
        return Err(InputError::flag("--tols", "every tolerance must be in (0, 1)").into());
    }
    if a.dt_factors.iter().any(|f| !(*f > 0.0 && *f <= 1.0)) {
        return Err(InputError::flag("--dt-factors", "every factor must be in (0, 1]").into());
    }
    if a.max_steps == 0 {
        return Err(InputError::flag("--max-steps", "must be >= 1").into());
    }
    check_runs(a.timeout, a.np)?;
    let (names, missing) = a.codes.to_run()?;
    let codes = named(all(), &names);
    let given = match &a.packing {
        Some(p) => Some((a.codes.format.read(p)?, p.clone())),
        None => None,
    };
    if let Some((packing, path)) = &given {
        static_spec(packing, path, &a, strain)?;
    }
    super::common::create_out(&a.out)?;
    for line in &missing {
        eprintln!("not run: {line}");
    }
    let (packing, path) = match given {
        Some(pp) => pp,
        None => {
            let path = a.out.join("packing.csv");
            eprintln!("making a jammed packing of 500 grains ({})", path.display());
            let p = random_packing(500, 0.634, 1, PAPER_RADII);
            let ph = a.codes.physics.resolve(None)?;
            let (q, _) = relax_frictionless_law(&p, &ph.material, &ph.law, 1e-12, 2_000_000)?;
            q.write(&path)?;
            (q, path)
        }
    };
    let spec = static_spec(&packing, &path, &a, strain)?;
    let settings = SpeedSettings {
        spec,
        tols: a.tols.clone(),
        dt_factors: a.dt_factors.clone(),
        codes,
        work_dir: a.out.join("runs"),
        timeout: Duration::from_secs_f64(a.timeout),
        np: a.np,
    };
    let rep = run_ladder(&packing, &path, &settings, |line| eprintln!("{line}"))?;
    write_plot(&rep, &a.out)?;
    let note = "Plot: speed_vs_error.png and speed_vs_error.svg.";
    write_atomic(&a.out.join("speed_vs_error.csv"), to_csv(&rep).as_bytes())?;
    let title = format!(
        "{} ({} grains, alpha {}, strain {:e})",
        path.display(),
        packing.len(),
        a.codes.physics.alpha,
        spec.strain
    );
    let md = to_markdown(&rep, &title, note);
    write_atomic(&a.out.join("speed_vs_error.md"), md.as_bytes())?;
    println!("{md}");
    Ok(())
}
